"""ddtp.pipeline.drone_common: the scene's terrain as the config builds it."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import ROOT, smoke_config
from ddtp.pipeline.drone_common import build_terrain, metrics_name, scene_dir


def terrain(*overrides: str):
    cfg = smoke_config(*overrides)
    return build_terrain(cfg.drone, ROOT)[0], cfg


def test_the_vertical_scale_multiplies_the_dems_heights_only():
    t1, _ = terrain()
    t3, _ = terrain("drone.terrain.vertical_scale=3")
    assert t3.extent_m == t1.extent_m
    np.testing.assert_allclose(t3.heights_m, 3 * t1.heights_m)
    assert t3.volume_m3() == pytest.approx(3 * t1.volume_m3())


def test_a_scene_picks_its_terrain_and_names_its_files():
    dem, cfg = terrain()
    sand, scfg = terrain("drone/scene=sand")
    assert cfg.drone.scene == "dem" and scfg.drone.scene == "sand" and scfg.drone.terrain.source == "sand"
    assert sand.heights_m.max() > 2.0 > dem.heights_m.max()  # the piles are metres high, the DEM at 1e-3 under one
    assert scene_dir("data/processed/drone", "sand") == "data/processed/drone/sand"
    assert metrics_name("drone_flight", "sand", "greedy") == "drone_flight_sand_greedy.json"
