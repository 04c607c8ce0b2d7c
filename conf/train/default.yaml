# ANN training (ddtp.model.train).  Epochs and data sizes come from the profile.
generation: 1
datasets: [gen1]              # log sets (<logs_dir>/<name>.parquet) trained on
init_from: null               # checkpoint folder of a previous generation to continue from
batch_size: 16384             # thesis: batches of 16k windows
learning_rate: 1.0e-3
validation_fraction: 0.2      # 80/20 split by trajectory
seed: 7
device: auto                  # CUDA when present, else CPU
threads: 0                    # 0: torch's default
