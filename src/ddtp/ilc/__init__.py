"""Optimisation-based iterative learning control with SQP steps (Chapter 3).

Usable on its own, against any process: ``ilc = init(target, model, settings)``, then per
trial ``u = ilc.step(measured_output)`` until ``ilc.done``.

The names below load on first use (PEP 562), so ``ddtp.ilc.settings`` imports without OSQP or torch.
"""

from __future__ import annotations

from ddtp.lazy import exports

_WHERE = {
    "ModelProcess": "campaign",
    "TrialRun": "campaign",
    "TwinProcess": "campaign",
    "run_trials": "campaign",
    "ANNGradient": "gradients",
    "GradientModel": "gradients",
    "LiftedLinearGradient": "gradients",
    "SmoothedANNGradient": "gradients",
    "markov_parameters": "gradients",
    "OBILC": "obilc",
    "ILCSolveError": "obilc",
    "IterationRecord": "obilc",
    "init": "obilc",
    "rms_error_um": "obilc",
    "ILCSettings": "settings",
}

__getattr__, __all__ = exports(__name__, _WHERE)
