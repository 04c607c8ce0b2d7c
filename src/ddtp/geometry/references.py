"""Reference trajectories sampled from a contour at a fixed rate.

- :func:`constant_speed` is the state-of-practice input r(t) = Xi(t S / T) (Sec. 2.5), the
  baseline every optimised input is compared with;
- :func:`from_profile` samples Xi(s(t_i)) for a time parameterisation s(t), as the surrogate
  target (2.9) does.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ddtp.geometry.contour import Contour
from ddtp.geometry.kinematics import KinematicProfile


def sample_times(duration_s: float, rate_hz: float) -> NDArray[np.float64]:
    """t_i = i / rate for i = 0 .. round(T rate), so the last sample lands on T."""
    n = int(round(duration_s * rate_hz))
    return np.arange(n + 1) / rate_hz


def constant_speed(contour: Contour, duration_s: float, rate_hz: float, laps: int = 1) -> NDArray[np.float64]:
    """r_i = Xi(t_i S laps / T): the contour traversed ``laps`` times at constant speed in T seconds."""
    t = sample_times(duration_s, rate_hz)
    s = t * (contour.length * laps / duration_s)
    if not contour.closed:
        s = np.clip(s, 0.0, contour.length)
    return contour.point_at(s)


def from_profile(contour: Contour, profile: KinematicProfile, rate_hz: float) -> NDArray[np.float64]:
    """Xi(s(t_i)) at ``rate_hz`` for a time parameterisation ``profile``."""
    t = sample_times(profile.duration, rate_hz)
    return contour.point_at(profile.s_of_t(t))
