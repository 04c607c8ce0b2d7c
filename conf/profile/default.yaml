# @package _global_
# default: what `dvc repro` runs on a 2-core laptop; results close to the thesis's.
profile_name: default
excitation:
  random: {count: 300}
  regular: {speeds_per_shape: 4}
sysid:
  max_points: 2000000
train:
  continue_epochs: 4         # generations 2 and 3 continue from the previous one (at 10 epochs both came within 1.1 % of their best by the 4th)
  epochs: 20                # runs from the FIR warm start (gen1, NL1); the 30-epoch runs' 20th epoch: gen1 +1.2/+1.9 %, NL1 +1.6/+0.2 % sigma (x/y) of their 30th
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
