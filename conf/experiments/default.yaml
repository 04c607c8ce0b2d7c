# Running input sets on the stage twin (ddtp.experiments).
set: gen1                     # reads <inputs_dir>/<set>.parquet, writes <logs_dir>/<set>.parquet
source: twin                  # twin: run the set on the stage twin; machine: read your machine's log of it,
                              # <machine_dir>/<set>.csv or .parquet (README "Your own machine")
machine: {}                   # how that log is checked: ddtp.machine.MachineLogs, its defaults unless set here
seed: 3
batch_size: 256               # trajectories simulated together
validation_fraction: 0.2      # 80/20 train/validation split by trajectory, per source (Sec. 2.3)
sample_figure_count: 6        # trajectories drawn in the Fig. 2.5 sample
