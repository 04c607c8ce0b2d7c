"""ddtp.plotting.chapter2: what a figure draws from the files the stages wrote."""

from __future__ import annotations

import numpy as np

from ddtp.experiments.dataset import Trajectory
from ddtp.geometry.contour import Contour
from ddtp.geometry.shapes import circle
from ddtp.plotting.chapter2 import training_sample


def traj(source: str, shape: str) -> Trajectory:
    return Trajectory(np.zeros((3, 2)), {"source": source, "shape": shape})


def test_the_training_sample_is_random_motion_and_one_spiral():
    logs = [traj("random", "random")] * 5 + [traj("regular", "circle_1"), traj("regular", "spiral_2")]
    picked = training_sample(logs, 4)
    assert [t.meta["shape"] for t in picked] == ["random", "random", "random", "spiral_2"]
    # without a spiral: another regular shape; with few random trajectories: fewer than asked
    assert [t.meta["shape"] for t in training_sample(logs[:1] + logs[5:6], 4)] == ["random", "circle_1"]
    assert len(training_sample(logs, 1)) == 1 and training_sample(logs, 1)[0].meta["shape"] == "spiral_2"


def test_figs_on_the_twin_draw_the_shapes_present_with_the_airfoils_detail_at_its_trailing_edge(tmp_path, monkeypatch):
    import ddtp.plotting.chapter2 as chapter2

    letter = circle(2e-3, 200, name="letter_r")
    foil = Contour(np.array([[0.0, 0.0], [0.03, 0.001], [0.05, 0.0], [0.03, -0.001]]), closed=True, name="airfoil")
    contours = {"letter_r": letter, "airfoil": foil}
    trace = {f"letter_r/{k}/gamma": letter.vertices + 1e-6 * (i + 1) for i, k in enumerate(("optimised", "baseline"))}
    written = chapter2.figs_on_the_twin(contours, trace, 1.0, {}, 2.0, 1e-5, 400.0, tmp_path)
    assert written == ["fig_2_8_letter_r.png", "fig_2_10a_letter_r.png"]  # no airfoil traces: not drawn
    assert all((tmp_path / f).read_bytes()[:4] == b"\x89PNG" for f in written)
    seen = {}
    monkeypatch.setattr(
        chapter2,
        "fig_xy_detail",
        lambda c, outs, mu, title, path, centre_m=None: seen.update(outputs=list(outs), centre=centre_m, title=title),
    )
    monkeypatch.setattr(chapter2, "fig_deviation_speed", lambda *args: None)
    airfoil = {"airfoil/stage1/gamma": foil.vertices, "airfoil/optimised/gamma": foil.vertices}
    written = chapter2.figs_on_the_twin(contours, {}, 1.0, airfoil, 2.0, 1e-5, 400.0, tmp_path)
    assert written == ["fig_2_9_airfoil.png", "fig_2_10b_airfoil.png"]
    assert seen["outputs"] == ["stage1", "optimised"]  # in drawing order, the baseline absent
    np.testing.assert_array_equal(seen["centre"], [0.05, 0.0])  # the largest x
    assert "(50.0, 0.0) mm" in seen["title"] and "a_max 2 m/s²" in seen["title"]
