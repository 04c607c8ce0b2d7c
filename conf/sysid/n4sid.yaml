# The 4-state LTI model (2.3) by N4SID on the random trajectories (ddtp.sysid).
dataset: gen1                 # log set (<logs_dir>/<name>.parquet); its random trajectories are used
order: 4
block_rows: 20
focus: simulation             # as MATLAB n4sid's Focus option
feedthrough: true             # D of (2.3) estimated; false: D = 0, strictly causal (MATLAB n4sid's Feedthrough default,
                              # and the stage's gamma_i depends on r_0 .. r_{i-1} only).  On this twin a 4-state model with
                              # D = 0 fits far worse and stage 1 fails on it: README "System identification: D"
max_order_shown: 12
