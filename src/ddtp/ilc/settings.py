"""The settings of Algorithm 1: weights, limits and solver settings of (3.10)-(3.12), SI units.

:class:`ILCSettings` is also the schema of ``conf/ilc``'s ``settings`` (:mod:`ddtp.config.schema`):
each default is written here, once.  The machine's own values, its input rate and workspace, have
no default: the YAML takes them from the plant, a library user from the machine at hand.  Beside it,
the sample grid of a trajectory's duration (:func:`samples_of`, :func:`grid_duration`).  This module
imports nothing heavy, so the config loads without OSQP.
"""

from __future__ import annotations

from dataclasses import dataclass

from ddtp.bounds import MISSING, bounded


@dataclass(kw_only=True)
class ILCSettings:
    """Weights, limits and solver settings of (3.10)-(3.12), SI units.

    Attributes
    ----------
    rate_hz
        The trajectory's sample rate (the machine's input rate).
    q_a, r_a
        The weights of (3.12a): on ||p - Xi||^2 (m^-2) and on ||d2 u||^2.
    regularise_per_sample
        d2 u as a difference per sample^2 (no 1/dt^2, see :mod:`ddtp.ilc.obilc`): with 1/dt^2 the
        term outweighs a 10 um error by orders of magnitude at 400 Hz.
    v_max_m_s, a_max_m_s2, j_max_m_s3
        (3.12c-e) on the interior of the input.
    boundary_a_max_m_s2
        |u(1) - u(0)|, |u(N-1) - u(N-2)| <= this dt^2 across the rest transitions at both ends
        (the machine's limit, 0.97 x 40 m/s^2 of Table 1.1); there only this bound holds.
    rest_padding
        Samples at rest before the start and after the end that the differences see.
    workspace_m
        (x_min, x_max, y_min, y_max) of (3.12f).
    eta0, c
        The step size eta_k = eta0 k^-c of (3.11).
    step_tolerance_um
        Stop when rms(dz*) falls below this.
    max_iterations
        Trials (SQP steps) at most.
    osqp_eps_abs, osqp_eps_rel, osqp_max_iterations
        OSQP's tolerances (micrometres and relative: the du of a step to 1 %, far below the
        2 um noise) and iteration limit.
    """

    rate_hz: float = bounded(MISSING, gt=0.0)
    q_a: float = bounded(1.0e6, gt=0.0)
    r_a: float = bounded(1.0e-2, ge=0.0)
    regularise_per_sample: bool = True
    v_max_m_s: float = bounded(2.0, gt=0.0)
    a_max_m_s2: float = bounded(2.0, gt=0.0)
    j_max_m_s3: float = bounded(500.0, gt=0.0)
    boundary_a_max_m_s2: float = bounded(38.8, gt=0.0)
    rest_padding: int = bounded(3, ge=1)
    workspace_m: tuple[float, float, float, float]
    eta0: float = bounded(1.0, gt=0.0, le=1.0)
    c: float = bounded(0.5, ge=0.0)
    step_tolerance_um: float = bounded(0.05, ge=0.0)
    max_iterations: int = bounded(20, ge=1)
    osqp_eps_abs: float = bounded(1e-2, gt=0.0)
    osqp_eps_rel: float = bounded(1e-2, gt=0.0)
    osqp_max_iterations: int = bounded(20000, ge=1)

    def eta(self, k: int) -> float:
        """eta_k = eta_0 k^-c, k = 1, 2, ... (3.11)."""
        return self.eta0 * float(k) ** (-self.c)


def samples_of(duration_s: float, rate_hz: float) -> int:
    """N of a trajectory lasting ``duration_s`` at ``rate_hz`` (its sample grid): T rate + 1, rounded."""
    return int(round(duration_s * rate_hz)) + 1


def grid_duration(duration_s: float, rate_hz: float) -> float:
    """``duration_s`` rounded to the sample grid: T = (N - 1) / rate (:func:`samples_of`)."""
    return (samples_of(duration_s, rate_hz) - 1) / rate_hz
