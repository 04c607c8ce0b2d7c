"""Reference-trajectory optimisation (Sec. 2.4): stage 1 (2.8) with the linear model, stage 2 (2.10)
with the ANN.  Its exports load on first use: ``ddtp.optim.settings`` needs no CasADi or torch."""

from __future__ import annotations

from ddtp.lazy import exports

_EXPORTS = {
    "stage1": ["Stage1Problem", "Stage1Result", "solve_stage1", "surrogate_target"],
    "settings": ["Stage1Settings", "Stage2Settings"],
}

__getattr__, __all__ = exports(__name__, _EXPORTS)
