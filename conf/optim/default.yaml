# The two-stage reference optimisation of Sec. 2.4 (ddtp.optim).  SI units unless stated.
# The value this group takes from the paths group (the ANN of results) is in links.yaml, merged in here.
defaults:
  - links
  - _self_
tolerance_m: 2.0e-5           # mu of (2.8h) and (2.10c): 20 um
a_max_m_s2: 1.0               # a_max of (2.8j) and (2.10f): the accuracy/time trade-off knob
v_max_m_s: 1.5                # v_max of (2.8i) and (2.10e)
input_limit_margin: 0.97      # the input's acceleration limit is this times plant.limits.a_abs_max_m_s2
settle_s: 0.25                # the input is held this long after the end; those outputs count
stage1:                       # the solver's settings: ddtp.optim.settings.Stage1Settings (its defaults; set any here)
  point_spacing_tolerances: 4.0   # N = ceil(S / (this * mu)) + 1: the points of (2.8) per contour
  smoothness_weight: 1.0e-3   # w of (2.8a) times (N - 2), (m/s^2)^-2 s: the thesis's 1 slows T many times over; 0 lets
                              # the input chatter at the acceleration limit (a degenerate optimum the ANN and the twin punish)
stage2: {}                    # the SQP's settings: ddtp.optim.settings.Stage2Settings (its defaults; set any here)
results:                      # the ch2_results stage (Table 2.2, Sec. 2.5)
  shapes: [letter_u, letter_r, letter_c, letter_h, airfoil]
  seed: 5
  table_a_max: [1.0, 3.0]     # the columns of Table 2.2 (and of Table 2.1's a_max columns): must be in tradeoff.a_max
  figure_a_max: 2.0           # Figs 2.9 and 2.10b: the airfoil at the thesis's a_max 2 (T = 1.081 s there); in tradeoff.a_max
tradeoff:                     # the a_max sweep: dvc.yaml fans ch2_results out over tradeoff.a_max (Fig. 2.11)
  a_max: [0.1, 0.3, 1, 2, 3, 10]    # integral values written as integers: DVC names the outputs a_max_<value>
  baseline_duration_range_s: [0.4, 60.0]   # the non-optimised curve's T grid (per group, geometric)
  baseline_points: 14
horizon_study:                # Fig. 2.12: stage 1 with a receding horizon (ddtp.optim.receding)
  n_points: 128               # N of the thesis's study
  tolerance_m: 2.0e-4         # its 200 um band
  horizons: [8, 16, 32, 64, 128]   # H = N is the one-shot solve; each window keeps H // 2 steps
ablation:                     # the ablation stage: each departure from (2.8) and (2.10) switched back alone
  shapes: ${..results.shapes}
  a_max: ${..results.table_a_max}
  max_iterations: 300         # stage 1's IPOPT budget in every variant (ours converges in 40-120 iterations here, and
                              # keeps stage1.max_iterations): from the thesis's start or without the held tail IPOPT
                              # can wander for thousands of iterations of ~0.6 s (letter u at a_max 1, letter h at 3);
                              # a variant that needs more is counted as not converged
  variants:                   # name: the settings that put one part of the problem back as the thesis wrote it
    smoothness_weight_1: {stage1: {smoothness_weight: 1.0}}        # the thesis's w of (2.8a)
    no_input_smoothness: {stage2: {input_smoothness: 0.0}}         # (2.10) without the w ||D2 r||^2 term
    tolerance_as_constraint: {stage1: {tolerance_penalty: null}}   # (2.8h) hard
    no_held_tail: {stage1: {end_condition: free}}                  # (2.8) ends at the last point
    constant_speed_start: {stage1: {initial_guess: constant_speed}}  # IPOPT started as the thesis does (Sec. 2.5)
    thesis_acceleration: {stage1: {acceleration: thesis}}         # (2.8j) with the thesis's operator as written
    stage2_receding_horizon: {stage2: {horizon_samples: 11}}      # (2.10) by the thesis's receding horizon of 11 steps (Sec. 2.4)
