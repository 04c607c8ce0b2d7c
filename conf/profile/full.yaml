# @package _global_
# full: thesis-scale data (6e6 points for the linear fit) and training; for a GPU box.
profile_name: full
excitation:
  random: {count: 2200}             # ~1,760 train trajectories x ~3.5k points: > 6e6 for the linear fit
  regular: {speeds_per_shape: 16}
sysid:
  max_points: 6000000
train:
  continue_epochs: 20        # generations 2 and 3 continue from the previous one
  epochs: 300
  lr_decay: 0.985
  max_windows: 20000000
  eval_windows: 1000000
benchmarks:
  ipopt_max_cpu_s: 600.0      # bench_stage2: IPOPT's CPU budget per solve
retrain:
  a_max_m_s2: [0.5, 1.0, 2.0, 3.0]
plant: {}
optim: {}
ilc: {}                     # conf/ilc/default.yaml as it is
drone: {}
