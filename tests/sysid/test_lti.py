"""The continuous model (2.3) from the identified discrete one, and the input hold it implies."""

from __future__ import annotations

import numpy as np

from conftest import known_system
from ddtp.optim.stage1 import rk4_simulate
from ddtp.sysid.lti import LTIModel


def identified(rate_hz: float) -> LTIModel:
    """known_system() as n4sid would return it at ``rate_hz``: the ZOH inverse of its discrete model."""
    m = known_system()
    return LTIModel.from_discrete(m.discretize(1.0 / rate_hz), {"sample_rate_hz": rate_hz})


def test_the_zoh_inverse_recovers_the_model_and_records_half_a_period():
    m = identified(400.0)
    np.testing.assert_allclose(m.A, known_system().A, rtol=1e-8, atol=1e-6)
    assert m.hold_delay_s == 0.5 / 400.0
    assert known_system().hold_delay_s == 0.0  # no rate recorded: no hold to correct for


def test_the_linear_input_read_half_a_period_later_is_the_identified_models_hold():
    """Stage 1's RK4 (2.5) drives the model with the input linear between samples; the identified
    discrete model holds each sample.  Read delta = dt / 2 later, the first matches the second to a
    small part of their difference undelayed (the claim behind LTIModel.hold_delay_s)."""
    rate, n = 400.0, 600
    m = identified(rate)
    rng = np.random.default_rng(3)
    t = np.arange(n) / rate
    # a smooth contour-like input: a few sines per axis at 0.5-4 Hz, 20 mm
    r = np.column_stack(
        [
            sum(0.01 * np.sin(2 * np.pi * f * t + p) for f, p in zip(rng.uniform(0.5, 4, 3), rng.uniform(0, 6, 3)))
            for _ in range(2)
        ]
    )
    r -= r[0]
    held = m.discretize(1.0 / rate).simulate(r)  # at rest at 0
    _, linear = rk4_simulate(m, r, np.full(n - 1, 1.0 / rate), np.zeros(4), 8)
    later = np.column_stack([np.interp(t - m.hold_delay_s, t, linear[:, j], left=0.0) for j in range(2)])
    undelayed = np.sqrt(np.mean((linear - held) ** 2))
    delayed = np.sqrt(np.mean((later - held) ** 2))
    assert undelayed > 1e-5  # tens of micrometres: the hold matters at these speeds
    assert delayed < 0.05 * undelayed, (delayed, undelayed)
    # a delay of a whole period is as wrong as none: the half period is the hold's, not a fit
    whole = np.column_stack([np.interp(t - 2 * m.hold_delay_s, t, linear[:, j], left=0.0) for j in range(2)])
    assert np.sqrt(np.mean((whole - held) ** 2)) > 0.5 * undelayed
