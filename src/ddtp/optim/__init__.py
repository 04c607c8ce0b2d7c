"""Reference-trajectory optimisation (Sec. 2.4): stage 1 (2.8) with the linear model."""

from ddtp.optim.stage1 import Stage1Problem, Stage1Result, solve_stage1, surrogate_target

__all__ = ["Stage1Problem", "Stage1Result", "solve_stage1", "surrogate_target"]
