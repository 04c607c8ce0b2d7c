# The pipeline's profile: smoke (minutes, CI), default (a 2-core laptop), full (GPU box).
# Every other value lives in conf/.  `dvc repro` reads this file; so do the stage scripts.
profile: default
