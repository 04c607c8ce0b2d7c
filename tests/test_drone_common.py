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


def test_the_planner_verdict_names_a_planner_only_where_it_beats_both_by_more_than_the_scatter():
    from ddtp.pipeline.drone_common import planner_verdict

    def flights(err, sig, n=10):
        rng = np.random.default_rng(int(100 * err))
        return [
            {"cal_rel_error_pct": err + 0.01 * rng.normal(), "cal_sigma_over_mu_pct": sig + 0.01 * rng.normal()}
            for _ in range(n)
        ]

    base = {"square_wave": flights(0.5, 0.8), "greedy": flights(0.4, 0.6)}
    good = planner_verdict({**base, "receding_horizon": flights(0.2, 0.3)})
    assert "beaten by receding horizon" in good and good.count("— lower") == 2
    half = planner_verdict({**base, "receding_horizon": flights(0.45, 0.3)})  # lower sigma, error between them
    assert "beaten by no planner" in half and "mean |error| 0.45 %" in half and half.count("— lower") == 1
