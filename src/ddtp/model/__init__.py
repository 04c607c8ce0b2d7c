"""The per-axis causal ANN (2.4), its training, and the models' prediction error (Table 2.1);
``ddtp.model.accuracy`` imports without torch (the exports load on first use)."""

from __future__ import annotations

from ddtp.lazy import exports

_EXPORTS = {
    "ann": ["AxisANN", "CausalMLP", "ModelSpec", "Scaling", "count_weights", "load_pair", "select_device"],
}

__getattr__, __all__ = exports(__name__, _EXPORTS)
