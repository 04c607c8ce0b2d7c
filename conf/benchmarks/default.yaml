# Benchmarks (stage `benchmarks`, reports/benchmarks.md).  Stage timings are read from the
# metrics the stages wrote; the twin is also timed here over batch sizes.
twin_batch_sizes: [1, 16, 64, 256]
seed: 0
stage1:                       # stage 1 (2.8) alone, timed at several N (the linear model of the sysid stage)
  shape: letter_r
  a_max_m_s2: 1.0
  points: [250, 500, 1000]
stage2:                       # bench_stage2: ours against IPOPT (ipopt_max_cpu_s from the profile)
  shapes: [letter_r]          # the DAG's short version; `make bench-stage2`: letters r and h and the airfoil, 10 min of CPU
  a_max_m_s2: 1.0
  tolerance: 0.01
  report: benchmarks_stage2
