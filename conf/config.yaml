# Primary config of every stage (stages/*.py).  Groups mirror the library's subpackages.
# The profile (smoke | default | full) is chosen in params.yaml, the one place it is set; the
# stage scripts pass it on (ddtp.cli).  Run a stage by hand with e.g.
#   python stages/train.py profile=smoke train.epochs=3
defaults:
  - ddtp_schema               # the structured schema (ddtp.config.schema.Config, registered by ddtp.config.load)
  - paths
  - tracking: mlflow
  - plant: stage_twin
  - geometry: default
  - excitation: default
  - experiments: default
  - sysid: n4sid
  - model: nl2
  - train: default
  - optim: default
  - retrain: default
  - contour: user
  - benchmarks: default
  - ilc: default
  - drone: default
  - report: default
  - _self_
  - profile: ???              # after _self_: a profile may set the keys below (workers)
  - override hydra/job_logging: stdout

# processes a stage spreads its independent pieces over (shapes, ILC runs, the two axes' networks;
# ddtp.parallel): 0 for one per core.  How the work is split never changes a result.
workers: 0
# torch and BLAS/LAPACK threads per process: their products' summation order depends on the count,
# so 1 gives the same numbers on any machine, whatever runs beside; 0: each process its share of the
# cores (faster where pieces are fewer than cores; the last digits then depend on the machine)
threads: 1

hydra:
  run:
    dir: .
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  output_subdir: null
  job:
    chdir: false
