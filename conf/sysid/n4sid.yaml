# The 4-state LTI model (2.3) by N4SID on the random trajectories (ddtp.sysid).
dataset: gen1                 # log set (<logs_dir>/<name>.parquet); its random trajectories are used
order: 4
block_rows: 20
focus: simulation             # as MATLAB n4sid's Focus option
feedthrough: false            # D of (2.3) fixed to zero: strictly causal, as MATLAB n4sid's Feedthrough default and the
                              # stage (its gamma_i depends on r_0 .. r_{i-1} only); true: D estimated (README "System
                              # identification: D": a 4-state model with D fits the twin 6x closer, with a D of ~0.8 that
                              # no stage behind an 8 ms setpoint latency has)
max_order_shown: 12
