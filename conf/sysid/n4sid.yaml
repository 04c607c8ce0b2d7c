# The 4-state LTI model (2.3) by N4SID on the random trajectories (ddtp.sysid).
dataset: gen1                 # log set (<logs_dir>/<name>.parquet); its random trajectories are used
order: 4
block_rows: 20
focus: simulation             # as MATLAB n4sid's Focus option
max_order_shown: 12
