"""The per-axis causal ANN (2.4) and its training."""

from ddtp.model.ann import AxisANN, CausalMLP, ModelSpec, Scaling, count_weights, select_device

__all__ = ["AxisANN", "CausalMLP", "ModelSpec", "Scaling", "count_weights", "select_device"]
