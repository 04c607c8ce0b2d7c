# ANN training (ddtp.model.train).  Epochs and data sizes come from the profile.
generation: 1
datasets: [gen1]              # log sets (<logs_dir>/<name>.parquet) trained on
init: linear_fir              # warm start at the least-squares FIR (ddtp.model.train.fir_warm_start)
init_from: null               # checkpoint folder of a previous generation to continue from
batch_size: 16384             # thesis: batches of 16k windows
learning_rate: 1.0e-3
continue_learning_rate: 2.0e-4  # continuing from init_from: 1e-3 undoes gen1 in the first epoch
backward_precision: fp32      # fp32: float32 throughout, fast on any CPU; bf16: backward products in bfloat16 (ddtp.model.mixed_precision), faster only with native bf16
grad_clip: 1.0                # max gradient norm per step (0: off); keeps rare extreme batches from undoing progress
seed: 7
device: auto                  # CUDA when present, else CPU
repeat: {}                    # log set -> how many times each of its trajectories counts (the
                              # retraining cycle's small optimised sets beside gen1)
