"""Optimisation-based iterative learning control with SQP steps (Chapter 3).

Usable on its own, against any process: ``ilc = init(target, model, settings)``, then per
trial ``u = ilc.step(measured_output)`` until ``ilc.done``; the names load on first use (PEP 562),
so ``ddtp.ilc.settings`` imports without OSQP or torch.
"""

from __future__ import annotations

from ddtp.lazy import exports

_EXPORTS = {
    "campaign": ["ModelProcess", "TrialRun", "TwinProcess", "run_trials"],
    "gradients": ["ANNGradient", "GradientModel", "LiftedLinearGradient", "SmoothedANNGradient", "markov_parameters"],
    "obilc": ["OBILC", "ILCSolveError", "IterationRecord", "init", "rms_error_um"],
    "seeds": [
        "Comparison",
        "RateVerdict",
        "SeedSummary",
        "best_rate",
        "combined_status",
        "compare",
        "finding",
        "sample_sd",
        "summarise",
    ],
    "settings": ["ILCSettings"],
}

__getattr__, __all__ = exports(__name__, _EXPORTS)
