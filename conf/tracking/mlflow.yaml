# MLflow: SQLite database and artifact folder at the project root (both gitignored).
# The environment variable MLFLOW_TRACKING_URI overrides both (e.g. a team server).
enabled: true
deferred: true                # a stage's run is spooled and written by a detached process while the next
                              # stage runs (ddtp.tracking; `python -m ddtp.tracking flush` waits for it)
experiment: ddtp               # the stages no chapter lists (benchmarks, report)
experiments:                   # one experiment per chapter: name -> its stages (dvc.yaml's names)
  ddtp-chapter-2: [geometry, excitation, experiments, twin_calibration, sysid, train, model_accuracy,
    retrain_inputs, ch2_results, ch2_report, horizon_study, ablation, bench_stage2,
    optimise_contour]
  ddtp-chapter-3: [ilc_models, ilc_inits, ilc_campaign, ilc_figures]
  ddtp-chapter-4: [drone_terrain, drone_localisation, drone_flight, drone_report, drone_calibration]
datasets: true                 # a stage's data inputs (its deps in dvc.yaml) logged as MLflow datasets
db_file: mlflow.db
artifact_dir: mlartifacts
