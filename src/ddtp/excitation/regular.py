"""Regular shapes traversed at constant speed (Sec. 2.3, Fig. 2.5), within the machine's limits.

A constant-speed traversal of a polygon changes velocity abruptly at each corner and at the
start, so its peak input acceleration grows with the speed.  :func:`feasible_speed` lowers a
requested speed until the peak acceleration of the sampled input is below a cap.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ddtp.geometry.contour import Contour
from ddtp.geometry.references import constant_speed
from ddtp.plant.limits import finite_differences


def traversal(contour: Contour, speed_m_s: float, laps: int, rate_hz: float) -> NDArray[np.float64]:
    """The contour traversed at ``speed_m_s``, ``laps`` times if closed, once if open."""
    laps = laps if contour.closed else 1
    duration = contour.length * laps / speed_m_s
    return constant_speed(contour, duration, rate_hz, laps=laps)


def feasible_speed(contour: Contour, speed_m_s: float, a_cap_m_s2: float, rate_hz: float, laps: int = 1) -> float:
    """The largest speed <= ``speed_m_s`` whose sampled traversal stays below ``a_cap_m_s2``."""
    v = speed_m_s
    for _ in range(20):
        _, a = finite_differences(traversal(contour, v, laps, rate_hz), 1.0 / rate_hz)
        peak = float(np.abs(a).max())
        if peak <= a_cap_m_s2:
            return v
        v *= 0.98 * a_cap_m_s2 / peak
    return v
