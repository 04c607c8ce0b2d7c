"""The stage twin: guard (Table 1.1), determinism, repeatability, calibration targets."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from conftest import ROOT, ramp
from ddtp.errors import PlantLimitError
from ddtp.geometry.build import build_geometries
from ddtp.plant import StageTwin
from ddtp.plant.calibration import twin_checks
from ddtp.plant.measurements import measure
from ddtp.plant.twin import settle_padding
from ddtp.reports import load_thesis_results


def test_refuses_input_outside_workspace(cfg):
    twin = StageTwin(cfg.plant)
    r = ramp([0.1, 0.1], [0.31, 0.1], 1.0)
    with pytest.raises(PlantLimitError, match="outside the workspace"):
        twin.run([r], np.random.default_rng(0))


def test_refuses_acceleration_above_absolute_limit(cfg):
    twin = StageTwin(cfg.plant)
    r = ramp([0.1, 0.1], [0.2, 0.1], 0.05)  # 0.1 m in 50 ms: peak about 240 m/s^2
    with pytest.raises(PlantLimitError, match="absolute limit"):
        twin.run([r], np.random.default_rng(0))


def test_refuses_nan(cfg):
    r = ramp([0.1, 0.1], [0.12, 0.1], 1.0)
    r[10, 0] = np.nan
    with pytest.raises(PlantLimitError, match="NaN"):
        StageTwin(cfg.plant).run([r], np.random.default_rng(0))


def test_warns_above_recommended_but_runs(cfg):
    r = ramp([0.1, 0.1], [0.2, 0.1], 0.2)  # peak 15 m/s^2 > 3, < 40
    with pytest.warns(UserWarning, match="recommended"):
        out = StageTwin(cfg.plant).run([r], np.random.default_rng(0))
    assert out[0].shape == r.shape


def test_same_seed_same_output_and_batching_is_transparent(cfg):
    twin = StageTwin(cfg.plant)
    a = settle_padding(ramp([0.1, 0.1], [0.12, 0.11], 1.0), 0.5, 400)
    b = ramp([0.2, 0.15], [0.18, 0.12], 1.5)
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
    """The twin's own targets against the thesis's machine (all but stage 1's, which needs the model)."""
    contours = dict(
        (c.name, c) for c, _ in build_geometries(cfg.geometry, cfg.plant, str(ROOT / cfg.paths.airfoil_dat))
    )
    thesis = load_thesis_results(ROOT / cfg.paths.thesis_results)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        values, _ = measure(cfg.plant, cfg.optim, contours, thesis)
    values["stage1"] = {"T_s": [1.0, 0.5], "ratio": 0.5, "converged": True}  # checked by the stage
    checks = twin_checks(values, cfg.plant.calibration, thesis)
    assert [c.name for c in checks if not c.holds] == []
    assert values["nominal"]["time_rms_um"] > 2 * values["nominal"]["L2_um"]  # the lag counts in time, not in contour


def test_setpoint_delay_shifts_the_response(cfg):
    """A latency of whole input periods delays the output by as many samples (no noise, no cogging: the
    stage at rest stays at rest)."""
    plant = dataclasses.replace(
        cfg.plant,
        setpoint_delay_s=0.0,
        noise=dataclasses.replace(cfg.plant.noise, force_sigma_x_n=0.0, force_sigma_y_n=0.0),
        x=dataclasses.replace(cfg.plant.x, cogging_amplitude_n=0.0),
        y=dataclasses.replace(cfg.plant.y, cogging_amplitude_n=0.0),
    )
    r = settle_padding(ramp([0.1, 0.1], [0.11, 0.105], 0.5), 0.3, 400)
    k = 3
    late = dataclasses.replace(plant, setpoint_delay_s=k / plant.input_rate_hz)
    rng = np.random.default_rng(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        now, then = StageTwin(plant).run([r], rng)[0], StageTwin(late).run([r], rng)[0]
    np.testing.assert_allclose(then[k:], now[:-k], atol=2e-7)  # two encoder counts
    np.testing.assert_allclose(then[:k], np.repeat(r[:1], k, axis=0), atol=2e-7)
    # a fractional latency lies between its neighbours
    half = StageTwin(dataclasses.replace(plant, setpoint_delay_s=0.5 / plant.input_rate_hz)).run([r], rng)[0]
    one = StageTwin(dataclasses.replace(plant, setpoint_delay_s=1.0 / plant.input_rate_hz)).run([r], rng)[0]
    moving = np.linalg.norm(np.diff(now, axis=0), axis=1) > 1e-6
    d_half, d_one = (np.linalg.norm(o[1:] - now[1:], axis=1)[moving] for o in (half, one))
    assert 0.3 < np.median(d_half / d_one) < 0.7
