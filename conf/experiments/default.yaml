# Running input sets on the stage twin (ddtp.experiments).
set: gen1                     # reads <inputs_dir>/<set>.parquet, writes <logs_dir>/<set>.parquet
seed: 3
batch_size: 256               # trajectories simulated together
validation_fraction: 0.2      # 80/20 train/validation split by trajectory, per source (Sec. 2.3)
sample_figure_count: 6        # trajectories drawn in the Fig. 2.5 sample
