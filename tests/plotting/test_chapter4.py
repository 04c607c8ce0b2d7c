"""ddtp.plotting.chapter4: a scene's figures drawn from its stages' files, under the thesis's numbers."""

from __future__ import annotations

import numpy as np

from ddtp.drone.terrain import Terrain
from ddtp.plotting.chapter4 import maps_figure, scene_figures


def test_the_first_scene_draws_the_simulations_maps_and_a_further_one_its_warehouses():
    assert maps_figure(0, "dem", "greedy") == "fig_4_7_maps_greedy.png"
    assert maps_figure(0, "sand", "receding_horizon") == "fig_4_7b_maps_receding_horizon.png"
    assert maps_figure(1, "sand", "square_wave") == "fig_4_9_maps_sand_square_wave.png"
    assert maps_figure(2, "hall", "greedy") == "fig_4_10_maps_hall_greedy.png"


def flight(steps: tuple[int, ...]) -> dict[str, np.ndarray]:
    out = {"seed3/waypoints": np.array([[1.0, 1.0], [5.0, 1.0], [5.0, 3.0]])}
    for k in steps:
        out[f"snapshot{k}/mean"], out[f"snapshot{k}/sd"] = np.full((4, 5), 0.1 * k), np.full((4, 5), 1.0 / (1 + k))
    return out


def test_scene_figures_draw_the_maps_of_the_planners_that_kept_them_and_the_survey(tmp_path):
    xx, yy = np.meshgrid(np.arange(0.0, 10.01, 0.5), np.arange(0.0, 8.01, 0.5))
    terrain = Terrain(0.1 * xx + 0.05 * yy, 0.5, 0.5)
    pts = np.column_stack([xx.ravel(), yy.ravel(), terrain.heights_m.ravel()])
    flights = {"square_wave": flight((1, 2)), "greedy": flight(())}  # greedy kept no map
    diffs = {"square_wave": np.array([0.1, -0.1, 0.05])}
    scene_figures(tmp_path, 1, "hall", terrain, flights, {"square_wave": 3, "greedy": 3}, pts, (2.0, 6.0), diffs)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "fig_4_11_survey_hall.png",
        "fig_4_12_survey_heights_hall.png",
        "fig_4_9_maps_hall_square_wave.png",
    ]
    empty = tmp_path / "none"
    empty.mkdir()
    scene_figures(empty, 1, "hall", terrain, {"greedy": flight(())}, {"greedy": 3}, pts, (2.0, 6.0), {})
    assert list(empty.iterdir()) == []  # no map, no survey figure either (its cells are a map's)
