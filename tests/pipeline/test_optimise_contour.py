"""The user-contour command on a part that is not in the repository (models made here)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import torch

from conftest import ROOT, known_system, smoke_config
from ddtp.cli import StageContext
from ddtp.errors import ConfigError, DataError
from ddtp.geometry.references import constant_speed
from ddtp.model.ann import AxisANN, ModelSpec, Scaling
from ddtp.pipeline.optimise_contour import run
from ddtp.plant.limits import InputGuard


def write_part(path, scale_mm=2.0):
    """A rounded triangle with a notch (made up here), in mm."""
    th = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    rad = scale_mm * (1 + 0.2 * np.cos(3 * th))
    pts = np.column_stack([rad * np.cos(th), rad * np.sin(th)])
    pts = np.vstack([pts[:16], [[0.2 * scale_mm, 0.2 * scale_mm]], pts[16:]])
    lines = ["# closed: true", "x_mm,y_mm"] + [f"{x:.5f},{y:.5f}" for x, y in pts]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    d = tmp_path_factory.mktemp("models")
    known_system().save(d / "lti.json")
    torch.manual_seed(0)
    for axis in "xy":  # an untrained full-size network: the command must run with any valid model
        spec = ModelSpec("nl2", axis, 200, [200, 200, 100, 100, 50, 25, 12, 6], 0.01, 400.0, 1)
        m = AxisANN(spec, Scaling([1e-3] * 200, 0.0, 1e-6))
        m.save(d / "ann" / f"{axis}.pt")
    return d


def config(tmp_path, models, part, *extra):
    return smoke_config(
        f"contour.path={part}",
        f"contour.linear_model={models / 'lti.json'}",
        f"contour.ann={models / 'ann'}",
        f"contour.output_dir={tmp_path / 'out'}",
        "tracking.enabled=false",
        "optim.a_max_m_s2=3.0",
        *extra,
    )


def test_optimises_a_new_part_and_writes_a_runnable_reference(tmp_path, models):
    part = tmp_path / "bracket.csv"
    write_part(part)
    cfg = config(tmp_path, models, part)
    summary = run(cfg, StageContext("optimise_contour", ROOT, tmp_path))
    out = tmp_path / "out" / "bracket"
    ref = pd.read_csv(out / "reference.csv", comment="#")
    assert list(ref.columns) == ["t_s", "r_x_m", "r_y_m", "gamma_x_m", "gamma_y_m", "predicted_deviation_m"]
    np.testing.assert_allclose(np.diff(ref["t_s"]), 1 / 400.0, rtol=1e-9)
    settle = int(round(cfg.optim.settle_s * 400))
    assert len(ref) == summary["samples"] + settle
    assert summary["duration_s"] == pytest.approx((summary["samples"] - 1) / 400.0)
    assert summary["stage1_status"] == "converged" and summary["stage1_message"] == "Solve_Succeeded"
    # the machine accepts it: inside the workspace and below its absolute acceleration limit
    InputGuard(cfg.plant.workspace, cfg.plant.limits).check(ref[["r_x_m", "r_y_m"]].to_numpy(), 1 / 400.0, "reference")
    # placed at the workspace centre
    w = cfg.plant.workspace
    centre = ref[["r_x_m", "r_y_m"]].to_numpy()[: summary["samples"]].mean(axis=0)
    assert np.allclose(centre, [(w.x_min_m + w.x_max_m) / 2, (w.y_min_m + w.y_max_m) / 2], atol=1e-3)
    saved = json.loads((out / "summary.json").read_text())
    assert saved["twin_um"]["optimised"]["L2_um"] > 0 and saved["twin_um"]["baseline"]["L2_um"] > 0


def test_bad_part_or_limit_is_refused_before_writing(tmp_path, models):
    big = tmp_path / "big.csv"
    write_part(big, scale_mm=400.0)
    with pytest.raises(DataError, match="big.csv.*workspace"):  # the part is wrong: its file is named
        run(config(tmp_path, models, big), StageContext("optimise_contour", ROOT, tmp_path))
    with pytest.raises(ConfigError, match="contour.path"):
        run(smoke_config("tracking.enabled=false"), StageContext("optimise_contour", ROOT, tmp_path))
    assert not (tmp_path / "out").exists()


def test_a_baseline_the_machine_refuses_does_not_lose_the_result(tmp_path, models, monkeypatch, capsys):
    """A part with sharp corners: its constant-speed baseline of the optimised T may exceed the machine's
    absolute acceleration (the twin refuses it); the optimised reference is still written."""
    import ddtp.optim.evaluation as evaluation  # the twin's comparison, where the baseline is made

    part = tmp_path / "sharp.csv"
    write_part(part)

    def jerky(contour, duration_s, rate):  # a baseline with a step in it: far beyond 40 m/s^2
        r = constant_speed(contour, duration_s, rate)
        r[len(r) // 2 :, 0] += 1e-3
        return r

    monkeypatch.setattr(evaluation, "constant_speed", jerky)
    summary = run(config(tmp_path, models, part), StageContext("optimise_contour", ROOT, tmp_path))
    assert "acceleration" in summary["baseline_refused"] and summary["twin_um"]["baseline"] is None
    assert summary["twin_um"]["optimised"]["L2_um"] > 0
    assert (tmp_path / "out" / "sharp" / "reference.csv").is_file()
    assert "no twin baseline" in capsys.readouterr().err
