"""ddtp.drone.store: the scenes' file names, and the arrays each file holds read back into the objects
they were written from."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ddtp.drone.localisation import FlightBox
from ddtp.drone.mission import MissionResult
from ddtp.drone.planning import FreeSpace
from ddtp.drone.store import (
    FREE_FILE,
    PLANNERS,
    SURVEY_FILE,
    TERRAIN_FILE,
    final_map,
    flight_arrays,
    flight_file,
    free_arrays,
    free_from,
    load_npz,
    load_scene,
    metrics_name,
    metrics_stem,
    scene_dir,
    snapshots,
    summary,
    terrain_arrays,
    terrain_from,
)
from ddtp.drone.terrain import Terrain
from ddtp.errors import DataError
from ddtp.io import write_npz


def test_a_scene_names_its_files():
    assert scene_dir("data/processed/drone", "sand") == "data/processed/drone/sand"
    assert metrics_name("drone_flight", "sand", "greedy") == "drone_flight_sand_greedy.json"
    assert metrics_name("drone_terrain", "dem") == "drone_terrain_dem.json"
    assert [flight_file(p) for p in PLANNERS] == [
        "flight_square_wave.npz",
        "flight_greedy.npz",
        "flight_receding_horizon.npz",
    ]


def test_a_missing_file_names_the_stage_that_writes_it(tmp_path):
    with pytest.raises(DataError, match="run the drone_terrain@dem stage first"):
        load_npz(tmp_path / "terrain.npz", "drone_terrain@dem")


def test_terrain_and_free_space_come_back_from_their_files(tmp_path):
    t = Terrain(np.arange(12.0).reshape(3, 4), 0.5, 0.25, 1.0, -2.0)
    write_npz(tmp_path / "t.npz", **terrain_arrays(t, 3.5, 0.2))
    tz = load_npz(tmp_path / "t.npz", "x")
    back = terrain_from(tz)
    np.testing.assert_array_equal(back.heights_m, t.heights_m)
    assert (back.dx_m, back.dy_m, back.x0_m, back.y0_m) == (0.5, 0.25, 1.0, -2.0) and back.extent_m == t.extent_m
    assert float(tz["volume_m3"]) == 3.5 and float(tz["sigma_t"]) == 0.2
    box = FlightBox((0.0, 3.0), (0.0, 2.0), (1.0, 9.0))
    q = np.array([[5.0, 20.0, 30.0], [40.0, 0.0, 60.0]])
    fs = FreeSpace(np.arange(3.0), np.arange(2.0), q, np.ones((2, 3, 6, 6)), 10.0, box, [(0.5, 1.5, -1, 3)], 7.0, 0.3)
    feats = np.ones((4, 3))
    write_npz(tmp_path / "f.npz", **free_arrays(fs, feats))
    fz = load_npz(tmp_path / "f.npz", "x")
    back = free_from(fz, box)
    np.testing.assert_array_equal(back.q, q)
    np.testing.assert_array_equal(fz["features"], feats)
    assert (back.tau, back.z, back.yaw, back.no_fly) == (10.0, 7.0, 0.3, [(0.5, 1.5, -1.0, 3.0)])
    pts = np.array([[2.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    np.testing.assert_array_equal(back.free(pts), fs.free(pts))
    np.testing.assert_array_equal(back.free(pts), [True, False, False])  # a no-fly strip; q_pos under tau


def _result(seed: int, snaps: dict) -> MissionResult:
    wp = np.full((3, 2), float(seed))
    return MissionResult("p", wp, wp[:2], np.array([1.0, 2.0, 3.0]), np.ones(3), np.arange(3.0), snapshots=snaps)


def test_a_flight_file_holds_each_seeds_curves_the_first_seeds_maps_and_the_summary(tmp_path):
    maps = {k: {"mean": np.full((2, 3), k), "sd": np.full((2, 3), -k)} for k in (0, 2, 10)}
    arrays = flight_arrays([7, 9], [_result(7, maps), _result(9, {})], {"seeds": [7, 9], "x": 1.5})
    assert list(arrays)[:5] == [f"seed7/{k}" for k in ("waypoints", "path_xy", "volume_m3", "volume_sd_m3", "samples")]
    assert list(arrays)[-1] == "summary_json" and "seed9/samples" in arrays
    write_npz(tmp_path / "flight.npz", **arrays)
    flight = load_npz(tmp_path / "flight.npz", "x")
    assert summary(flight) == {"seeds": [7, 9], "x": 1.5}
    snaps = snapshots(flight)
    assert sorted(snaps) == [0, 2, 10]  # step numbers, not their order as text
    np.testing.assert_array_equal(snaps[10]["sd"], np.full((2, 3), -10.0))
    np.testing.assert_array_equal(final_map(flight), np.full((2, 3), 10.0))
    assert final_map({"summary_json": np.array(json.dumps({}))}) is None


def test_a_scenes_files_load_together_and_a_missing_one_names_its_stage(tmp_path):
    assert metrics_stem("drone_flight", "sand", "greedy") == "drone_flight_sand_greedy"
    assert metrics_stem("drone_localisation", "dem") + ".json" == metrics_name("drone_localisation", "dem")
    t = Terrain(np.ones((3, 4)), 0.5, 0.5)
    write_npz(tmp_path / TERRAIN_FILE, **terrain_arrays(t, 1.5, 0.1))
    write_npz(tmp_path / SURVEY_FILE, points=np.zeros((2, 3)), scale_error=0.01)
    write_npz(tmp_path / FREE_FILE, features=np.ones((5, 3)))
    write_npz(tmp_path / flight_file("greedy"), summary_json=np.array("{}"))
    files = load_scene(tmp_path, "hall", ["greedy"])
    assert files.name == "hall" and list(files.flights) == ["greedy"] and float(files.terrain["volume_m3"]) == 1.5
    assert files.survey["points"].shape == (2, 3) and files.free["features"].shape == (5, 3)
    with pytest.raises(DataError, match="run the drone_flight@hall-square_wave stage first"):
        load_scene(tmp_path, "hall")  # every planner by default
    (tmp_path / SURVEY_FILE).unlink()
    with pytest.raises(DataError, match="survey.npz.*run the drone_terrain@hall stage first"):
        load_scene(tmp_path, "hall", ["greedy"])
