"""The stage twin: guard (Table 1.1), determinism, repeatability, calibration targets."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from conftest import ROOT
from ddtp.errors import PlantLimitError
from ddtp.geometry.references import constant_speed
from ddtp.pipeline.geometry import build_geometries
from ddtp.pipeline.twin_calibration import measure
from ddtp.plant import StageTwin
from ddtp.plant.twin import settle_padding


def line(start, end, seconds, rate=400):
    t = np.linspace(0, 1, int(seconds * rate))
    s = 3 * t**2 - 2 * t**3  # smooth rest-to-rest
    return np.asarray(start) + s[:, None] * (np.asarray(end) - np.asarray(start))


def test_refuses_input_outside_workspace(cfg):
    twin = StageTwin(cfg.plant)
    r = line([0.1, 0.1], [0.31, 0.1], 1.0)
    with pytest.raises(PlantLimitError, match="outside the workspace"):
        twin.run([r], np.random.default_rng(0))


def test_refuses_acceleration_above_absolute_limit(cfg):
    twin = StageTwin(cfg.plant)
    r = line([0.1, 0.1], [0.2, 0.1], 0.05)  # 0.1 m in 50 ms: peak about 240 m/s^2
    with pytest.raises(PlantLimitError, match="absolute limit"):
        twin.run([r], np.random.default_rng(0))


def test_refuses_nan(cfg):
    r = line([0.1, 0.1], [0.12, 0.1], 1.0)
    r[10, 0] = np.nan
    with pytest.raises(PlantLimitError, match="NaN"):
        StageTwin(cfg.plant).run([r], np.random.default_rng(0))


def test_warns_above_recommended_but_runs(cfg):
    r = line([0.1, 0.1], [0.2, 0.1], 0.2)  # peak 15 m/s^2 > 3, < 40
    with pytest.warns(UserWarning, match="recommended"):
        out = StageTwin(cfg.plant).run([r], np.random.default_rng(0))
    assert out[0].shape == r.shape


def test_same_seed_same_output_and_batching_is_transparent(cfg):
    twin = StageTwin(cfg.plant)
    a = settle_padding(line([0.1, 0.1], [0.12, 0.11], 1.0), 0.5, 400)
    b = line([0.2, 0.15], [0.18, 0.12], 1.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        one = twin.run([a, b], np.random.default_rng(4))
        two = twin.run([a, b], np.random.default_rng(4))
    np.testing.assert_array_equal(one[0], two[0])
    assert one[1].shape == b.shape
    # follows the reference to within a millimetre, settles on the target after the hold
    assert np.abs(one[0] - a).max() < 1e-3
    assert np.abs(one[0][-1] - a[-1]).max() < 20e-6


def test_calibration_targets_hold(cfg):
    contours = dict(
        (c.name, c) for c, _ in build_geometries(cfg.geometry, cfg.plant, str(ROOT / cfg.paths.airfoil_dat))
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        values, _ = measure(cfg, contours[cfg.plant.calibration.letter])
    lo, hi = cfg.plant.calibration.rms_range_um
    assert lo <= values["nominal"]["L2_um"] <= hi
    assert values["slow"]["L2_um"] < cfg.plant.calibration.slow_rms_max_um
    assert values["nominal"]["tracking_sigma_y_um"] > values["nominal"]["tracking_sigma_x_um"]
    for ax in "xy":
        assert 0.5 < values["repeatability_um"][ax] < 5.0  # Table 1.1: about 2 um


def test_constant_speed_reference_has_the_requested_duration(cfg):
    contours = dict(
        (c.name, c) for c, _ in build_geometries(cfg.geometry, cfg.plant, str(ROOT / cfg.paths.airfoil_dat))
    )
    r = constant_speed(contours["letter_r"], 0.783, 400)
    assert len(r) == pytest.approx(0.783 * 400, abs=1)


def test_logs_at_a_higher_rate_on_request(cfg):
    import dataclasses

    fast = dataclasses.replace(cfg.plant, log_rate_hz=2000)
    r = line([0.1, 0.1], [0.11, 0.1], 0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g400 = StageTwin(cfg.plant).run([r], np.random.default_rng(1))[0]
        g2k = StageTwin(fast).run([r], np.random.default_rng(1))[0]
    assert len(g2k) == 5 * len(g400)
    # the same motion: every 5th fast sample is close to the 400 Hz log (noise draws align per step)
    assert np.abs(g2k[::5] - g400).max() < 5e-6


def _reference_loop(twin, batch, rng):
    """The twin's former loop, vectorised over the batch with numpy: the reference the compiled
    kernel must reproduce bit for bit (same equations, same order, same noise draws)."""
    from ddtp.plant.twin import _stack

    cfg, ax = twin.config, twin.axes
    lengths = [len(r) for r in batch]
    n_max, b = max(lengths), len(batch)
    r = np.empty((n_max, b, 2))
    for k, traj in enumerate(batch):
        r[: len(traj), k], r[len(traj) :, k] = traj, traj[-1]
    m, fmax = _stack(ax, "mass"), _stack(ax, "force_max")
    kp, ki, kd = _stack(ax, "kp"), _stack(ax, "ki"), _stack(ax, "kd")
    fc, fs, vs, visc = (
        _stack(ax, "coulomb"),
        _stack(ax, "stiction"),
        _stack(ax, "stribeck_velocity"),
        _stack(ax, "viscous"),
    )
    drag, veps = _stack(ax, "drag"), _stack(ax, "friction_smoothing_velocity")
    cog_a, cog_k, cog_ph = (
        _stack(ax, "cogging_amplitude"),
        2.0 * np.pi / _stack(ax, "cogging_pitch"),
        _stack(ax, "cogging_phase"),
    )
    q, dt, nsub = cfg.encoder_resolution_m, twin.dt_control, twin.substeps
    alpha_v = 1.0 - np.exp(-2.0 * np.pi * cfg.velocity_filter_hz * dt)
    alpha_d = np.exp(-2.0 * np.pi * cfg.noise.force_bandwidth_hz * dt)
    sigma_d = np.array([cfg.noise.force_sigma_x_n, cfg.noise.force_sigma_y_n])
    drive_d = sigma_d * np.sqrt(1.0 - alpha_d**2)
    x, v = r[0].copy(), np.zeros((b, 2))
    meas = np.round(x / q) * q
    meas_prev, v_est, integ = meas.copy(), np.zeros((b, 2)), np.zeros((b, 2))
    dist = sigma_d * rng.standard_normal((b, 2))
    log, step, r_prev = [], 0, r[0]
    for i in range(n_max):
        slope = (r[i] - r_prev) / nsub
        noise = rng.standard_normal((nsub, b, 2)) * drive_d
        for j in range(nsub):
            if step % twin.log_every == 0:
                log.append(meas)
            step += 1
            err = r_prev + j * slope - meas
            v_est += alpha_v * ((meas - meas_prev) / dt - v_est)
            u = kp * err + ki * integ - kd * v_est
            integ += np.where((np.abs(u) >= fmax) & (np.sign(u) == np.sign(err)), 0.0, err * dt)
            force = fmax * np.tanh(u / fmax)
            friction = (fc + (fs - fc) * np.exp(-(v * v) / vs**2)) * np.tanh(v * (1.0 / veps)) + (
                visc + drag * np.abs(v)
            ) * v
            dist = alpha_d * dist + noise[j]
            v += dt * (force - friction - cog_a * np.sin(cog_k * x + cog_ph) + dist) / m
            x += dt * v
            meas_prev, meas = meas, np.round(x / q) * q
        r_prev = r[i]
    log = np.array(log)
    per = nsub // twin.log_every
    return [log[: n * per, k] for k, n in enumerate(lengths)]


@pytest.mark.parametrize("batch_size", [1, 3, 16])
def test_compiled_loop_equals_the_numpy_reference_bit_for_bit(cfg, batch_size):
    """Fast moves (saturation, friction shortcuts), slow ones (Stribeck), holds, unequal lengths,
    one thread (small batches) and two (16)."""
    rng = np.random.default_rng(11)
    batch = []
    for k in range(batch_size):
        start = rng.uniform([0.05, 0.05], [0.25, 0.2])
        end = np.clip(start + rng.normal(0, [0.03, 0.002][k % 2], 2), 0.01, 0.24)
        batch.append(settle_padding(line(start, end, rng.uniform(0.15, 0.6)), 0.1 * (k % 3), 400))
    twin = StageTwin(cfg.plant)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fast = twin.run(batch, np.random.default_rng(5), batch_size=batch_size)
    ref = _reference_loop(
        twin, [batch[k] for k in np.argsort([len(r) for r in batch], kind="stable")], np.random.default_rng(5)
    )
    order = np.argsort([len(r) for r in batch], kind="stable")
    for pos, k in enumerate(order):
        np.testing.assert_array_equal(fast[k], ref[pos])


def test_ended_trajectories_leave_the_loop_and_the_batch_order_does_not_matter(cfg, monkeypatch):
    """A batch of unequal lengths in chunks of 7 input samples: each chunk simulates only the trajectories
    still running (ddtp.plant.twin sorts them by length), given in any order; the logs are the numpy
    reference's for the batch as given, bit for bit."""
    import ddtp.plant.twin as twin_module

    rng = np.random.default_rng(3)
    batch = [
        settle_padding(line(rng.uniform(0.05, 0.2, 2), rng.uniform(0.05, 0.2, 2), d), 0.02, 400)
        for d in (0.3, 0.05, 0.2, 0.1, 0.05, 0.25, 0.15, 0.08, 0.12)
    ]
    twin = StageTwin(cfg.plant)
    monkeypatch.setattr(twin_module, "_NOISE_CHUNK", 7 * twin.substeps * 2 * len(batch))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fast = twin._simulate_batch(batch, np.random.default_rng(8))
    ref = _reference_loop(twin, batch, np.random.default_rng(8))
    assert [len(f) for f in fast] == [len(g) for g in ref]
    for f, g in zip(fast, ref):
        np.testing.assert_array_equal(f, g)


@pytest.mark.parametrize(
    "name, lo, hi",
    [
        ("exp", -708.0, 0.0),
        ("exp", -1.0, 44.0),
        ("tanh", -0.6, 0.6),
        ("tanh", -30.0, 30.0),
        ("tanh", -1e-3, 1e-3),
        ("sin", -80.0, 80.0),
        ("sin", -1.0, 1.0),
    ],
)
def test_vectorised_functions_within_two_ulp_of_numpy(name, lo, hi):
    from ddtp.plant.fastmath import evaluate

    x = np.random.default_rng(3).uniform(lo, hi, 200_000)
    ref = getattr(np, name)(x)
    got = evaluate(name, x)
    ulp = np.abs(got - ref) / np.spacing(np.abs(ref))
    assert ulp.max() <= 2.0, (name, x[np.argmax(ulp)])
    if name == "exp":
        assert evaluate("exp", np.array([-800.0]))[0] == 0.0  # below -708: 0 (the twin's Stribeck term)
    if name == "tanh":
        assert np.array_equal(evaluate("tanh", np.array([-50.0, 50.0])), [-1.0, 1.0])
