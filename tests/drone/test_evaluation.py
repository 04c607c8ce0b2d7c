"""ddtp.drone.evaluation: the volume tables' rows over the seeds and the halls, and the verdicts worded
from their numbers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import smoke_config
from ddtp.drone.evaluation import (
    calibration_note,
    calibration_rows,
    calibration_table,
    calibration_verdict,
    calibration_z,
    camera_view,
    free_map,
    planner_verdict,
    report_metrics,
    scene_facts,
    scene_flights,
    scene_rows,
    sigma_numbers,
    start_view,
    value_range,
    volume_rows,
    volume_tables,
    z_scores,
)
from ddtp.drone.localisation import FlightBox
from ddtp.drone.planning import FreeSpace
from ddtp.drone.scene import panel_features
from ddtp.drone.store import SceneFiles, free_arrays, terrain_arrays
from ddtp.drone.terrain import Terrain


def test_the_planner_verdict_names_a_planner_only_where_it_beats_both_by_more_than_the_scatter():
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
    assert "paired differences" in planner_verdict({**base, "receding_horizon": flights(0.2, 0.3)}, paired=True)


def hall_flight(planner: str, v: float, cal_v: float, sd: float = 1.0, cal_sd: float = 2.0) -> dict:
    true = 100.0
    return {
        "planner": planner,
        "true_volume_m3": true,
        "volume_m3": v,
        "sigma_v_m3": sd,
        "rel_error_pct": v - true,
        "sigma_over_mu_pct": 100 * sd / v,
        "cal_volume_m3": cal_v,
        "cal_sigma_v_m3": cal_sd,
        "cal_rel_error_pct": cal_v - true,
        "cal_sigma_over_mu_pct": 100 * cal_sd / cal_v,
    }


def test_calibration_rows_score_z_over_the_halls_and_the_verdict_reads_them():
    flights = [
        hall_flight("square_wave", 104.0, 101.0),  # z: 4 and 0.5
        hall_flight("greedy", 90.0, 103.0),  # z: -10 and 1.5
        hall_flight("square_wave", 98.0, 98.0),  # z: -2 and -1
        hall_flight("greedy", 101.0, 99.0),  # z: 1 and -0.5
    ]
    np.testing.assert_allclose(z_scores(flights, "square_wave", ""), [4.0, -2.0])
    np.testing.assert_allclose(calibration_z(flights, ["greedy"])["calibrated"]["greedy"], [1.5, -0.5])
    rows = calibration_rows(flights, ["square_wave", "greedy"])
    assert [(r["planner"], r["estimator"]) for r in rows] == [
        ("square wave", "thesis"),
        ("square wave", "calibrated"),
        ("greedy", "thesis"),
        ("greedy", "calibrated"),
    ]
    sq, sq_cal = rows[0], rows[1]
    assert sq["halls"] == 2 and sq["abs_rel_error_pct"] == "3.00" and sq["rel_error_pct"] == "+1.00 ± 3.00"
    assert sq["mean_abs_z"] == "3.00" and sq["sd_z"] == "3.00" and sq["coverage_2sigma"] == "1/2"  # |z| = 2 holds V
    assert (
        sq_cal["mean_abs_z"] == "0.75" and sq_cal["coverage_2sigma"] == "2/2" and sq_cal["abs_rel_error_pct"] == "1.50"
    )
    assert (
        rows[3]["mean_abs_z"] == "1.00"
        and rows[3]["abs_rel_error_pct"] == "2.00"
        and rows[2]["abs_rel_error_pct"] == "5.50"
    )
    # square wave: |z| 0.75, 2/2, 1.50 % <= 3.00 %; greedy: |z| 1.00, 2/2, 2.00 % <= 5.50 %
    assert calibration_verdict(rows).endswith("over the random halls for: square wave, greedy.")
    rows[3]["coverage_2sigma"] = "1/2"
    assert calibration_verdict(rows).endswith("for: square wave; not for: greedy.")


def test_value_range_keeps_both_ends_even_where_they_agree():
    assert value_range([0.5, 2.25, 1.0], ".1f") == "0.5–2.2"
    assert value_range([1.0, 1.0], ".0%") == "100%–100%"


def summary(errs, sds, cal_errs, cal_sds, samples=(1000, 3000), cell_rms=(0.1, 0.3)) -> dict:
    """A summary over seeds as ddtp.drone.campaign.flights_summary writes it, from a few numbers."""
    v = 100.0
    per_seed = [
        {
            "samples": n,
            "sigma_v_m3": sd,
            "cell_rms_error_m": c,
            "within_2sigma": abs(e) <= 2 * sd,
            "cal_within_2sigma": abs(ce) <= 2 * cs,
        }
        for n, sd, c, e, ce, cs in zip(samples, sds, cell_rms, errs, cal_errs, cal_sds)
    ]
    e, ce = np.array(errs), np.array(cal_errs)
    out = {"per_seed": per_seed}
    for pre, err, sd in (("", e, np.array(sds)), ("cal_", ce, np.array(cal_sds))):
        out |= {
            f"{pre}rel_error_pct_mean": float(np.mean(err / v * 100)),
            f"{pre}rel_error_pct_sd": float(np.std(err / v * 100)),
            f"{pre}abs_rel_error_pct_mean": float(np.mean(np.abs(err) / v * 100)),
            f"{pre}sigma_over_mu_pct_mean": float(np.mean(sd / v * 100)),
            f"{pre}sigma_over_mu_pct_sd": float(np.std(sd / v * 100)),
            f"{pre}error_over_sigma_mean": float(np.mean(np.abs(err) / sd)),
            f"{pre}coverage_2sigma": float(np.mean(np.abs(err) <= 2 * sd)),
        }
    return out


def test_sigma_numbers_and_the_volume_rows_of_a_planner():
    s = summary([3.0, -1.0], [1.0, 0.5], [1.0, 0.5], [1.0, 1.0])
    n = sigma_numbers(s, (0.0, 10.0, 0.0, 4.0), cells=10)  # 4 m^2 cells
    assert n["returns"] == 2000.0 and n["cell_rms_error_cm"] == pytest.approx(20.0)
    assert n["cell_sigma_cm"] == pytest.approx(100 * 0.75 / (4.0 * np.sqrt(10)))  # sigma^V / (A sqrt(cells))
    assert n["error_over_sigma"] == pytest.approx(2.5) and n["cal_coverage"] == 1.0
    thesis, cal = volume_rows("dem", "square_wave", s, {"relative_error_pct": 1.5, "sigma_over_mu_pct": 0.4})
    assert (thesis["planner"], thesis["estimator"], cal["estimator"], thesis["seeds"]) == (
        "square wave",
        "thesis",
        "calibrated",
        2,
    )
    assert thesis["rel_error_pct"] == "+1.00 ± 2.00" and thesis["abs_rel_error_pct"] == "2.00"
    assert thesis["thesis_rel_error_pct"] == "1.50" and thesis["thesis_sigma_over_mu_pct"] == "0.40"
    assert cal["thesis_rel_error_pct"] == "–" and thesis["coverage_2sigma"] == "1/2" and cal["coverage_2sigma"] == "2/2"
    assert volume_rows("sand", "greedy", s, {})[0]["thesis_rel_error_pct"] == "–"  # no thesis value


def test_the_calibration_note_names_the_overconfident_and_the_calibrated():
    ok = {"error_over_sigma": 3.0, "cal_error_over_sigma": 0.8, "cal_coverage": 1.0, "abs_err": 2.0, "cal_abs_err": 1.0}
    worse = ok | {"error_over_sigma": 1.0, "cal_abs_err": 2.5}
    common = {"returns": 1000.0, "cell_rms_error_cm": 5.0, "cell_sigma_cm": 1.0}
    note = calibration_note({("dem", "square_wave"): ok | common, ("sand", "greedy"): worse | common})
    assert note["overconfident"] == ["dem square wave"] and note["calibrated"] == ["dem square wave"]
    assert note["spans"]["error_over_sigma"] == "1.0–3.0" and note["spans"]["cal_abs_err"] == "1.00–2.50"
    assert note["spans"]["returns"] == "1000–1000" and note["spans"]["cal_coverage"] == "100%–100%"


def test_scene_rows_take_the_cells_of_the_square_waves_map_and_report_metrics_pick_the_keys():
    s = summary([3.0, -1.0], [1.0, 0.5], [1.0, 0.5], [1.0, 1.0])
    for q in s["per_seed"]:
        q |= dict.fromkeys(("sigma_full_over_mu_pct", "cal_pose_sigma_m3", "cal_gp_sigma_m3", "cal_unseen_cells"), 1.0)
        q |= dict.fromkeys(("cal_unseen_sigma_m3", "cal_unseen_error_m3", "cells_seen", "path_length_m"), 1.0)
        q |= {"cal_seen_error_m3": 1.0, "cal_seen_sigma_m3": 1.0, "flight_s": 1.0, "timings_s": {"plan": 0.5}}
        q |= {"within_2sigma_full": True}
    maps = {"square_wave": np.zeros((2, 5))}
    diffs = {"square_wave": np.array([0.01, -0.03, 0.02])}
    rows, flights, sigmas = scene_rows("dem", (0.0, 10.0, 0.0, 4.0), {"square_wave": s, "greedy": s}, maps, diffs, {})
    assert len(rows) == 4 and [f["planner"] for f in flights] == ["square wave", "greedy"]
    assert sigmas[("dem", "greedy")] == sigma_numbers(s, (0.0, 10.0, 0.0, 4.0), 10)  # the square wave's 10 cells
    assert flights[0]["survey_median_cm"] == "1.0" and flights[0]["survey_p99_cm"] == "3.0"
    assert flights[1]["survey_median_cm"] == "–" and flights[0]["coverage_2sigma_full"] == "2/2"
    s["fusion_measurements_per_s"], s["flight_wall_s_median"] = 1e6, 2.0
    s |= {"abs_rel_error_pct_max": 3.0, "coverage_2sigma_full": 1.0}
    m = report_metrics({"dem": {"greedy": s}})
    assert m["dem"]["greedy"]["cal_error_over_sigma_mean"] == s["cal_error_over_sigma_mean"]
    assert "per_seed" not in m["dem"]["greedy"] and len(m["dem"]["greedy"]) == 15


def test_the_free_map_is_c_free_on_its_lattice():
    q = np.array([[20.0, 5.0], [20.0, 20.0]])
    fs = FreeSpace(
        np.arange(2.0), np.arange(2.0), q, np.zeros((2, 2, 6, 6)), 10.0, FlightBox((0, 1), (0, 1), (0, 9)), [], 1.0, 0.0
    )
    np.testing.assert_array_equal(free_map(fs), [[True, False], [True, True]])


def test_a_scenes_facts_come_from_its_files():
    t = Terrain(np.zeros((5, 9)), 0.5, 0.5, 1.0, 2.0)
    tz = {"volume_m3": np.array(12.5), "sigma_t": np.array(0.25)}
    sz = {"points": np.zeros((7, 3)), "scale_error": np.array(-0.001)}
    f = scene_facts("hall", t, tz, {"steps": 6, "step_m": 12.1, "seeds": [0, 1], "per_seed": []}, sz)
    assert f == {
        "name": "hall",
        "extent_m": (1.0, 5.0, 2.0, 4.0),
        "volume_m3": 12.5,
        "sigma_t": 0.25,
        "steps": 6,
        "step_m": 12.1,
        "seeds": [0, 1],
        "survey_points": 7,
        "scale_error": -0.001,
    }


def test_the_calibration_table_holds_the_rows_every_flights_volume_and_both_verdicts():
    flights = [
        hall_flight("square_wave", 104.0, 101.0),
        hall_flight("greedy", 90.0, 103.0),
        hall_flight("square_wave", 98.0, 98.0) | {"true_volume_m3": 99.0},
        hall_flight("greedy", 101.0, 99.0) | {"true_volume_m3": 99.0},
    ]
    t = calibration_table(flights, ["square_wave", "greedy"])
    assert t["rows"] == calibration_rows(flights, ["square_wave", "greedy"]) and t["volumes"] == [
        100.0,
        100.0,
        99.0,
        99.0,
    ]
    assert t["verdict"] == calibration_verdict(t["rows"]) and "paired differences" in t["planner_verdict"]


def full_summary(errs, cal_errs) -> dict:
    """:func:`summary` with every per-seed key the flight rows and the verdict read, and the budget."""
    s = summary(errs, [1.0, 0.5], cal_errs, [1.0, 0.5], samples=(1000, 3000)[: len(errs)])
    for q, ce in zip(s["per_seed"], cal_errs):
        q |= dict.fromkeys(("sigma_full_over_mu_pct", "cal_pose_sigma_m3", "cal_gp_sigma_m3", "cal_unseen_cells"), 1.0)
        q |= dict.fromkeys(("cal_unseen_sigma_m3", "cal_unseen_error_m3", "cells_seen", "path_length_m"), 1.0)
        q |= {"cal_seen_error_m3": 1.0, "cal_seen_sigma_m3": 1.0, "flight_s": 1.0, "timings_s": {"plan": 0.5}}
        q |= {"within_2sigma_full": True, "cal_rel_error_pct": ce, "cal_sigma_over_mu_pct": 0.5}
    return s | {"steps": 6, "step_m": 10.0, "seeds": [3, 5]}


def scene_files(name: str, planners=("square_wave", "greedy")) -> SceneFiles:
    """A flat hall 1 m high (x 0..10, y 0..4 m), surveyed exactly; each planner's final map 0.8 m."""
    xx, yy = np.meshgrid(np.arange(0.0, 10.01, 0.5), np.arange(0.0, 4.01, 0.5))
    t = Terrain(np.ones_like(xx), 0.5, 0.5)
    pts = np.column_stack([xx.ravel(), yy.ravel(), np.ones(xx.size)])
    xs, ys = np.arange(0.0, 11.0), np.arange(0.0, 5.0)
    q = np.full((5, 11), 20.0)
    q[:, 0] = 0.0
    fs = FreeSpace(xs, ys, q, np.zeros((5, 11, 6, 6)), 10.0, FlightBox((0, 10), (0, 4), (0, 9)), [], 7.0, 0.25)
    flights = {
        p: {
            "summary_json": np.array(json.dumps(full_summary([1.0, -2.0], [0.5, 0.5]))),
            "snapshot3/mean": np.full((4, 10), 0.8),
            "snapshot3/sd": np.full((4, 10), 0.1),
        }
        for p in planners
    }
    survey = {"points": pts, "scale_error": np.array(0.0)}
    return SceneFiles(name, terrain_arrays(t, 10.0, 0.01), survey, free_arrays(fs, np.ones((4, 3))), flights)


def test_a_scenes_flights_come_from_its_files_and_its_maps_meet_the_survey():
    box = FlightBox((1, 10), (0, 4), (0, 9))
    s = scene_flights(scene_files("hall"), box, (1.0, 3.0))
    assert s.name == "hall" and s.volume_m3 == 10.0 and s.terrain.extent_m == (0.0, 10.0, 0.0, 4.0)
    assert s.seeds == {"square_wave": 3, "greedy": 3} and s.summaries["greedy"]["steps"] == 6
    assert s.free.box is box and s.free.yaw == 0.25 and not s.free_map[:, 0].any() and s.free_map[:, 1:].all()
    np.testing.assert_array_equal(s.finals["greedy"], np.full((4, 10), 0.8))
    d = s.diffs["square_wave"]
    # the survey's points with 1 <= y <= 3 m among the map's cell centres (x 0.5..9.5 m), 0.2 m above the map
    assert d.size == 19 * 5 and np.allclose(d, -0.2)


def test_the_volume_tables_put_the_thesis_beside_the_first_scene_only():
    box = FlightBox((0, 10), (0, 4), (0, 9))
    scenes = [scene_flights(scene_files(n), box, (1.0, 3.0)) for n in ("dem", "sand")]
    thesis = {"square_wave": {"relative_error_pct": 1.5, "sigma_over_mu_pct": 0.4}}
    t = volume_tables(scenes, thesis)
    assert [(r["scene"], r["planner"], r["estimator"]) for r in t["rows"][:3]] == [
        ("dem", "square wave", "thesis"),
        ("dem", "square wave", "calibrated"),
        ("dem", "greedy", "thesis"),
    ]
    assert len(t["rows"]) == 8 and [r["thesis_rel_error_pct"] for r in t["rows"][::2]] == ["1.50", "–", "–", "–"]
    assert [f["scene"] for f in t["flight_rows"]] == ["dem", "dem", "sand", "sand"]
    assert t["flight_rows"][0]["survey_median_cm"] == "-20.0"
    assert [f["name"] for f in t["scenes"]] == ["dem", "sand"] and t["scenes"][1]["seeds"] == [3, 5]
    assert [v["scene"] for v in t["verdicts"]] == ["dem", "sand"] and "Square wave and greedy" in t["verdicts"][0][
        "text"
    ]
    every = ["dem square wave", "dem greedy", "sand square wave", "sand greedy"]
    assert t["note"]["spans"]["abs_err"] == "1.50–1.50" and t["note"]["overconfident"] == every  # |error| / sigma 2.5
    assert t["note"]["calibrated"] == every  # the calibrated one's 0.75, coverage 2/2, |error| 0.5 % < 1.5 %


def test_the_cameras_view_at_the_start_is_the_hovering_poses():
    dc = smoke_config().drone
    files = scene_files("hall")
    feats = panel_features(dc.features)
    files.free["features"] = feats
    s = scene_flights(files, dc.localisation.box, (1.0, 3.0))
    v = camera_view(dc.camera, s, [2.0, 3.0], 7.0, dc.flight.min_features)
    uv, vis, q = start_view(dc.camera, feats, np.array([2.0, 3.0, 7.0]), 0.25, dc.flight.min_features)
    np.testing.assert_array_equal(v.start_xyz, [2.0, 3.0, 7.0])
    np.testing.assert_array_equal(v.uv, uv)
    assert (v.detected == vis).all() and v.q_pos == q and v.image_px == (dc.camera.width_px, dc.camera.height_px)
    assert 0 < vis.sum() < len(feats) or vis.all()
