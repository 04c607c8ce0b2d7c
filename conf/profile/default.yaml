# @package _global_
# default: what `dvc repro` runs on a 2-core laptop; results close to the thesis's.
profile_name: default
excitation:
  random: {count: 300}
  regular: {speeds_per_shape: 4}
sysid:
  max_points: 2000000
train:
  epochs: 40
  lr_decay: 0.93
  max_windows: 2000000
  eval_windows: 200000
