"""Reference-trajectory optimisation (Sec. 2.4): stage 1 (2.8) with the linear model, stage 2 (2.10)
with the ANN.

The names below load on first use (PEP 562), so ``ddtp.optim.settings`` imports without CasADi or torch.
"""

from __future__ import annotations

from ddtp.lazy import exports

_WHERE = {
    "Stage1Problem": "stage1",
    "Stage1Result": "stage1",
    "solve_stage1": "stage1",
    "surrogate_target": "stage1",
    "Stage1Settings": "settings",
    "Stage2Settings": "settings",
}

__getattr__, __all__ = exports(__name__, _WHERE)
