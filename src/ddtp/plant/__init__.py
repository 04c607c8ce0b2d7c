"""The stage twin: a simulated two-axis precision stage under its own controller (Sec. 1.2)."""

from ddtp.plant.limits import InputGuard, finite_differences
from ddtp.plant.twin import StageTwin

__all__ = ["InputGuard", "StageTwin", "finite_differences"]
