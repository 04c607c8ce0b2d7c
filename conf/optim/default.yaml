# The two-stage reference optimisation of Sec. 2.4 (ddtp.optim).  SI units unless stated.
tolerance_m: 2.0e-5           # mu of (2.8h) and (2.10c): 20 um
a_max_m_s2: 1.0               # a_max of (2.8j) and (2.10f): the accuracy/time trade-off knob
v_max_m_s: 1.5                # v_max of (2.8i) and (2.10e)
input_limit_margin: 0.97      # the input's acceleration limit is this times plant.limits.a_abs_max_m_s2
settle_s: 0.25                # the input is held this long after the end; those outputs count
stage1:
  point_spacing_tolerances: 4.0   # N = ceil(S / (this * mu)) + 1; letter r: 2 -> 503 points, 42 s; 4 -> ~250, ~8 s
  smoothness_weight: 1.0e-3   # w of (2.8a) times (N - 2), (m/s^2)^-2 s: the thesis's 1 makes T grow 30x here; 0 lets
                              # the input chatter at +-40 m/s^2 (degenerate optimum), which the ANN and the twin punish
                              # (letter h a_max 1, stage 1 alone on the twin: L2 54.8 -> 37.5 um, T 0.795 -> 0.940 s)
  tolerance_penalty: 10.0     # s per mm of excess over mu, summed over points (exact L1 penalty)
  rk4_substeps: 8
  end_condition: hold         # after the end, the held r_N keeps the model within mu of Xi_N for settle_s
                              # (rest: exact rest at Xi_N; free: nothing, T ends while the stage moves)
  initial_slowdown: 1.2       # initial guess: kinematic time law slowed by this, model inverted
  max_iter: 3000
stage2:
  max_iterations: 60
  tolerance_penalty: 100.0    # per um of excess over mu (objective in um^2)
  limit_penalty: 100.0        # per um of violation of (2.10d-f); 1e4 makes OSQP take 15k iterations
  trust_radius_um: 100.0
  osqp_eps_abs: 1.0e-2        # um; with 1e-3 / 1e-4 each QP took 2-3x the OSQP iterations, the objectives no better
  osqp_eps_rel: 1.0e-3
  input_smoothness: 1.0       # + w ||D2 r||^2 (um^2 per um^2), not in (2.10) (0 is the thesis's problem): without it
                              # stage 2 exploits the ANN with chattering inputs (letter h a_max 1, gen-3 ANN: twin L2 51 -> 33 um)
  jacobian_smoothing_um: 0.5  # the SQP's model takes the network's slope averaged over r + N(0, sigma^2) (ddtp.optim.stage2):
  jacobian_samples: 4         # the exact slope holds only inside one linear region of the LeakyReLU network
results:                      # the ch2_results stage (Table 2.2, Sec. 2.5)
  shapes: [letter_u, letter_r, letter_c, letter_h, airfoil]
  ann: models/ann/nl2_gen3    # generation 3 of the retraining cycle (dvc.yaml: retrain_inputs, train_opt)
  seed: 5
  table_a_max: [1.0, 3.0]     # the columns of Table 2.2 (and of Table 2.1's a_max columns): must be in tradeoff.a_max
tradeoff:                     # the a_max sweep: dvc.yaml fans ch2_results out over tradeoff.a_max (Fig. 2.11)
  a_max: [0.1, 0.3, 1, 2, 3, 10]    # integral values written as integers: DVC names the outputs a_max_<value>
  baseline_duration_range_s: [0.4, 60.0]   # the non-optimised curve's T grid (per group, geometric)
  baseline_points: 14
horizon_study:                # Fig. 2.12: stage 1 with a receding horizon (ddtp.optim.receding)
  n_points: 128               # N of the thesis's study
  tolerance_m: 2.0e-4         # its 200 um band
  horizons: [8, 16, 32, 64, 128]   # H = N is the one-shot solve; each window keeps H // 2 steps
