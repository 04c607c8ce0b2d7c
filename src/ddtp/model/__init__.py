"""The per-axis causal ANN (2.4), its training, and the models' prediction error (Table 2.1).

The names below load on first use (PEP 562), so ``ddtp.model.accuracy`` imports without torch.
"""

from __future__ import annotations

from ddtp.lazy import exports

_WHERE = {
    "AxisANN": "ann",
    "CausalMLP": "ann",
    "ModelSpec": "ann",
    "Scaling": "ann",
    "count_weights": "ann",
    "select_device": "ann",
    "load_pair": "ann",
}

__getattr__, __all__ = exports(__name__, _WHERE)
