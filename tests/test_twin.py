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
    contours = dict((c.name, c) for c, _ in build_geometries(cfg.geometry, cfg.plant, str(ROOT / cfg.paths.airfoil_dat)))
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
    contours = dict((c.name, c) for c, _ in build_geometries(cfg.geometry, cfg.plant, str(ROOT / cfg.paths.airfoil_dat)))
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
