"""ddtp.plotting.chapter4: a scene's figures drawn from its stages' files, under the thesis's numbers."""

from __future__ import annotations

import numpy as np

from ddtp.drone.evaluation import CameraView, SceneFlights
from ddtp.drone.localisation import FlightBox
from ddtp.drone.planning import FreeSpace
from ddtp.drone.store import SceneFiles
from ddtp.drone.terrain import Terrain
from ddtp.plotting.chapter4 import maps_figure, scene_figures, volume_figures


def test_the_first_scene_draws_the_simulations_maps_and_a_further_one_its_warehouses():
    assert maps_figure(0, "dem", "greedy") == "fig_4_7_maps_greedy.png"
    assert maps_figure(0, "sand", "receding_horizon") == "fig_4_7b_maps_receding_horizon.png"
    assert maps_figure(1, "sand", "square_wave") == "fig_4_9_maps_sand_square_wave.png"
    assert maps_figure(2, "hall", "greedy") == "fig_4_10_maps_hall_greedy.png"


def flight(steps: tuple[int, ...]) -> dict[str, np.ndarray]:
    out = {"seed3/waypoints": np.array([[1.0, 1.0], [5.0, 1.0], [5.0, 3.0]])}
    out |= {"seed3/samples": np.array([0, 100, 250]), "seed3/volume_m3": np.array([5.0, 7.5, 8.0])}
    out["seed3/volume_sd_m3"] = np.array([2.0, 0.5, 0.3])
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


def test_the_reports_figures_are_the_first_scenes_simulation_and_every_scenes_maps_and_survey(tmp_path):
    xx, yy = np.meshgrid(np.arange(0.0, 10.01, 0.5), np.arange(0.0, 8.01, 0.5))
    terrain = Terrain(0.1 * xx + 0.05 * yy, 0.5, 0.5)
    pts = np.column_stack([xx.ravel(), yy.ravel(), terrain.heights_m.ravel()])
    xs, ys = np.arange(0.0, 11.0), np.arange(0.0, 9.0)
    q = np.full((9, 11), 20.0)
    free = FreeSpace(xs, ys, q, np.zeros((9, 11, 6, 6)), 10.0, FlightBox((0, 10), (0, 8), (0, 9)), [], 7.0, 0.0)
    feats = np.column_stack([np.full(6, 12.0), np.linspace(0, 8, 6), np.linspace(1, 6, 6)])

    def scene(name: str) -> SceneFlights:
        flights = {"square_wave": flight((1, 2)), "greedy": flight(())}
        files = SceneFiles(name, {"volume_m3": np.array(8.5)}, {"points": pts}, {"features": feats}, flights)
        diffs = {"square_wave": np.array([0.1, -0.1, 0.05])}
        return SceneFlights(files, terrain, free, q > 10.0, {}, {"square_wave": 3, "greedy": 3}, {}, diffs)

    view = CameraView(np.array([1.0, 1.0, 7.0]), np.full((6, 2), 100.0), np.ones(6, bool), 30.0, (640, 480))
    drawn = volume_figures(tmp_path, [scene("dem"), scene("hall")], view, (2.0, 6.0))
    assert [p.name for p in drawn] == [
        "fig_4_1_scene.png",
        "fig_4_2_camera_view.png",
        "fig_4_5_truth_qpos.png",
        "fig_4_8_volume.png",
        "fig_4_6_maps_square_wave.png",
        "fig_4_11_survey_dem.png",
        "fig_4_12_survey_heights_dem.png",
        "fig_4_9_maps_hall_square_wave.png",
        "fig_4_11_survey_hall.png",
        "fig_4_12_survey_heights_hall.png",
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in drawn)  # each drawn, none else
