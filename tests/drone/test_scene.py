"""ddtp.drone.scene: the scene's terrain as its settings build it, the wall's features, and what the
terrain and C_free stages report of them."""

from __future__ import annotations

import zlib
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import ROOT, smoke_config
from ddtp.drone.localisation import FlightBox
from ddtp.drone.planning import FreeSpace, free_space
from ddtp.drone.scene import (
    build_terrain,
    free_space_summary,
    lattice,
    panel_features,
    scene_free_space,
    scene_terrain,
    terrain_summary,
)
from ddtp.drone.survey import survey
from ddtp.drone.terrain import Pile, Terrain
from ddtp.errors import ArgumentError


def terrain(*overrides: str):
    cfg = smoke_config(*overrides)
    return build_terrain(cfg.drone.terrain, ROOT)[0], cfg


def test_the_vertical_scale_multiplies_the_dems_heights_only():
    t1, _ = terrain()
    t3, _ = terrain("drone.terrain.vertical_scale=3")
    assert t3.extent_m == t1.extent_m
    np.testing.assert_allclose(t3.heights_m, 3 * t1.heights_m)
    assert t3.volume_m3() == pytest.approx(3 * t1.volume_m3())


def test_a_scene_picks_its_terrain():
    dem, cfg = terrain()
    sand, scfg = terrain("drone/scene=sand")
    assert cfg.drone.scene == "dem" and scfg.drone.scene == "sand" and scfg.drone.terrain.source == "sand"
    assert sand.heights_m.max() > 2.0 > dem.heights_m.max()  # the piles are metres high, the DEM at 1e-3 under one


def test_the_cone_sits_at_the_origin_with_its_exact_volume_and_bad_settings_name_their_argument():
    tc = smoke_config().drone.terrain
    cone = SimpleNamespace(radius_m=2.0, repose_deg=45.0, spacing_m=0.05, margin_m=0.5)
    t, exact = build_terrain(replace(tc, source="cone", cone=cone), ROOT)
    assert (t.x0_m, t.y0_m) == (0.0, 0.0) and exact == pytest.approx(np.pi * 2.0**2 * 2.0 / 3)
    assert t.volume_m3() == pytest.approx(exact, rel=1e-2)
    with pytest.raises(ArgumentError, match="height grid file") as exc:
        build_terrain(replace(tc, source="file", file=None), ROOT)
    assert exc.value.argument == "file"
    sand = replace(smoke_config("drone/scene=sand").drone.terrain.sand, piles=[Pile([5, 5], [5, 5], 1.0, 2.0)])
    with pytest.raises(ArgumentError) as exc:
        build_terrain(replace(tc, source="sand", sand=sand), ROOT)
    assert exc.value.argument == "sand.piles[0]"  # the stage prefixes its group: drone.terrain.sand.piles[0]


def test_panel_features_lie_on_the_wall_panel_by_panel_and_no_panel_is_refused():
    panels = [
        SimpleNamespace(y=[0.0, 2.0], z=[1.0, 3.0], ny=3, nz=2),
        SimpleNamespace(y=[5.0, 5.0], z=[4.0, 4.0], ny=1, nz=1),
    ]
    f = panel_features(SimpleNamespace(wall_x_m=-1.5, panels=panels))
    assert f.shape == (7, 3) and np.all(f[:, 0] == -1.5)
    np.testing.assert_array_equal(f[:6, 1:], [[0, 1], [1, 1], [2, 1], [0, 3], [1, 3], [2, 3]])
    np.testing.assert_array_equal(f[6], [-1.5, 5.0, 4.0])
    with pytest.raises(ArgumentError, match="no feature panel") as exc:
        panel_features(SimpleNamespace(wall_x_m=0.0, panels=[]))
    assert exc.value.argument == "panels"


def test_the_terrain_summary_of_a_plane_and_its_exact_survey():
    x, y = np.arange(0.0, 10.01, 0.5), np.arange(0.0, 4.01, 0.5)
    xx, yy = np.meshgrid(x, y)
    t = Terrain(1.0 + 0.1 * xx, 0.5, 0.5)
    pts = np.array([[1.0, 1.0, 1.1 + 0.3], [4.0, 2.0, 1.4 - 0.4]])  # errors +0.3 and -0.4 m
    s = terrain_summary(t, None, pts, 0.01)
    assert s["shape"] == [9, 21] and s["extent_m"] == [0.0, 10.0, 0.0, 4.0] and s["area_m2"] == 40.0
    assert s["volume_m3"] == pytest.approx(40 * 1.5) and s["exact_volume_m3"] is None
    assert s["max_height_m"] == pytest.approx(2.0) and s["mean_height_m"] == pytest.approx(1.5)
    assert s["survey_points"] == 2 and s["survey_scale_error"] == 0.01
    assert s["survey_rms_error_m"] == pytest.approx(np.sqrt((0.3**2 + 0.4**2) / 2))


def test_the_lattice_spans_the_terrain_and_the_summary_counts_c_free():
    t = Terrain(np.zeros((5, 9)), 0.5, 0.5, 1.0, 2.0)  # x 1..5, y 2..4
    xs, ys = lattice(t, 1.0)
    np.testing.assert_allclose(xs, [1, 2, 3, 4, 5])
    np.testing.assert_allclose(ys, [2, 3, 4])
    q = np.zeros((3, 5))
    q[1:, 1:4] = [[10.0, 20.0, 30.0], [40.0, 50.0, 60.0]]
    fs = FreeSpace(xs, ys, q, np.zeros((3, 5, 6, 6)), 25.0, FlightBox((0, 9), (0, 9), (0, 9)), [], 1.0, 0.0)
    s = free_space_summary(fs, 12)
    assert s["lattice"] == [5, 3] and s["features"] == 12 and s["tau"] == 25.0
    assert s["fraction_free"] == pytest.approx(np.mean(q > 25.0))  # nodes: their own q_pos
    assert s["q_pos_percentiles"]["p50"] == pytest.approx(35.0) and s["unobservable_fraction"] == pytest.approx(9 / 15)


def test_a_scenes_terrain_and_survey_and_its_errors_named_by_their_path_in_the_drone_settings():
    dc = smoke_config().drone
    t, exact, points, eps = scene_terrain(dc, ROOT)
    np.testing.assert_array_equal(t.heights_m, build_terrain(dc.terrain, ROOT)[0].heights_m)
    assert exact is None
    again, eps_again = survey(t, dc.survey, zlib.crc32(b"dem"))  # one draw per scene name
    np.testing.assert_array_equal(points, again)
    assert eps == eps_again
    assert not np.array_equal(scene_terrain(replace(dc, scene="other"), ROOT)[2], points)
    small = replace(
        dc.terrain, source="cone", cone=SimpleNamespace(radius_m=2.0, repose_deg=45.0, spacing_m=0.1, margin_m=0.5)
    )
    for bad, argument, words in (
        (replace(dc, terrain=small), "localisation.box", r"leaves the terrain's domain x \[0, 5\] m"),
        (replace(dc, terrain=replace(dc.terrain, source="file", file=None)), "terrain.file", "height grid file"),
        (replace(dc, survey=replace(dc.survey, spacing_m=500.0)), "survey.spacing_m", "leaves no point"),
    ):
        with pytest.raises(ArgumentError, match=words) as exc:
            scene_terrain(bad, ROOT)
        assert exc.value.argument == argument


def test_a_scenes_c_free_and_the_features_and_starts_it_refuses():
    dc = smoke_config().drone
    t = Terrain(np.zeros((33, 31)), 1.0, 1.0)  # x 0..30, y 0..32 m: the hall's floor
    fs, feats = scene_free_space(dc, t)
    lc = dc.localisation
    xs, ys = lattice(t, lc.lattice_m)
    ref = free_space(dc.camera, feats, xs, ys, lc.altitude_m, 0.0, lc.box, lc.no_fly, lc.tau, dc.flight.min_features)
    np.testing.assert_array_equal(fs.q, ref.q)
    np.testing.assert_array_equal(feats, panel_features(dc.features))
    assert 0.0 < fs.fraction_free() < 1.0 and fs.free(np.array(dc.start_xy))[0]
    behind = replace(dc.features, wall_x_m=-5.0)  # the features behind the camera: no pose anywhere
    for bad, argument, words in (
        (replace(dc, features=replace(dc.features, panels=[])), "features.panels", "no feature panel"),
        (replace(dc, features=behind), "features", "no feasible start"),
        (replace(dc, start_xy=[5.0, 30.0]), "start_xy", "outside C_free"),  # in the crane bay
    ):
        with pytest.raises(ArgumentError, match=words) as exc:
            scene_free_space(bad, t)
        assert exc.value.argument == argument
