# @package _global_
# smoke: the whole DAG in a few minutes (tests and CI).
profile_name: smoke
workers: 1                  # every stage in its own process only: the pieces are too small to pay for starting workers
excitation:
  random: {count: 12}
  regular: {speeds_per_shape: 1}
sysid:
  max_points: 200000
plant:
  calibration: {fail_on_miss: false, models_fail_on_miss: false}   # its small models cannot meet the default profile's targets
train:
  continue_epochs: 1        # generations 2 and 3 continue from the previous one
  epochs: 2
  lr_decay: 0.9
  max_windows: 40000
  eval_windows: 20000
benchmarks:
  ipopt_max_cpu_s: 2.0      # bench_stage2: IPOPT's CPU budget per solve (4 solves)
  stage1: {points: [40]}
retrain:                    # one small shape per generation
  shapes: [circle_r2mm]
  a_max_m_s2: [3.0]
optim:
  stage1: {point_spacing_tolerances: 8.0}
  results: {shapes: [letter_r]}
  ablation: {a_max: [3.0]}  # its variants on letter r at one a_max
ilc:                        # a couple of iterations per run, one bisection step
  inits: {search_iterations: 1}
  seeds: [0, 1]
  gradients: {nl1_smooth: {samples: 2}}
  campaigns:
    sim_models: {iterations: 2}
    sim_inits: {iterations: 2}
    sim_stepsize: {iterations: 2, c: [0.2, 0.5]}
    twin_inits: {iterations: 2}
    twin_models: {iterations: 2}
drone:                      # a few long steps, a coarse map, two seeds
  localisation: {lattice_m: 1.0}
  lidar: {samples_per_s: 2000.0}
  map: {spacing_m: 1.0}
  budget: {steps: 6, snapshot_steps: [3, 6]}
  planners:
    square_wave: {legs: 2}
    greedy: {headings: 8}
    receding_horizon: {headings: 8, horizon: 2, beam: 2}
  seeds: [0, 1]
  calibration: {halls: 2}
