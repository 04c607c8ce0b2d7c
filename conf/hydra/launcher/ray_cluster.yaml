# The jobs of a sweep on a running Ray cluster (hydra-ray-launcher's `ray` launcher; not installed by
# `make install`: `pip install hydra-ray-launcher`, which pins its own ray; not tried on this machine).
# Start the cluster (`ray start --head`, then `ray start --address=<head>:6379` on each worker), point
# MLFLOW_TRACKING_URI at a tracking server the workers reach, then:
#   python stages/ch2_results.py -m hydra/launcher=ray_cluster optim.a_max_m_s2=0.5,1.5,2.5 workers=1
defaults:
  - ray
ray:
  init:
    address: auto     # join the cluster this machine belongs to
  remote:
    num_cpus: 1       # one core per job (workers=1)
