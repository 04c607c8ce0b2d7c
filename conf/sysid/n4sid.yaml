# The 4-state LTI model (2.3) by N4SID on the random trajectories (ddtp.sysid).
order: 4
block_rows: 20
focus: simulation             # as MATLAB n4sid's Focus option
max_order_shown: 12
validation_fraction: 0.2
seed: 5
