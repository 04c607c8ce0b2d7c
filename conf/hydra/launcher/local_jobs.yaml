# The jobs of a sweep as separate local processes through submitit (the SLURM launcher's local twin:
# the same job files and logs under multirun/.../.submitit, so a sweep is tried here before a cluster):
#   python stages/sysid.py -m hydra/launcher=local_jobs sysid.block_rows=10,12
defaults:
  - submitit_local
timeout_min: 60
cpus_per_task: 1
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
