# The jobs of a sweep as SLURM jobs (hydra-submitit-launcher); set the partition and the sizes for your
# cluster, and point MLFLOW_TRACKING_URI at a tracking server the nodes reach (a SQLite file on a
# shared disk does not take writers from several nodes):
#   MLFLOW_TRACKING_URI=http://mlflow.example:5000 python stages/train.py -m hydra/launcher=slurm \
#     hydra.launcher.partition=gpu train.learning_rate=1e-3,3e-4
defaults:
  - submitit_slurm
partition: null
timeout_min: 120
cpus_per_task: 4
mem_gb: 16
nodes: 1
tasks_per_node: 1
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
