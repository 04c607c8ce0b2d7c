# Benchmarks (stage `benchmarks`, reports/benchmarks.md).  Stage timings are read from the
# metrics the stages wrote; the twin is also timed here over batch sizes.
twin_batch_sizes: [1, 16, 64, 256]
seed: 0
