# Every file path the pipeline reads or writes, relative to the project root.  dvc.yaml reads
# this file too (vars), so a path is written once.
paths:
  airfoil_dat: data/raw/airfoils/e344.dat
  thesis_results: data/raw/reference/thesis_results.yaml
  thesis_figures: data/raw/reference/thesis_figures.yaml   # the thesis's figure captions
  geometry: data/processed/geometry/contours.parquet
  inputs_dir: data/processed/inputs
  logs_dir: data/raw/experiments
  machine_dir: data/raw/machine    # your machine's logs <set>.csv or .parquet (experiments.source: machine)
  exports_dir: data/processed/machine   # input sets as CSV for your machine (stages/export_inputs.py)
  linear_model: models/linear/lti.json
  results_dir: data/processed/results
  ilc_dir: data/processed/ilc
  drone_dir: data/processed/drone
  ann_dir: models/ann
  ann_nl1: models/ann/nl1_gen3     # the final networks of the retraining cycle (generation 3)
  ann_nl2: models/ann/nl2_gen3
  figures_dir: reports/figures
  tables_dir: reports/tables
  metrics_dir: reports/metrics
  reports_dir: reports
  report_md: reports/index.md       # the results page (the report stage)
  report_html: reports/index.html   # the same, self-contained
  report_json: reports/index.json   # each thesis claim's verdict
