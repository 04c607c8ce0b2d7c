"""N4SID: a known 4-state system recovered from noisy data; agreement with nfoursid; ZOH."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from conftest import known_system
from ddtp.sysid import N4SID, DiscreteLTI, LTIModel

DT = 1 / 400


def experiments(model: LTIModel, count: int, n: int, noise: float, seed: int):
    rng = np.random.default_rng(seed)
    d = model.discretize(DT)
    out = []
    for _ in range(count):
        u = scipy.signal.lfilter([0.05], [1, -0.95], rng.standard_normal((n, 2)), axis=0)
        y = d.simulate(u) + noise * rng.standard_normal((n, 2))
        out.append((u, y))
    return out


def test_zoh_round_trip_is_exact():
    m = known_system()
    back = LTIModel.from_discrete(m.discretize(DT))
    np.testing.assert_allclose(back.A, m.A, atol=1e-6 * np.abs(m.A).max())
    np.testing.assert_allclose(back.B, m.B, atol=1e-6 * np.abs(m.B).max())


def test_recovers_frequency_response_from_noisy_data():
    true = known_system()
    data = experiments(true, count=8, n=3000, noise=1e-3, seed=1)
    est = N4SID(order=4, block_rows=15, focus="simulation", dt=DT).fit(data)
    freqs = np.array([0.5, 2.0, 6.0, 9.0, 20.0, 50.0])
    h_true = true.discretize(DT).frequency_response(freqs)
    h_est = est.model_.frequency_response(freqs)
    err = np.abs(h_est - h_true).max(axis=(1, 2)) / np.abs(h_true).max(axis=(1, 2))
    assert err.max() < 0.02
    assert est.model_.is_stable()
    # a clear gap after the 4th singular value guides the order
    sv = est.singular_values_
    assert sv[3] / sv[4] > 10


def test_agrees_with_nfoursid():
    nfoursid = pytest.importorskip("nfoursid.nfoursid")
    import pandas as pd

    true = known_system()
    ((u, y),) = experiments(true, count=1, n=4000, noise=1e-4, seed=2)
    frame = pd.DataFrame({"u0": u[:, 0], "u1": u[:, 1], "y0": y[:, 0], "y1": y[:, 1]})
    ref = nfoursid.NFourSID(frame, output_columns=["y0", "y1"], input_columns=["u0", "u1"], num_block_rows=10)
    ref.subspace_identification()
    ss, _ = ref.system_identification(rank=4)
    ours = N4SID(order=4, block_rows=10, focus="prediction", dt=DT, feedthrough=True).fit([(u, y)]).model_
    theirs = DiscreteLTI(ss.a, ss.b, ss.c, ss.d, DT)
    freqs = np.array([1.0, 5.0, 10.0, 30.0])
    np.testing.assert_allclose(
        np.abs(ours.frequency_response(freqs)), np.abs(theirs.frequency_response(freqs)), atol=0.02
    )
    np.testing.assert_allclose(np.sort(np.abs(ours.poles())), np.sort(np.abs(theirs.poles())), atol=2e-3)


@pytest.mark.parametrize("focus", ["simulation", "prediction"])
def test_d_is_zero_unless_estimated_and_recovered_when_it_is(focus):
    """MATLAB n4sid's Feedthrough option: D = 0 when false (strictly causal); estimated when true,
    it recovers a direct term the data has, and on strictly causal data both fit the same."""
    true = known_system()
    causal = experiments(true, count=6, n=3000, noise=1e-4, seed=3)
    d_true = np.array([[0.3, 0.0], [0.05, -0.2]])
    direct = [(u, y + u @ d_true.T) for u, y in causal]
    strict = N4SID(order=4, block_rows=15, focus=focus, dt=DT, feedthrough=False).fit(direct).model_
    assert np.array_equal(strict.D, np.zeros((2, 2)))
    free = N4SID(order=4, block_rows=15, focus=focus, dt=DT, feedthrough=True).fit(direct).model_
    np.testing.assert_allclose(free.D, d_true, atol=0.02)
    # a strict model cannot fit the direct term: its output error is far larger than the free one's
    err = lambda m: np.sqrt(np.mean([np.mean((m.simulate(u) - y) ** 2) for u, y in direct]))  # noqa: E731
    assert err(strict) > 5 * err(free)
    a = N4SID(order=4, block_rows=15, focus=focus, dt=DT, feedthrough=False).fit(causal).model_
    b = N4SID(order=4, block_rows=15, focus=focus, dt=DT, feedthrough=True).fit(causal).model_
    assert np.abs(b.D).max() < 0.01
    freqs = np.array([0.5, 5.0, 20.0])
    np.testing.assert_allclose(np.abs(a.frequency_response(freqs)), np.abs(b.frequency_response(freqs)), atol=0.02)


def test_rejects_too_short_data():
    with pytest.raises(ValueError, match="longer than"):
        N4SID(order=4, block_rows=20).fit([(np.zeros((10, 2)), np.zeros((10, 2)))])
