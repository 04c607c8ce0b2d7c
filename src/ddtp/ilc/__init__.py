"""Optimisation-based iterative learning control with SQP steps (Chapter 3).

Usable on its own, against any process: ``ilc = init(target, model, settings)``, then per
trial ``u = ilc.step(measured_output)`` until ``ilc.done``.
"""

from ddtp.ilc.campaign import ModelProcess, TrialRun, TwinProcess, run_trials
from ddtp.ilc.gradients import ANNGradient, GradientModel, LiftedLinearGradient, SmoothedANNGradient, markov_parameters
from ddtp.ilc.obilc import OBILC, ILCSettings, ILCSolveError, IterationRecord, init, rms_error_um

__all__ = [
    "ANNGradient",
    "GradientModel",
    "ILCSettings",
    "ILCSolveError",
    "IterationRecord",
    "LiftedLinearGradient",
    "ModelProcess",
    "TrialRun",
    "TwinProcess",
    "OBILC",
    "SmoothedANNGradient",
    "init",
    "markov_parameters",
    "rms_error_um",
    "run_trials",
]
