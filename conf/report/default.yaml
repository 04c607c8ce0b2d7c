# The results page, reports/index.{md,html} (ddtp.report; schema: ddtp.report.settings.ReportSettings).
# A claim's `thesis` is a JMESPath query into thesis_results.yaml, its `ours` "<metrics stem>:<query>"
# into reports/metrics/<stem>.json (https://jmespath.org).  `better`: which way beats the thesis;
# `why`: the cause when ours differs, in words (the numbers come from the queries, never from here).
chapters:
  "2": "Chapter 2: data-driven models and the two-stage optimisation of the reference"
  "3": "Chapter 3: optimisation-based ILC"
  "4": "Chapter 4: volume estimation by a quadcopter"
tables:
  - 2:twin_calibration.md
  - 2:sysid.md
  - 2:tables/table_2_1.md
  - 2:tables/table_2_2.md
  - 2:tables/ch2_tradeoff.md
  - 2:tables/ablation.md
  - 3:tables/table_3_1.md
  - 3:tables/ilc_campaigns.md
  - 4:tables/volume.md
  - 4:tables/volume_calibration.md

claims:
  # ---------------------------------------------------------------------------------- Chapter 2 --
  - chapter: 2
    text: "Accuracy gained at equal time, letters and airfoil over the a_max sweep (Sec. 2.5)"
    thesis: chapter_2_headlines.accuracy_gain_same_time_pct
    ours: "ch2_tradeoff:points.*[].accuracy_gain_pct"
    unit: "%"
    better: higher
    why: &twin >-
      The twin is more nearly linear and easier to predict than the thesis's machine (see the linear model's σ
      above), so its non-optimised error is larger against what the ANN corrects; recalibrating the twin to
      the thesis's machine is an open issue.
  - chapter: 2
    text: "Time needed for equal accuracy, share of the non-optimised input's (Sec. 2.5)"
    thesis: chapter_2_headlines.time_fraction_same_accuracy_pct
    ours: "ch2_tradeoff:points.*[].time_fraction_pct"
    unit: "%"
    better: lower
    why: *twin
  - chapter: 2
    text: "Table 2.2: L2 deviation reduced by the optimised input, same T, every shape and a_max"
    thesis: "table_2_2.rows[*].L2"
    ours: 'table_2_2:rows[*]."L2 %"'
    pairwise: true            # the same shapes/axes in the same order
    unit: "%"
    better: higher
    why: *twin
  - chapter: 2
    text: "Table 2.1: the ANN's prediction σ on validation data, x and y"
    thesis: "table_2_1.rows[?model=='nonlinear'].train_val_sigma"
    ours: "model_accuracy:nonlinear.validation.sigma_um"
    pairwise: true            # x with x, y with y
    unit: µm
    better: lower
  - chapter: 2
    text: "Table 2.1: the linear model's prediction σ on its training set, x and y"
    thesis: "table_2_1.rows[?model=='linear'].train_val_sigma"
    ours: "model_accuracy:linear.train.sigma_um"
    pairwise: true            # x with x, y with y
    unit: µm
    why: *twin
  - chapter: 2
    text: "Table 2.1: the ANN's σ on the letters after optimisation at a_max 1, x and y"
    thesis: "table_2_1.rows[?model=='nonlinear'].amax1_sigma"
    ours: "model_accuracy:nonlinear.amax1.sigma_um"
    pairwise: true            # x with x, y with y
    unit: µm
    better: lower
  - chapter: 2
    text: "Stage 1 (2.8) at N = 1000 points, solve time (thesis: i9-9900K; here: this machine)"
    thesis: chapter_2_headlines.timings.stage1_s
    ours: 'benchmarks:stage1[?N==`1000`]."total s"'
    unit: s
    better: lower
    why: The thesis's timings are its own workstation's; ours are this machine's.
  # ---------------------------------------------------------------------------------- Chapter 3 --
  - chapter: 3
    text: "LM gradients end lower than NL1's, simulation (NL2 as the process), non-optimised start (Fig. 3.3)"
    thesis: chapter_3_headlines.finding
    ours: "ilc_sim_models:min_by(values(runs)[?gradient=='LM'], &rms_after_um).rms_after_um < min_by(values(runs)[?gradient=='NL1'], &rms_after_um).rms_after_um"
    why: &gradients >-
      The two gradients end close together (the campaigns' table), from one seed: which steers better is
      not resolved on this twin.
  - chapter: 3
    text: "LM gradients end lower than NL1's, on the twin (the thesis's experiment, Fig. 3.12)"
    thesis: chapter_3_headlines.finding
    ours: "ilc_twin_models:min_by(values(runs)[?gradient=='LM'], &rms_after_um).rms_after_um < min_by(values(runs)[?gradient=='NL1'], &rms_after_um).rms_after_um"
    why: *gradients
  - chapter: 3
    text: "Best step-size exponent c of η_k = η₀ k^-c, lowest rms after the last iteration (Fig. 3.9)"
    thesis: chapter_3_headlines.best_step_size_c
    ours: "ilc_sim_stepsize:min_by(values(runs), &rms_after_um).c"
    why: >-
      One seed per c, and every c ends close to the others (the campaigns' table), so the best c is not resolved here.
  - chapter: 3
    text: "Letter r in 0.783 s at constant speed on the machine, rms before the ILC (Fig. 3.11)"
    thesis: "chapter_3_headlines.experimental_letter_r_0783s.non_optimized[0]"
    ours: "ilc_twin_inits:values(runs)[?init=='constant_speed'].rms_before_um"
    unit: µm
    tolerance: 0.2
    why: *twin
  - chapter: 3
    text: "The same after nine LM-gradient iterations (Fig. 3.11)"
    thesis: "chapter_3_headlines.experimental_letter_r_0783s.non_optimized[1]"
    ours: "ilc_twin_inits:values(runs)[?init=='constant_speed'].rms_um[9]"
    unit: µm
    better: lower
    tolerance: 0.2
    why: *twin
  - chapter: 3
    text: "Starting from stage 2 (NL2), rms before the ILC (Fig. 3.11)"
    thesis: "chapter_3_headlines.experimental_letter_r_0783s.second_stage_nl2[0]"
    ours: "ilc_twin_inits:values(runs)[?init=='stage2_nl2'].rms_before_um"
    unit: µm
    better: lower
    tolerance: 0.2
  - chapter: 3
    text: "Starting from stage 2 (NL2), rms after nine iterations (Fig. 3.11)"
    thesis: "chapter_3_headlines.experimental_letter_r_0783s.second_stage_nl2[1]"
    ours: "ilc_twin_inits:values(runs)[?init=='stage2_nl2'].rms_um[9]"
    unit: µm
    better: lower
    tolerance: 0.2
  - chapter: 3
    text: "Simulation: rms of the LM time-optimal start (Fig. 3.4)"
    thesis: chapter_3_headlines.sim_initial_rms_um.lm_time_optimal
    ours: "ilc_sim_inits:values(runs)[?init=='stage1'].rms_before_um"
    unit: µm
    why: >-
      The thesis's simulated LM time-optimal start errs by millimetres; ours (stage 1 with the linear model
      identified from the twin's logs) errs far less.  The cause is not established.
  # ---------------------------------------------------------------------------------- Chapter 4 --
  - chapter: 4
    text: "Volume error |μ^V − V| / V, square wave (Sec. 4.6; here the mean over the seeds, the thesis one flight)"
    thesis: chapter_4_headlines.square_wave.relative_error_pct
    ours: "drone_report:abs(dem.square_wave.rel_error_pct_mean)"
    unit: "%"
    better: lower
  - chapter: 4
    text: "Volume error |μ^V − V| / V, greedy planner (Sec. 4.6; here the mean over the seeds, the thesis one flight)"
    thesis: chapter_4_headlines.greedy.relative_error_pct
    ours: "drone_report:abs(dem.greedy.rel_error_pct_mean)"
    unit: "%"
    better: lower
  - chapter: 4
    text: "The greedy planner ends with a lower σ^V than the square wave (Sec. 4.6)"
    thesis: "chapter_4_headlines.greedy.sigma_over_mu_pct < chapter_4_headlines.square_wave.sigma_over_mu_pct"
    ours: "drone_report:dem.greedy.sigma_over_mu_pct_mean < dem.square_wave.sigma_over_mu_pct_mean"
  - chapter: 4
    text: "σ^V / μ^V, square wave (Sec. 4.6)"
    thesis: chapter_4_headlines.square_wave.sigma_over_mu_pct
    ours: "drone_report:dem.square_wave.sigma_over_mu_pct_mean"
    unit: "%"
    why: &sigma >-
      σ^V of (4.14c) is overconfident here (error / σ^V in the volume table): (4.15) fuses the returns
      near a spot as independent measurements, though they share its terrain.  The calibrated estimator
      (ddtp.drone.volume) gives the wider σ^V that its errors bear out over random halls (volume_calibration.md).
  - chapter: 4
    text: "σ^V / μ^V, greedy planner (Sec. 4.6)"
    thesis: chapter_4_headlines.greedy.sigma_over_mu_pct
    ours: "drone_report:dem.greedy.sigma_over_mu_pct_mean"
    unit: "%"
    why: *sigma

comparisons:
  - title: Table 2.1
    chapter: 2
    source: tables/table_2_1.csv
    keys: [model, axis]
    # the thesis's "train/val" column: the linear model on its training set, the ANN on its validation set
    pairs: [train_sigma=thesis_train_val_sigma, val_sigma=thesis_train_val_sigma, amax1_sigma=thesis_amax1_sigma,
      amax3_sigma=thesis_amax3_sigma]
  - title: Table 2.2
    chapter: 2
    source: "table_2_2:rows"
    keys: [shape, a_max]
    pairs: ["T s=T thesis", "L1 %=L1 thesis", "L2 %=L2 thesis", "L∞ %=L∞ thesis"]
  - title: Table 3.1
    chapter: 3
    source: tables/table_3_1.csv
    keys: [model]
    pairs: [sigma_um=thesis_sigma_um]
  - title: The volume table (Sec. 4.6)
    chapter: 4
    source: tables/volume.csv
    keys: [scene, planner, estimator]
    pairs: [rel_error_pct=thesis_rel_error_pct, sigma_over_mu_pct=thesis_sigma_over_mu_pct]
