"""The calibration checks (ddtp.plant.calibration): each target holds inside its band, misses outside, and a
miss fails the stage unless told not to."""

from __future__ import annotations

import pytest

from conftest import ROOT
from ddtp.errors import CalibrationMiss
from ddtp.plant.calibration import enforce, model_checks, twin_checks, twin_metrics
from ddtp.reports import load_thesis_results


def values(**change):
    v = {
        "nominal": {
            "duration_s": 0.783,
            "time_rms_um": 305.6,
            "tracking_sigma_x_um": 150.0,
            "tracking_sigma_y_um": 200.0,
        },
        "letters": {"T_at_deviation_s": 8.1},
        "repeatability_um": {"x": 2.0, "y": 2.1},
        "coupling_um": {"x_to_y": 0.1, "y_to_x": 0.1},
        "stage1": {"T_s": [0.8, 0.5], "ratio": 0.625, "converged": True},
    }
    for path, x in change.items():
        part, key = path.split("__")
        v[part][key] = x
    return v


@pytest.fixture
def thesis():
    return load_thesis_results(ROOT / "data/raw/reference/thesis_results.yaml")


def missed(cfg, thesis, **change):
    return [c.name.split(":")[0] for c in twin_checks(values(**change), cfg.plant.calibration, thesis) if not c.holds]


def test_the_thesis_machine_itself_passes(cfg, thesis):
    assert missed(cfg, thesis) == []


def test_each_target_misses_outside_its_band(cfg, thesis):
    cal = cfg.plant.calibration
    assert missed(cfg, thesis, nominal__time_rms_um=305.6 * (1 + cal.time_rms_tolerance) * 1.01) != []
    assert missed(cfg, thesis, nominal__time_rms_um=305.6 * (1 - cal.time_rms_tolerance) * 0.99) != []
    assert missed(cfg, thesis, nominal__time_rms_um=305.6 * (1 + cal.time_rms_tolerance) * 0.99) == []
    assert missed(cfg, thesis, letters__T_at_deviation_s=8.1 * (1 + cal.letters_time_tolerance) * 1.01) != []
    assert missed(cfg, thesis, letters__T_at_deviation_s=None) != []  # the curve never reached 26 um
    assert missed(cfg, thesis, nominal__tracking_sigma_y_um=100.0) == ["Y errs more than X"]
    assert len(missed(cfg, thesis, repeatability_um__y=cal.repeatability_um[1] + 0.5)) == 1
    assert len(missed(cfg, thesis, coupling_um__y_to_x=cal.coupling_max_um * 2)) == 1
    assert len(missed(cfg, thesis, stage1__ratio=cal.time_ratio_max + 0.01)) == 1
    assert len(missed(cfg, thesis, stage1__converged=False)) == 1


def test_model_checks_ask_for_both_the_ratio_and_the_ann_sigma(cfg):
    cal = cfg.plant.calibration
    ok = model_checks([48.0, 156.0], [3.2, 6.0], cal)
    assert all(c.holds for c in ok)
    ratio_low = model_checks([20.0, 156.0], [3.2, 6.0], cal)  # x: 6.25 < 10
    assert [c.holds for c in ratio_low] == [False, True, True, True]
    sloppy = model_checks([480.0, 1560.0], [32.0, 60.0], cal)  # ratios hold, the ANN is too coarse
    assert [c.holds for c in sloppy] == [True, True, False, False]


def test_a_miss_fails_the_stage_unless_switched_off(cfg, thesis, capsys):
    checks = twin_checks(values(stage1__ratio=0.95), cfg.plant.calibration, thesis)
    with pytest.raises(CalibrationMiss, match="stage 1 on letter_r"):
        enforce("twin_calibration", checks, fail_on_miss=True)
    enforce("twin_calibration", checks, fail_on_miss=False)
    assert "missed" in capsys.readouterr().out
    enforce("twin_calibration", twin_checks(values(), cfg.plant.calibration, thesis), fail_on_miss=True)


def test_twin_metrics_name_each_measurement_and_leave_out_a_curve_that_never_reaches_the_deviation():
    m = twin_metrics(values())
    assert m["nominal_time_rms_um"] == 305.6 and m["letters_T_at_deviation_s"] == 8.1
    assert (m["repeatability_y_um"], m["coupling_x_to_y_um"], m["stage1_time_ratio"]) == (2.1, 0.1, 0.625)
    assert len(m) == 4 + 1 + 2 + 2 + 1
    assert "letters_T_at_deviation_s" not in twin_metrics(values(letters__T_at_deviation_s=None))
