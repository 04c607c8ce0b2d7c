# @package _global_
# default: what `dvc repro` runs on a 2-core laptop; results close to the thesis's.
profile_name: default
excitation:
  random: {count: 300}
  regular: {speeds_per_shape: 4}
sysid:
  max_points: 2000000
train:
  continue_epochs: 10        # generations 2 and 3 continue from the previous one
  epochs: 30                # runs from the FIR warm start (gen1, NL1)
  lr_decay: 0.93
  max_windows: 2000000
  eval_windows: 200000
benchmarks:
  ipopt_max_cpu_s: 10.0      # bench_stage2 (the short version in the DAG): IPOPT's CPU budget per solve
retrain: {}                 # conf/retrain/default.yaml as it is
plant: {}                   # conf/plant/stage_twin.yaml as it is
optim: {}                   # conf/optim/default.yaml as it is
ilc: {}                     # conf/ilc/default.yaml as it is
drone: {}                   # conf/drone/default.yaml as it is
