# The DAG: each stage is a Hydra app (stages/<name>.py) on the profile of params.yaml (sizes: conf/profile/).  params:
# the conf files ({file: null}: all of it) or keys a stage reads; deps: every ddtp module it imports but the shared
# plumbing (tests/test_dvc_deps.py checks it).  meta timed: it measures a speed; `python -m ddtp.repro` runs it alone.
vars:
  - conf/paths.yaml
  - conf/optim/default.yaml:tradeoff   # tradeoff.a_max: the a_max sweep ch2_results fans out over
  - conf/ilc/default.yaml:campaigns    # campaigns: ilc_campaign fans out over their names
  - conf/drone/default.yaml:scenes     # scenes: the drone stages fan out over them

stages:
  # ------------------------------------------------------------------------------ Chapter 2 ----
  geometry:
    cmd: python stages/geometry.py profile=${profile}
    deps: [stages/geometry.py, src/ddtp/pipeline/geometry.py, src/ddtp/geometry, src/ddtp/experiments,
      src/ddtp/plotting/chapter2.py, "${paths.airfoil_dat}"]
    params: [{conf/geometry/default.yaml: null}, {conf/plant/stage_twin.yaml: [workspace]}]
    outs: ["${paths.geometry}"]
    plots: [{"${paths.figures_dir}/fig_2_2_test_cases.png": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/geometry.json": {cache: false}}]

  excitation:
    cmd: python stages/excitation.py profile=${profile}
    deps: [stages/excitation.py, src/ddtp/pipeline/excitation.py, src/ddtp/excitation, src/ddtp/experiments,
      src/ddtp/geometry, src/ddtp/plant, "${paths.geometry}"]
    params: [{conf/excitation/default.yaml: null}, {conf/plant/stage_twin.yaml: [input_rate_hz, workspace, limits]},
      {"conf/profile/${profile}.yaml": [excitation]}]
    outs: ["${paths.inputs_dir}/gen1.parquet"]
    metrics: [{"${paths.metrics_dir}/excitation.json": {cache: false}}]

  # the input sets logged on the twin or your machine (experiments.source): gen1 (Sec. 2.3), then the optimised ones
  experiments:
    foreach: [gen1, gen2, gen3]
    do:
      meta: {timed: true}
      cmd: python stages/experiments.py profile=${profile} experiments.set=${item}
      deps: [stages/experiments.py, src/ddtp/pipeline/experiments.py, src/ddtp/plant, src/ddtp/experiments,
        src/ddtp/machine.py, src/ddtp/geometry, src/ddtp/plotting/chapter2.py, "${paths.inputs_dir}/${item}.parquet",
        "${paths.machine_dir}"]
      # &twin: the plant keys the twin reads (all but its calibration targets)
      params: [{conf/experiments/default.yaml: [source, machine, seed, batch_size, validation_fraction,
          sample_figure_count]}, {conf/plant/stage_twin.yaml: &twin [control_rate_hz, input_rate_hz, log_rate_hz,
          encoder_resolution_m, velocity_filter_hz, workspace, limits, noise, x, y]}]
      outs: ["${paths.logs_dir}/${item}.parquet"]
      plots: [{"${paths.figures_dir}/fig_2_5_training_data_${item}.png": {cache: false}}]
      metrics: [{"${paths.metrics_dir}/experiments_${item}.json": {cache: false}}]

  # the twin against the thesis's machine: fails when it misses a target (plant.calibration)
  twin_calibration:
    cmd: python stages/twin_calibration.py profile=${profile}
    deps: [stages/twin_calibration.py, src/ddtp/pipeline/twin_calibration.py, src/ddtp/plant, src/ddtp/geometry,
      src/ddtp/experiments, src/ddtp/optim, src/ddtp/sysid, src/ddtp/model, src/ddtp/ilc,
      src/ddtp/plotting/chapter2.py, src/ddtp/reports.py, src/ddtp/templates/twin_calibration.md.j2,
      "${paths.thesis_results}", "${paths.geometry}", "${paths.linear_model}"]
    params: [{conf/plant/stage_twin.yaml: null},
      {conf/optim/default.yaml: [tolerance_m, v_max_m_s, input_limit_margin, settle_s, stage1, tradeoff]},
      {"conf/profile/${profile}.yaml": [plant, optim]}]
    outs: [{"${paths.reports_dir}/twin_calibration.md": {cache: false}}]
    plots: [{"${paths.figures_dir}/twin_calibration.png": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/twin_calibration.json": {cache: false}}]

  sysid:
    meta: {timed: true}
    cmd: python stages/sysid.py profile=${profile}
    deps: [stages/sysid.py, src/ddtp/pipeline/sysid.py, src/ddtp/sysid, src/ddtp/experiments, src/ddtp/geometry,
      src/ddtp/model/accuracy.py, src/ddtp/plotting/chapter2.py, src/ddtp/reports.py, src/ddtp/templates/sysid.md.j2,
      "${paths.logs_dir}/gen1.parquet"]
    params: [{conf/sysid/n4sid.yaml: null}, {conf/plant/stage_twin.yaml: [log_rate_hz]},
      {"conf/profile/${profile}.yaml": [sysid]}]
    outs: ["${paths.linear_model}", {"${paths.reports_dir}/sysid.md": {cache: false}}]
    plots: [{"${paths.figures_dir}/sysid_singular_values.png": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/sysid.json": {cache: false}}]

  train_gen1:
    meta: {timed: true}
    cmd: python stages/train.py profile=${profile}
    deps: [stages/train.py, src/ddtp/pipeline/train.py, src/ddtp/model, src/ddtp/experiments,
      "${paths.logs_dir}/gen1.parquet"]
    params: [{conf/model/nl2.yaml: null}, {conf/train/default.yaml: null}, {"conf/profile/${profile}.yaml": [train]}]
    outs: ["${paths.ann_dir}/nl2_gen1"]
    metrics: [{"${paths.metrics_dir}/train_nl2_gen1.json": {cache: false}}]

  # the retraining cycle (Sec. 2.3-2.4): generation k optimises the training shapes, k+1 continues from k on all logs
  retrain_inputs:
    foreach:
      gen2: {k: 2, prev: gen1}
      gen3: {k: 3, prev: gen2}
    do:
      cmd: python stages/retrain_inputs.py profile=${profile} retrain.generation=${item.k}
      deps: [stages/retrain_inputs.py, src/ddtp/pipeline/retrain_inputs.py, src/ddtp/optim, src/ddtp/model,
        src/ddtp/sysid, src/ddtp/geometry, src/ddtp/experiments, "${paths.geometry}", "${paths.linear_model}",
        "${paths.ann_dir}/nl2_${item.prev}"]
      # &two_stage: the problems (2.8) and (2.10) and their solvers' settings
      params: [{conf/retrain/default.yaml: null},
        {conf/optim/default.yaml: &two_stage [tolerance_m, v_max_m_s, input_limit_margin, settle_s, stage1, stage2]},
        {conf/plant/stage_twin.yaml: [input_rate_hz, workspace, limits]}, {conf/model/nl2.yaml: [history]},
        {"conf/profile/${profile}.yaml": [retrain, optim]}]
      outs: ["${paths.inputs_dir}/${key}.parquet"]
      metrics: [{"${paths.metrics_dir}/retrain_inputs_${key}.json": {cache: false}}]

  train_opt:
    foreach:
      gen2: {k: 2, prev: gen1, sets: "[gen1,gen2]", repeat: "+train.repeat.gen2=25"}
      gen3: {k: 3, prev: gen2, sets: "[gen1,gen2,gen3]", repeat: "+train.repeat.gen2=25 +train.repeat.gen3=25"}
    do:
      cmd: python stages/train.py profile=${profile} train.generation=${item.k} train.datasets=${item.sets}
        train.init_from=${paths.ann_dir}/nl2_${item.prev} ${item.repeat}
      deps: [stages/train.py, src/ddtp/pipeline/train.py, src/ddtp/model, src/ddtp/experiments,
        "${paths.logs_dir}/gen1.parquet", "${paths.logs_dir}/gen2.parquet", "${paths.logs_dir}/${key}.parquet",
        "${paths.ann_dir}/nl2_${item.prev}"]
      params: [{conf/model/nl2.yaml: null}, {conf/train/default.yaml: null},
        {"conf/profile/${profile}.yaml": [train]}]
      outs: ["${paths.ann_dir}/nl2_${key}"]
      metrics: [{"${paths.metrics_dir}/train_nl2_${key}.json": {cache: false}}]

  # Table 2.1 and Fig. 2.6's training curve
  model_accuracy:
    cmd: python stages/model_accuracy.py profile=${profile}
    deps: [stages/model_accuracy.py, src/ddtp/pipeline/model_accuracy.py, src/ddtp/model, src/ddtp/sysid,
      src/ddtp/experiments, src/ddtp/geometry, src/ddtp/plant, src/ddtp/reports.py, src/ddtp/report/table_2_1.py,
      src/ddtp/templates/table_2_1.md.j2, src/ddtp/plotting/chapter2.py, "${paths.thesis_results}",
      "${paths.logs_dir}/gen1.parquet", "${paths.linear_model}", "${paths.ann_dir}/nl2_gen1",
      "${paths.metrics_dir}/train_nl2_gen1.json", "${paths.ann_dir}/nl2_gen3", "${paths.results_dir}/a_max_1.npz",
      "${paths.results_dir}/a_max_3.npz"]
    params: [{conf/optim/default.yaml: [results.table_a_max]}, {conf/optim/links.yaml: [results.ann]},
      {conf/plant/stage_twin.yaml: [log_rate_hz, input_rate_hz, calibration.lti_over_ann_min,
      calibration.ann_sigma_max_um, calibration.models_fail_on_miss]}, {conf/sysid/n4sid.yaml: [dataset]},
      {"conf/profile/${profile}.yaml": [sysid, plant]}, {conf/model/nl2.yaml: [name, history, rate_hz]},
      {conf/train/default.yaml: [generation]}]
    outs: [{"${paths.tables_dir}/table_2_1.md": {cache: false}}, {"${paths.tables_dir}/table_2_1.csv": {cache: false}}]
    plots: [{"${paths.figures_dir}/train_nl2_gen1.png": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/model_accuracy.json": {cache: false}}]

  # reports/benchmarks.md: the twin, the solvers, training, the OB-ILC step and the drone's loop
  benchmarks:
    meta: {timed: true}
    cmd: python stages/benchmarks.py profile=${profile}
    deps: [stages/benchmarks.py, src/ddtp/pipeline/benchmarks.py, src/ddtp/plant, src/ddtp/experiments,
      src/ddtp/optim, src/ddtp/geometry, src/ddtp/sysid, src/ddtp/model, src/ddtp/drone, src/ddtp/reports.py,
      src/ddtp/timing.py, src/ddtp/benchmarks.py, src/ddtp/templates/benchmarks.md.j2, "${paths.geometry}",
      "${paths.linear_model}", "${paths.inputs_dir}/gen1.parquet", "${paths.metrics_dir}/experiments_gen1.json",
      "${paths.metrics_dir}/sysid.json", "${paths.metrics_dir}/train_nl2_gen1.json",
      "${paths.metrics_dir}/ch2_results_a_max_1.json", "${paths.metrics_dir}/ch2_results_a_max_3.json",
      "${paths.metrics_dir}/benchmarks_stage2.json", "${paths.metrics_dir}/ilc_sim_models.json",
      "${paths.metrics_dir}/ilc_sim_inits.json", "${paths.metrics_dir}/ilc_sim_stepsize.json",
      "${paths.metrics_dir}/ilc_twin_inits.json", "${paths.metrics_dir}/drone_flight_dem_square_wave.json",
      "${paths.metrics_dir}/drone_flight_dem_greedy.json",
      "${paths.metrics_dir}/drone_flight_dem_receding_horizon.json",
      "${paths.metrics_dir}/drone_flight_sand_square_wave.json", "${paths.metrics_dir}/drone_flight_sand_greedy.json",
      "${paths.metrics_dir}/drone_flight_sand_receding_horizon.json"]
    params: [{conf/optim/default.yaml: [tolerance_m, a_max_m_s2, v_max_m_s, input_limit_margin, settle_s, stage1,
      stage2, results]}, {conf/optim/links.yaml: null}, {conf/benchmarks/default.yaml: null},
      {conf/ilc/default.yaml: [settings]}, {conf/ilc/links.yaml: [settings]}, {conf/plant/stage_twin.yaml: *twin},
      {conf/drone/default.yaml: null}, {"conf/profile/${profile}.yaml": [drone, optim, benchmarks]}]
    outs: [{"${paths.reports_dir}/benchmarks.md": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/benchmarks.json": {cache: false}}]

  # stage 2 (2.10) against IPOPT, the short version (`make bench-stage2` runs the long one outside the DAG)
  bench_stage2:
    meta: {timed: true}
    cmd: python stages/bench_stage2.py profile=${profile}
    deps: [stages/bench_stage2.py, src/ddtp/pipeline/bench_stage2.py, src/ddtp/optim, src/ddtp/model, src/ddtp/sysid,
      src/ddtp/geometry, src/ddtp/reports.py, src/ddtp/templates/benchmarks_stage2.md.j2, "${paths.geometry}",
      "${paths.linear_model}", "${paths.ann_dir}/nl2_gen3"]
    params: [{conf/optim/default.yaml: [a_max_m_s2, tolerance_m, v_max_m_s, input_limit_margin, settle_s, stage1,
      stage2]}, {conf/optim/links.yaml: [results.ann]}, {"conf/profile/${profile}.yaml": [benchmarks, optim]},
      {conf/benchmarks/default.yaml: [stage2]}, {conf/plant/stage_twin.yaml: [input_rate_hz, workspace, limits]}]
    outs: [{"${paths.reports_dir}/benchmarks_stage2.md": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/benchmarks_stage2.json": {cache: false}}]

  # Sec. 2.5: every test shape at one a_max of the sweep (optim.tradeoff.a_max): stage 1 -> stage 2 -> twin
  ch2_results:
    foreach: ${tradeoff.a_max}
    do:
      meta: {timed: true}
      cmd: python stages/ch2_results.py profile=${profile} optim.a_max_m_s2=${item}
      deps: [stages/ch2_results.py, src/ddtp/pipeline/ch2_results.py, src/ddtp/optim, src/ddtp/model, src/ddtp/sysid,
        src/ddtp/geometry, src/ddtp/plant, "${paths.geometry}", "${paths.linear_model}", "${paths.ann_dir}/nl2_gen3"]
      params: [{conf/optim/default.yaml: [results, tolerance_m, v_max_m_s, input_limit_margin, settle_s, stage1,
        stage2]}, {conf/optim/links.yaml: [results]}, {conf/plant/stage_twin.yaml: *twin},
        {conf/model/nl2.yaml: [history]}, {"conf/profile/${profile}.yaml": [optim]}]
      outs: ["${paths.results_dir}/a_max_${item}.npz"]
      metrics: [{"${paths.metrics_dir}/ch2_results_a_max_${item}.json": {cache: false}}]

  # Table 2.2, Figs 2.6, 2.8-2.11 and the headline numbers from the ch2_results sweep (2.9, 2.10b: airfoil, undeclared)
  ch2_report:
    cmd: python stages/ch2_report.py profile=${profile}
    deps: [stages/ch2_report.py, src/ddtp/pipeline/ch2_report.py, src/ddtp/plant, src/ddtp/geometry, src/ddtp/optim,
      src/ddtp/model, src/ddtp/sysid, src/ddtp/experiments, src/ddtp/plotting/chapter2.py, src/ddtp/reports.py,
      src/ddtp/templates/table_2_2.md.j2, src/ddtp/templates/ch2_tradeoff.md.j2, "${paths.thesis_results}",
      "${paths.geometry}", "${paths.results_dir}", "${paths.ann_dir}/nl2_gen3",
      "${paths.metrics_dir}/ch2_results_a_max_1.json", "${paths.metrics_dir}/ch2_results_a_max_3.json",
      "${paths.metrics_dir}/train_nl2_gen2.json", "${paths.metrics_dir}/train_nl2_gen3.json"]
    params: [{conf/optim/default.yaml: [tradeoff, results, tolerance_m, settle_s, v_max_m_s, input_limit_margin]},
      {conf/optim/links.yaml: [results.ann]}, {conf/plant/stage_twin.yaml: *twin}, {conf/model/nl2.yaml: [history]},
      {"conf/profile/${profile}.yaml": [optim]}]
    outs: [{"${paths.tables_dir}/table_2_2.md": {cache: false}},
      {"${paths.tables_dir}/ch2_tradeoff.md": {cache: false}}]
    plots: [{"${paths.figures_dir}/fig_2_6_ann_sigma.png": {cache: false}},
      {"${paths.figures_dir}/fig_2_8_letter_r.png": {cache: false}},
      {"${paths.figures_dir}/fig_2_10a_letter_r.png": {cache: false}},
      {"${paths.figures_dir}/fig_2_11_tradeoff.png": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/table_2_2.json": {cache: false}},
      {"${paths.metrics_dir}/ch2_tradeoff.json": {cache: false}}]

  # each departure from (2.8) and (2.10) switched back alone (conf/optim/default.yaml ablation)
  ablation:
    cmd: python stages/ablation.py profile=${profile}
    deps: [stages/ablation.py, src/ddtp/pipeline/ablation.py, src/ddtp/optim, src/ddtp/model, src/ddtp/sysid,
      src/ddtp/geometry, src/ddtp/plant, src/ddtp/reports.py, src/ddtp/templates/ablation.md.j2, "${paths.geometry}",
      "${paths.linear_model}", "${paths.ann_dir}/nl2_gen3"]
    params: [{conf/optim/default.yaml: [ablation, results, tolerance_m, v_max_m_s, input_limit_margin, settle_s,
      stage1, stage2]}, {conf/optim/links.yaml: [results]}, {conf/plant/stage_twin.yaml: *twin},
      {conf/model/nl2.yaml: [history]}, {"conf/profile/${profile}.yaml": [optim]}]
    outs: [{"${paths.tables_dir}/ablation.md": {cache: false}}, {"${paths.tables_dir}/ablation.csv": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/ablation.json": {cache: false}}]

  # Fig. 2.12: stage 1 with a receding horizon against the one-shot solve
  horizon_study:
    cmd: python stages/horizon_study.py profile=${profile}
    deps: [stages/horizon_study.py, src/ddtp/pipeline/horizon_study.py, src/ddtp/optim, src/ddtp/sysid,
      src/ddtp/geometry, src/ddtp/model, src/ddtp/experiments, src/ddtp/plotting/chapter2.py, "${paths.geometry}",
      "${paths.linear_model}"]
    params: [{conf/optim/default.yaml: [horizon_study, a_max_m_s2, v_max_m_s, input_limit_margin, settle_s, stage1,
      results.shapes]}, {conf/plant/stage_twin.yaml: [workspace, limits]}, {"conf/profile/${profile}.yaml": [optim]}]
    plots: [{"${paths.figures_dir}/fig_2_12_horizon.png": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/horizon_study.json": {cache: false}}]

  # NL1 (80-sample history) for Chapter 3, on the data of all three generations
  train_nl1:
    cmd: python stages/train.py profile=${profile} model=nl1 train.generation=3 train.datasets=[gen1,gen2,gen3]
      +train.repeat.gen2=25 +train.repeat.gen3=25
    deps: [stages/train.py, src/ddtp/pipeline/train.py, src/ddtp/model, src/ddtp/experiments,
      "${paths.logs_dir}/gen1.parquet", "${paths.logs_dir}/gen2.parquet", "${paths.logs_dir}/gen3.parquet"]
    params: [{conf/model/nl1.yaml: null}, {conf/train/default.yaml: null}, {"conf/profile/${profile}.yaml": [train]}]
    outs: ["${paths.ann_dir}/nl1_gen3"]
    metrics: [{"${paths.metrics_dir}/train_nl1_gen3.json": {cache: false}}]

  # ------------------------------------------------------------------------------ Chapter 3 ----
  # Table 3.1 (the three models' sigma on held-out twin data) and Fig. 3.10 (NL1 along a ramp family)
  ilc_models:
    cmd: python stages/ilc_models.py profile=${profile}
    deps: [stages/ilc_models.py, src/ddtp/pipeline/ilc_models.py, src/ddtp/ilc/analysis.py, src/ddtp/ilc/gradients.py,
      src/ddtp/model, src/ddtp/sysid, src/ddtp/experiments, src/ddtp/plotting/chapter3.py, src/ddtp/reports.py,
      src/ddtp/templates/table_3_1.md.j2, "${paths.thesis_results}", "${paths.logs_dir}/gen1.parquet",
      "${paths.logs_dir}/gen2.parquet", "${paths.logs_dir}/gen3.parquet", "${paths.linear_model}",
      "${paths.ann_dir}/nl1_gen3", "${paths.ann_dir}/nl2_gen3"]
    params: [{conf/ilc/default.yaml: [table_3_1, staircase, gradients.nl1, gradients.lm]},
      {conf/ilc/links.yaml: [processes.nl2.model, gradients.nl1, gradients.lm]},
      {conf/plant/stage_twin.yaml: [input_rate_hz]}]
    outs: [{"${paths.tables_dir}/table_3_1.md": {cache: false}}, {"${paths.tables_dir}/table_3_1.csv": {cache: false}}]
    plots: [{"${paths.figures_dir}/fig_3_10_nl1_staircase.png": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/ilc_models.json": {cache: false}}]

  # the campaigns' targets and initial inputs: constant speed, stage 1, stage 2 with NL1 and with NL2
  ilc_inits:
    cmd: python stages/ilc_inits.py profile=${profile}
    deps: [stages/ilc_inits.py, src/ddtp/pipeline/ilc_inits.py, src/ddtp/ilc/inits.py, src/ddtp/ilc/settings.py,
      src/ddtp/optim, src/ddtp/model, src/ddtp/sysid, src/ddtp/geometry, "${paths.geometry}", "${paths.linear_model}",
      "${paths.ann_dir}/nl1_gen3", "${paths.ann_dir}/nl2_gen3"]
    params: [{conf/ilc/default.yaml: [shape, durations_s, inits, campaigns, settings]},
      {conf/ilc/links.yaml: [inits, settings]},
      {conf/optim/default.yaml: [tolerance_m, v_max_m_s, settle_s, stage1, stage2]},
      {conf/plant/stage_twin.yaml: [input_rate_hz, workspace, limits]},
      {"conf/profile/${profile}.yaml": [optim, ilc]}]
    outs: ["${paths.ilc_dir}/inits.npz"]
    metrics: [{"${paths.metrics_dir}/ilc_inits.json": {cache: false}}]

  # one OB-ILC campaign per entry of conf/ilc/default.yaml campaigns (simulation: NL2 true; twin)
  ilc_campaign:
    foreach: ${campaigns}
    do:
      meta: {timed: true}
      cmd: python stages/ilc_campaign.py profile=${profile} ilc.campaign=${key}
      deps: [stages/ilc_campaign.py, src/ddtp/pipeline/ilc_campaign.py, src/ddtp/ilc/campaign.py,
        src/ddtp/ilc/gradients.py, src/ddtp/ilc/obilc.py, src/ddtp/ilc/seeds.py, src/ddtp/ilc/settings.py,
        src/ddtp/ilc/summary.py, src/ddtp/model, src/ddtp/sysid, src/ddtp/plant, "${paths.ilc_dir}/inits.npz",
        "${paths.linear_model}", "${paths.ann_dir}/nl1_gen3", "${paths.ann_dir}/nl2_gen3"]
      params: [{conf/ilc/default.yaml: [settings, seeds, gradients, "campaigns.${key}", "processes.${item.process}"]},
        {conf/ilc/links.yaml: [settings, gradients, "processes.${item.process}"]},
        {conf/plant/stage_twin.yaml: *twin}, {"conf/profile/${profile}.yaml": [ilc]}]
      outs: ["${paths.ilc_dir}/${key}.npz"]
      metrics: [{"${paths.metrics_dir}/ilc_${key}.json": {cache: false}}]

  # Figs 3.3-3.9, 3.11, 3.12 and the campaigns' table beside the thesis
  ilc_figures:
    cmd: python stages/ilc_figures.py profile=${profile}
    deps: [stages/ilc_figures.py, src/ddtp/pipeline/ilc_figures.py, src/ddtp/ilc/findings.py, src/ddtp/ilc/seeds.py,
      src/ddtp/ilc/settings.py, src/ddtp/ilc/summary.py, src/ddtp/plotting/chapter3.py, src/ddtp/reports.py,
      src/ddtp/templates/ilc_campaigns.md.j2, "${paths.thesis_results}", "${paths.ilc_dir}"]
    params: [{conf/ilc/default.yaml: [durations_s, settings, processes.nl2.disturbance_um, campaigns]},
      {conf/ilc/links.yaml: [settings]}, {conf/plant/stage_twin.yaml: [input_rate_hz]}]
    outs: [{"${paths.tables_dir}/ilc_campaigns.md": {cache: false}},
      {"${paths.tables_dir}/ilc_campaigns.csv": {cache: false}}]
    plots: [{"${paths.figures_dir}/fig_3_3_sim_models.png": {cache: false}},
      {"${paths.figures_dir}/fig_3_4_sim_inits.png": {cache: false}},
      {"${paths.figures_dir}/fig_3_5_sim_error_lm.png": {cache: false}},
      {"${paths.figures_dir}/fig_3_6_sim_error_nl1.png": {cache: false}},
      {"${paths.figures_dir}/fig_3_7_sim_detail.png": {cache: false}},
      {"${paths.figures_dir}/fig_3_8_sim_stepsize.png": {cache: false}},
      {"${paths.figures_dir}/fig_3_9_sim_stepsize_c.png": {cache: false}},
      {"${paths.figures_dir}/fig_3_11_twin_inits.png": {cache: false}},
      {"${paths.figures_dir}/fig_3_12_twin_models.png": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/ilc_figures.json": {cache: false}}]

  # ------------------------------------------------------------------------------ Chapter 4 ----
  # per scene (conf/drone/scene/): the pile, its true volume (4.1), slopes and sigma_t (Fig 4.4), its survey (Fig 4.11)
  drone_terrain:
    foreach: ${scenes}
    do:
      cmd: python stages/drone_terrain.py profile=${profile} drone/scene=${item}
      deps: [stages/drone_terrain.py, src/ddtp/pipeline/drone_terrain.py, src/ddtp/drone,
        src/ddtp/plotting/chapter3.py, src/ddtp/plotting/chapter4.py]
      params: [{conf/drone/default.yaml: null}, {"conf/drone/scene/${item}.yaml": null},
        {"conf/profile/${profile}.yaml": [drone]}]
      outs: ["${paths.drone_dir}/${item}/terrain.npz", "${paths.drone_dir}/${item}/survey.npz"]
      plots: [{"${paths.figures_dir}/fig_4_4_slopes_${item}.png": {cache: false}}]
      metrics: [{"${paths.metrics_dir}/drone_terrain_${item}.json": {cache: false}}]

  # Sigma^chi (4.6), q_pos and C_free (4.7) over the hall at the flight altitude and yaw
  drone_localisation:
    foreach: ${scenes}
    do:
      cmd: python stages/drone_localisation.py profile=${profile} drone/scene=${item}
      deps: [stages/drone_localisation.py, src/ddtp/pipeline/drone_localisation.py, src/ddtp/drone,
        "${paths.drone_dir}/${item}/terrain.npz"]
      params: [{conf/drone/default.yaml: null}, {"conf/drone/scene/${item}.yaml": null},
        {"conf/profile/${profile}.yaml": [drone]}]
      outs: ["${paths.drone_dir}/${item}/free_space.npz"]
      metrics: [{"${paths.metrics_dir}/drone_localisation_${item}.json": {cache: false}}]

  # the flights of one planner over one scene, once per seed: twin, LiDAR, fusion (4.15), GP (4.13), volume (4.14)
  drone_flight:
    matrix:
      scene: ${scenes}
      planner: [square_wave, greedy, receding_horizon]
    meta: {timed: true}
    cmd: python stages/drone_flight.py profile=${profile} drone/scene=${item.scene} drone.planner=${item.planner}
    deps: [stages/drone_flight.py, src/ddtp/pipeline/drone_flight.py, src/ddtp/drone,
      "${paths.drone_dir}/${item.scene}/terrain.npz", "${paths.drone_dir}/${item.scene}/free_space.npz"]
    params: [{conf/drone/default.yaml: null}, {"conf/drone/scene/${item.scene}.yaml": null},
      {"conf/profile/${profile}.yaml": [drone]}]
    outs: ["${paths.drone_dir}/${item.scene}/flight_${item.planner}.npz"]
    metrics: [{"${paths.metrics_dir}/drone_flight_${item.scene}_${item.planner}.json": {cache: false}}]

  # Figs 4.1, 4.2, 4.5-4.12 and the volume table beside the thesis, from each scene's terrain, survey, C_free, flights
  drone_report:
    cmd: python stages/drone_report.py profile=${profile}
    deps: [stages/drone_report.py, src/ddtp/pipeline/drone_report.py, src/ddtp/drone, src/ddtp/plotting/chapter3.py,
      src/ddtp/plotting/chapter4.py, src/ddtp/reports.py, src/ddtp/templates/volume.md.j2, "${paths.thesis_results}",
      "${paths.drone_dir}"]
    params: [{conf/drone/default.yaml: null}, {"conf/profile/${profile}.yaml": [drone]}]
    outs: [{"${paths.tables_dir}/volume.md": {cache: false}}, {"${paths.tables_dir}/volume.csv": {cache: false}},
      {"${paths.tables_dir}/volume_flights.csv": {cache: false}}]
    plots: [{"${paths.figures_dir}/fig_4_1_scene.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_2_camera_view.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_5_truth_qpos.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_6_maps_square_wave.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_7_maps_greedy.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_7b_maps_receding_horizon.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_8_volume.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_9_maps_sand_square_wave.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_10_maps_sand_greedy.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_10b_maps_sand_receding_horizon.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_11_survey_dem.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_11_survey_sand.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_12_survey_heights_dem.png": {cache: false}},
      {"${paths.figures_dir}/fig_4_12_survey_heights_sand.png": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/drone_report.json": {cache: false}}]

  # sigma^V over random halls in the sand scene's hall (a scene's seeds share one terrain): both estimators' z
  drone_calibration:
    cmd: python stages/drone_calibration.py profile=${profile} drone/scene=sand
    deps: [stages/drone_calibration.py, src/ddtp/pipeline/drone_calibration.py, src/ddtp/drone,
      src/ddtp/plotting/chapter3.py, src/ddtp/plotting/chapter4.py, src/ddtp/reports.py,
      src/ddtp/templates/volume_calibration.md.j2, "${paths.drone_dir}/sand/free_space.npz"]
    params: [{conf/drone/default.yaml: null}, {conf/drone/scene/sand.yaml: null},
      {"conf/profile/${profile}.yaml": [drone]}]
    outs: [{"${paths.tables_dir}/volume_calibration.md": {cache: false}},
      {"${paths.tables_dir}/volume_calibration.csv": {cache: false}}]
    plots: [{"${paths.figures_dir}/fig_volume_calibration.png": {cache: false}}]
    metrics: [{"${paths.metrics_dir}/drone_calibration.json": {cache: false}}]

  # the networks in MLflow's model registry (PyTorch flavour, alias gen<g>), the linear model with its poles
  register_models:
    cmd: python stages/register_models.py profile=${profile}
    deps: [stages/register_models.py, src/ddtp/pipeline/register_models.py, src/ddtp/registry.py, src/ddtp/model,
      src/ddtp/sysid, "${paths.ann_dir}", "${paths.linear_model}"]
    metrics: [{"${paths.metrics_dir}/register_models.json": {cache: false}}]

  # ------------------------------------------------------------------------------ the report ----
  # reports/index.{md,html} from every table, figure and metrics file (`make timing` reruns it after)
  report:
    cmd: python stages/report.py profile=${profile}
    deps: [stages/report.py, src/ddtp/pipeline/report.py, src/ddtp/report, src/ddtp/reports.py,
      "${paths.thesis_results}", "${paths.thesis_figures}", "${paths.tables_dir}", "${paths.figures_dir}",
      "${paths.metrics_dir}", "${paths.reports_dir}/twin_calibration.md", "${paths.reports_dir}/sysid.md"]
    params: [{conf/report/default.yaml: null}]
    outs: [{"${paths.report_md}": {cache: false}}, "${paths.report_html}"]  # the html (4 MB, its figures inside) in DVC, not git
    metrics: [{"${paths.report_json}": {cache: false}}]
