# What the ilc group takes from the plant and paths groups, each value defined there once and
# referenced here; conf/ilc/default.yaml merges this file in (its defaults list).  Kept apart
# because `dvc exp run -S conf/ilc/default.yaml:<key>=<value>` resolves every ${...} of the file it
# edits on its own, which fails for a key of another group (DVC issue #11018): default.yaml has none.
settings:
  rate_hz: ${plant.input_rate_hz}
  workspace_m: ["${plant.workspace.x_min_m}", "${plant.workspace.x_max_m}", "${plant.workspace.y_min_m}", "${plant.workspace.y_max_m}"]
processes:
  nl2: {model: "${paths.ann_nl2}"}
  twin: {}                    # the twin is no file (dvc.yaml reads processes.<campaign's process> here)
gradients:
  lm: {path: "${paths.linear_model}"}
  nl1: {path: "${paths.ann_nl1}"}
  nl2: {path: "${paths.ann_nl2}"}
  nl1_smooth: {path: "${paths.ann_nl1}"}
inits:
  stage2: {nl1: "${paths.ann_nl1}", nl2: "${paths.ann_nl2}"}
