# The jobs of a sweep side by side on this machine's cores (hydra-joblib-launcher, processes):
#   python stages/sysid.py -m hydra/launcher=cores sysid.block_rows=10,12,14 workers=1
# workers=1: each job then runs on one core (ddtp.parallel would otherwise start one process per core in
# every job).  MLflow: the jobs take turns on the SQLite file (ddtp.tracking's lock); no run is lost.
defaults:
  - joblib
n_jobs: -1          # one job per core
backend: loky
