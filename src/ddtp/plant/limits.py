"""The machine's input guard (Table 1.1): refuse what could damage it, warn above recommendations.

Accelerations and velocities of an input are its finite differences at the input rate, with the
stage at rest before the first sample and holding the last one:

    v_i = (r_i - r_{i-1}) / dt,      a_i = (r_{i+1} - 2 r_i + r_{i-1}) / dt^2,   r_{-1} = r_0,

taken per axis (the machine limits each axis, like the box constraints (2.8i)-(2.8j)).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ddtp.config.schema import LimitsConfig, WorkspaceConfig
from ddtp.errors import PlantLimitError


def finite_differences(r: NDArray[np.float64], dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per-axis velocity and acceleration of a sampled input (see module docstring)."""
    padded = np.vstack([r[:1], r, r[-1:]])
    v = np.diff(padded[:-1], axis=0) / dt
    a = (padded[2:] - 2.0 * padded[1:-1] + padded[:-2]) / dt**2
    return v, a


@dataclass(frozen=True)
class InputGuard:
    """Workspace box and limits (the plant's ``workspace`` and ``limits``), checked on every input
    before the stage moves."""

    workspace: WorkspaceConfig
    limits: LimitsConfig

    @property
    def x_range(self) -> tuple[float, float]:
        return (self.workspace.x_min_m, self.workspace.x_max_m)

    @property
    def y_range(self) -> tuple[float, float]:
        return (self.workspace.y_min_m, self.workspace.y_max_m)

    def check(self, r: NDArray[np.float64], dt: float, label: str) -> tuple[float, float]:
        """Raise :class:`PlantLimitError` if ``r`` is refused; return its peak (|v|, |a|)."""
        r = np.asarray(r, dtype=float)
        if r.ndim != 2 or r.shape[1] != 2 or len(r) < 1:
            raise PlantLimitError(f"{label}: input must have shape (n, 2), got {r.shape}")
        if not np.all(np.isfinite(r)):
            raise PlantLimitError(f"{label}: input holds NaN or inf")
        for j, (lo, hi), axis in ((0, self.x_range, "x"), (1, self.y_range, "y")):
            bad = (r[:, j] < lo) | (r[:, j] > hi)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise PlantLimitError(
                    f"{label}: {axis} = {r[i, j]:.6f} m at sample {i} is outside the workspace "
                    f"[{lo}, {hi}] m; the stage refuses it"
                )
        v, a = finite_differences(r, dt)
        a_peak = float(np.abs(a).max())
        if a_peak > self.limits.a_abs_max_m_s2:
            i, j = np.unravel_index(int(np.argmax(np.abs(a))), a.shape)
            raise PlantLimitError(
                f"{label}: acceleration {a_peak:.2f} m/s^2 on axis {'xy'[j]} at sample {i} exceeds the "
                f"absolute limit {self.limits.a_abs_max_m_s2} m/s^2; the stage refuses it"
            )
        return float(np.abs(v).max()), a_peak

    def check_all(self, trajectories: Sequence[NDArray[np.float64]], dt: float, labels: Sequence[str]) -> None:
        """Check every trajectory before any moves; warn once about recommended limits."""
        over = []
        for r, label in zip(trajectories, labels):
            v_peak, a_peak = self.check(r, dt, label)
            if v_peak > self.limits.v_recommended_m_s or a_peak > self.limits.a_recommended_m_s2:
                over.append((label, v_peak, a_peak))
        if over:
            worst_a = max(o[2] for o in over)
            worst_v = max(o[1] for o in over)
            warnings.warn(
                f"{len(over)} of {len(trajectories)} input(s) exceed the recommended limits "
                f"({self.limits.a_recommended_m_s2} m/s^2, {self.limits.v_recommended_m_s} m/s): peak {worst_a:.2f} m/s^2, "
                f"{worst_v:.3f} m/s (e.g. {over[0][0]}); running them anyway",
                UserWarning,
                stacklevel=3,
            )
