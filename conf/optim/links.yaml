# What the optim group takes from the paths group, defined there once and referenced here;
# conf/optim/default.yaml merges this file in (its defaults list).  Kept apart because `dvc exp run
# -S conf/optim/default.yaml:<key>=<value>` resolves every ${...} of the file it edits on its own,
# which fails for a key of another group (DVC issue #11018): default.yaml has none.
results:
  ann: ${paths.ann_nl2}       # the ch2_results stage's ANN: generation 3 of the retraining cycle
