"""ddtp.drone.campaign: the planner a scene's settings name, the checks before any flight, a planner's
summary over its seeds, and the random halls of the calibration study."""

from __future__ import annotations

import operator
from dataclasses import replace

import numpy as np
import pytest

from conftest import smoke_config
from ddtp.drone import campaign
from ddtp.drone.campaign import (
    SETTINGS_PATHS,
    flight_tasks,
    flights_summary,
    fly_seeds,
    make_planner,
    random_halls,
    seed_record,
    square_wave,
)
from ddtp.drone.mission import MissionResult
from ddtp.drone.planning import FreeSpace, Greedy, RecedingHorizon, SquareWave
from ddtp.drone.terrain import Terrain
from ddtp.errors import ArgumentError


@pytest.fixture(scope="module")
def dc():
    return smoke_config().drone


def open_hall(dc, no_fly=()) -> FreeSpace:
    """C_free everywhere inside the config's box: q_pos far above tau on a 1 m lattice."""
    xs, ys = np.arange(0.0, 33.0), np.arange(0.0, 33.0)
    sigma = np.broadcast_to(1e-6 * np.eye(6), (len(ys), len(xs), 6, 6)).copy()
    lc = dc.localisation
    return FreeSpace(xs, ys, np.full((len(ys), len(xs)), 1e3), sigma, lc.tau, lc.box, list(no_fly), lc.altitude_m, 0.0)


def grid(dc):
    return dc.map.grid((0.0, 30.0, 0.0, 32.0), 0.2)


def test_each_planner_name_gives_the_planner_it_names_with_its_settings(dc):
    free = open_hall(dc)
    sw = make_planner(dc, "square_wave", grid(dc), free, 0.2)
    assert type(sw) is SquareWave and len(sw.waypoints) == dc.budget.steps + 1
    np.testing.assert_allclose(sw.waypoints[0], dc.start_xy)
    g = make_planner(dc, "greedy", grid(dc), free, 0.2)
    assert type(g) is Greedy and g.radius == pytest.approx(sw.step_m) and len(g.theta) == dc.planners.greedy.headings
    rh = make_planner(dc, "receding_horizon", grid(dc), free, 0.2)
    c = dc.planners.receding_horizon
    assert type(rh) is RecedingHorizon and (rh.horizon, rh.beam, len(rh.theta)) == (c.horizon, c.beam, c.headings)
    assert rh.pred.lidar is dc.lidar and rh.pred.positions == dc.planners.predictor.positions
    assert square_wave(dc).step_m == pytest.approx(sw.step_m)  # every planner's step R


def test_a_bad_planner_or_its_settings_raise_the_librarys_error_naming_the_argument(dc):
    free = open_hall(dc)
    with pytest.raises(ArgumentError, match="unknown planner 'zigzag'") as exc:
        make_planner(dc, "zigzag", grid(dc), free, 0.2)
    assert exc.value.argument == "planner"
    three = replace(dc, planners=replace(dc.planners, square_wave=replace(dc.planners.square_wave, rect=[0, 1, 2])))
    with pytest.raises(ArgumentError, match=r"needs \[x0, x1, y0, y1\]") as exc:
        square_wave(three)
    assert exc.value.argument == "rect"
    with pytest.raises(ArgumentError, match="leaves C_free") as exc:  # a no-fly bay across the lawnmower
        make_planner(dc, "square_wave", grid(dc), open_hall(dc, [(10.0, 12.0, 0.0, 32.0)]), 0.2)
    assert exc.value.argument == "rect"
    low = replace(open_hall(dc), z=dc.map.prior_mean_m + 0.5 * dc.lidar.d_min_m)
    with pytest.raises(ArgumentError, match="within d_min") as exc:
        make_planner(dc, "greedy", grid(dc), low, 0.2)
    assert exc.value.argument == "free"
    rh = dc.planners.receding_horizon
    for arg in ("horizon", "beam"):  # a 0 is refused, not read as "unset"
        zero = replace(dc, planners=replace(dc.planners, receding_horizon=replace(rh, **{arg: 0})))
        with pytest.raises(ArgumentError, match=f"needs {arg} >= 1") as exc:
            make_planner(zero, "receding_horizon", grid(dc), free, 0.2)
        assert exc.value.argument == arg


def test_a_start_outside_c_free_and_a_bad_budget_are_refused_before_any_flight(dc):
    free = open_hall(dc)
    t = Terrain(np.zeros((33, 31)), 1.0, 1.0)
    for bad, argument in (
        (replace(dc, budget=replace(dc.budget, steps=0)), "steps"),
        (replace(dc, seeds=[]), "seeds"),
        (replace(dc, start_xy=[0.5, 2.0]), "start_xy"),
        (replace(dc, planner="zigzag"), "planner"),
    ):
        with pytest.raises(ArgumentError) as exc:
            flight_tasks(bad, t, free, 0.2, np.zeros((0, 3)))
        assert exc.value.argument == argument


def test_a_planners_summary_over_its_seeds(dc):
    def result(v: float, fuse_s: float, fused: float, wall_s: float) -> MissionResult:
        r = MissionResult("p", np.zeros((2, 2)), np.zeros((1, 2)), np.array([0.0, v]), np.array([1.0, 2.0]), np.ones(2))
        r.volume_sd_full_m3, r.timings_s = 3.0, {"fuse": fuse_s, "fused": fused, "wall": wall_s}
        return r

    recs = [
        seed_record(s, result(v, f, n, w), 100.0)
        for s, v, f, n, w in ((3, 110.0, 1.0, 100, 5.0), (4, 95.0, 3.0, 500, 9.0))
    ]
    assert (
        recs[0]["seed"] == 3 and recs[0]["rel_error_pct"] == pytest.approx(10.0) and recs[1]["within_2sigma"] is False
    )
    s = flights_summary(replace(dc, seeds=[3, 4]), recs, 100.0, 12.0)
    assert (s["scene"], s["planner"], s["seeds"], s["steps"]) == (dc.scene, dc.planner, [3, 4], dc.budget.steps)
    assert s["rel_error_pct_mean"] == pytest.approx(2.5) and s["abs_rel_error_pct_mean"] == pytest.approx(7.5)
    assert s["fusion_measurements_per_s"] == pytest.approx(600 / 4.0) and s["flight_wall_s_median"] == pytest.approx(
        7.0
    )
    assert s["stage_wall_s"] == 12.0 and s["per_seed"] is recs and s["step_m"] == pytest.approx(square_wave(dc).step_m)


def test_random_halls_are_drawn_from_their_seed_inside_the_hall():
    cc = smoke_config("drone/scene=sand").drone
    hall, piles = cc.terrain.sand, cc.calibration.piles
    halls = random_halls(hall, piles, 3, 5)
    assert [h.seed for h in halls] == [5, 6, 7] and all(h.extent_m == hall.extent_m for h in halls)
    assert [h.piles for h in halls] == [h.piles for h in random_halls(hall, piles, 3, 5)]  # repeatable
    assert halls[0].piles != random_halls(hall, piles, 1, 6)[0].piles  # another seed, another layout
    x0, x1, y0, y1 = hall.extent_m
    for h in halls:
        assert piles.count[0] <= len(h.piles) <= piles.count[1]
        for p in h.piles:
            for x, y in (p.start, p.end):
                assert (
                    x0 + piles.margin_m <= x <= x1 - piles.margin_m and y0 + piles.margin_m <= y <= y1 - piles.margin_m
                )
    with pytest.raises(ArgumentError) as exc:
        random_halls(hall, replace(piles, margin_m=20.0), 1, 0)
    assert exc.value.argument == "margin_m"


def test_every_argument_the_checks_name_has_its_field_in_the_drone_settings(dc):
    for path in SETTINGS_PATHS.values():
        operator.attrgetter(path)(dc)  # raises where the path names no field
    assert SETTINGS_PATHS["rect"] == "planners.square_wave.rect" and SETTINGS_PATHS["free"] == "localisation.altitude_m"


def test_fly_seeds_flies_each_seed_once_and_summarises_them_against_the_truth(dc, monkeypatch):
    flown = []

    def fake_flight(dc_, name, terrain, free, gp, sigma_t, feats, seed, snapshots):
        flown.append((name, seed, snapshots))
        v = 100.0 + seed
        r = MissionResult(name, np.zeros((2, 2)), np.zeros((1, 2)), np.array([0.0, v]), np.ones(2), np.ones(2))
        r.volume_sd_full_m3, r.timings_s = 1.0, {"fuse": 1.0, "fused": 10.0, "wall": 2.0}
        return r

    monkeypatch.setattr(campaign, "one_flight", fake_flight)
    two = replace(dc, seeds=[2, 4], planner="square_wave")
    results, s = fly_seeds(two, Terrain(np.zeros((33, 31)), 1.0, 1.0), open_hall(dc), 0.2, np.zeros((0, 3)), 100.0, 1)
    snaps = tuple(k for k in dc.budget.snapshot_steps if 0 <= k <= dc.budget.steps)
    assert flown == [("square_wave", 2, snaps), ("square_wave", 4, ())]  # the first seed keeps the maps
    assert [r.volume_m3[-1] for r in results] == [102.0, 104.0] and [q["seed"] for q in s["per_seed"]] == [2, 4]
    assert s["rel_error_pct_mean"] == pytest.approx(3.0) and s["true_volume_m3"] == 100.0 and s["stage_wall_s"] >= 0.0
    with pytest.raises(ArgumentError) as exc:  # refused before any flight
        fly_seeds(
            replace(two, seeds=[]), Terrain(np.zeros((33, 31)), 1.0, 1.0), open_hall(dc), 0.2, np.zeros((0, 3)), 1.0
        )
    assert exc.value.argument == "seeds" and len(flown) == 2
