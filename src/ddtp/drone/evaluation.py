"""Chapter 4's flights judged: the tables' rows over the seeds (``volume.md``) and over random halls
(``volume_calibration.md``), the verdicts worded from their numbers, and what the figures show beside them
(the final maps against the independent survey, the camera's view at the start).

A flight's record is :func:`ddtp.drone.mission.score` with its checks against the truth
(:func:`ddtp.drone.mission.check_against_truth`); a planner's summary over the seeds is
:func:`ddtp.drone.campaign.flights_summary`.  Both estimators are judged alike: the thesis's (4.13)-(4.15)
(no prefix) and the calibrated one of :mod:`ddtp.drone.volume` (``cal_``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ddtp.drone.localisation import Camera, FlightBox, pose_covariance, q_pos
from ddtp.drone.mission import compare
from ddtp.drone.planning import FreeSpace
from ddtp.drone.store import SceneFiles, final_map, free_from, summary, terrain_from
from ddtp.drone.survey import survey_differences
from ddtp.drone.terrain import Terrain
from ddtp.reports import fmt

FloatArray = NDArray[np.float64]
ESTIMATORS = {"thesis": "", "calibrated": "cal_"}  # the tables' name of an estimator -> its records' prefix
REPORT_KEYS = (  # drone_report's metrics: per scene and planner, these of its summary
    "rel_error_pct_mean",
    "rel_error_pct_sd",
    "abs_rel_error_pct_max",
    "sigma_over_mu_pct_mean",
    "error_over_sigma_mean",
    "coverage_2sigma",
    "coverage_2sigma_full",
    "cal_rel_error_pct_mean",
    "cal_rel_error_pct_sd",
    "cal_abs_rel_error_pct_mean",
    "cal_sigma_over_mu_pct_mean",
    "cal_error_over_sigma_mean",
    "cal_coverage_2sigma",
    "fusion_measurements_per_s",
    "flight_wall_s_median",
)


def planner_verdict(flights: dict[str, list[dict[str, Any]]], pre: str = "cal_", paired: bool = False) -> str:
    """One line: does a planner beyond the thesis's two beat both the square wave and greedy on the
    estimator ``pre`` (mean |error| and mean sigma^V / mu^V both lower, by more than the standard error of
    the difference, :func:`ddtp.drone.mission.compare`; ``paired``: flight i of every planner over the same
    terrain)?  Worded from the numbers, whichever way they fall."""
    base = [p for p in ("square_wave", "greedy") if p in flights]
    parts, winners = [], []
    for cand in (p for p in flights if p not in base):
        wins = True
        said = []
        for key, label in ((f"{pre}abs_rel_error_pct", "mean |error|"), (f"{pre}sigma_over_mu_pct", "σ^V/μ^V")):
            rows = {
                p: [{key: abs(q[f"{pre}rel_error_pct"]) if "abs" in key else q[key]} for q in fs]
                for p, fs in flights.items()
            }
            cmp = [compare(rows[cand], rows[b], key, paired) for b in base]
            beat = all(c < b - se for c, b, se in cmp)
            wins &= beat
            said.append(
                f"{label} {cmp[0][0]:.2f} % against "
                + ", ".join(f"{b.replace('_', ' ')}'s {m:.2f} % (± {se:.2f})" for b, (_, m, se) in zip(base, cmp))
                + (" — lower" if beat else " — not lower by more than the standard error")
            )
        parts.append(f"{cand.replace('_', ' ')}: " + "; ".join(said))
        if wins:
            winners.append(cand.replace("_", " "))
    verdict = f"beaten by {', '.join(winners)}" if winners else "beaten by no planner here"
    se = "the standard error of the paired differences" if paired else "the seeds' standard error"
    return f"**Square wave and greedy {verdict}** (both lower, by more than {se}): " + "; ".join(parts) + "."


# ------------------------------------------------------------------------ over a scene's seeds ----
@dataclass(frozen=True)
class SceneFlights:
    """What ``volume.md`` and the scene's figures show of one scene's files (:func:`scene_flights`).

    Attributes
    ----------
    files
        The scene's files (:func:`ddtp.drone.store.load_scene`).
    terrain
        The true terrain (``terrain.npz``).
    free
        C_free (4.7) inside the flight box (``free_space.npz``).
    free_map
        C_free on its lattice, (ny, nx) (:func:`free_map`).
    summaries
        planner -> its flights' summary over the seeds (:func:`ddtp.drone.campaign.flights_summary`).
    seeds
        planner -> its first seed, the flight whose GP maps the file kept.
    finals
        planner -> its last GP mean map, heights (ny, nx) m, where the file kept one.
    diffs
        planner -> its final surface minus the survey in the band (:func:`~ddtp.drone.survey.survey_differences`), m.
    """

    files: SceneFiles
    terrain: Terrain
    free: FreeSpace
    free_map: NDArray[np.bool_]
    summaries: dict[str, dict[str, Any]]
    seeds: dict[str, int]
    finals: dict[str, FloatArray]
    diffs: dict[str, FloatArray]

    @property
    def name(self) -> str:
        return self.files.name

    @property
    def volume_m3(self) -> float:
        """The true volume V (4.1)."""
        return float(self.files.terrain["volume_m3"])


def scene_flights(files: SceneFiles, box: FlightBox, y_band: tuple[float, float]) -> SceneFlights:
    """One scene's :class:`SceneFlights` from its files, C_free inside the flight ``box``, the survey
    compared in ``y_band`` (y0, y1) m."""
    terrain = terrain_from(files.terrain)
    sums = {p: summary(a) for p, a in files.flights.items()}
    finals = {p: m for p, f in files.flights.items() if (m := final_map(f)) is not None}
    free = free_from(files.free, box)
    return SceneFlights(
        files,
        terrain,
        free,
        free_map(free),
        sums,
        {p: s["seeds"][0] for p, s in sums.items()},
        finals,
        survey_differences(terrain.extent_m, finals, files.survey["points"], y_band),
    )


@dataclass(frozen=True)
class CameraView:
    """Fig. 4.2: the camera hovering at ``start_xyz`` (x, y, z) m at C_free's yaw: the features' image
    coordinates ``uv`` (N, 2) px, which are ``detected``, the pose's ``q_pos`` (4.7) 1/m and the image's
    size ``image_px`` (width, height)."""

    start_xyz: FloatArray
    uv: FloatArray
    detected: NDArray[np.bool_]
    q_pos: float
    image_px: tuple[int, int]


def camera_view(
    camera: Camera, scene: SceneFlights, start_xy: Sequence[float], altitude_m: float, min_features: int
) -> CameraView:
    """The :class:`CameraView` of ``camera`` at ``start_xy`` (x, y) m and ``altitude_m`` over ``scene``, seeing
    its features (``free_space.npz``) at its C_free's yaw, with ``min_features`` for a pose (:func:`start_view`)."""
    start = np.array([*start_xy, altitude_m])
    uv, vis, q = start_view(camera, scene.files.free["features"], start, scene.free.yaw, min_features)
    return CameraView(start, uv, vis, q, (camera.width_px, camera.height_px))


def scene_facts(
    scene: str,
    terrain: Terrain,
    terrain_arrays: Mapping[str, Any],
    square_wave: Mapping[str, Any],
    survey_arrays: Mapping[str, Any],
) -> dict[str, Any]:
    """A scene's line in ``volume.md``: its extent, true volume V (4.1) and sigma_t (``terrain.npz``), the
    budget flown (the square wave's summary: steps, R, seeds) and its survey's size and scale error."""
    return {
        "name": scene,
        "extent_m": terrain.extent_m,
        "volume_m3": float(terrain_arrays["volume_m3"]),
        "sigma_t": float(terrain_arrays["sigma_t"]),
        "steps": square_wave["steps"],
        "step_m": square_wave["step_m"],
        "seeds": square_wave["seeds"],
        "survey_points": len(survey_arrays["points"]),
        "scale_error": float(survey_arrays["scale_error"]),
    }


def start_view(
    camera: Camera, features_g: FloatArray, start_xyz: FloatArray, yaw: float, min_features: int
) -> tuple[FloatArray, NDArray[np.bool_], float]:
    """Fig. 4.2: the image coordinates (N, 2) px of the features, which are detected, and q_pos (4.7)
    1/m of the pose hovering at ``start_xyz`` with ``yaw`` (pitch and roll zero)."""
    chi = np.array([*start_xyz, float(yaw), 0.0, 0.0])  # (x, y, z, yaw, pitch, roll)
    uv, vis = camera.project(chi, features_g)
    sigma, _ = pose_covariance(camera, chi, features_g, min_features)
    return uv, vis, q_pos(sigma)


def free_map(free: FreeSpace) -> NDArray[np.bool_]:
    """C_free (4.7) on its lattice, (ny, nx)."""
    xx, yy = np.meshgrid(free.xs, free.ys)
    return free.free(np.column_stack([xx.ravel(), yy.ravel()])).reshape(xx.shape)


def sigma_numbers(summary: Mapping[str, Any], extent_m: tuple[float, float, float, float], cells: int) -> dict:
    """What a planner's flights say of sigma^V (means over the seeds): the returns, the rms sigma per cell
    the thesis's sigma^V implies (sigma^V / (A sqrt(cells)), cm) beside the cells' true rms error (cm), |error|
    / sigma^V, the calibrated estimate's |error| / sigma^V and +-2 sigma coverage, both mean |errors| (%)."""
    x0, x1, y0, y1 = extent_m
    cell_area = (x1 - x0) * (y1 - y0) / cells
    ps = summary["per_seed"]
    return {
        "returns": float(np.mean([q["samples"] for q in ps])),
        "cell_sigma_cm": 100 * float(np.mean([q["sigma_v_m3"] for q in ps])) / (cell_area * np.sqrt(cells)),
        "cell_rms_error_cm": 100 * float(np.mean([q["cell_rms_error_m"] for q in ps])),
        "error_over_sigma": summary["error_over_sigma_mean"],
        "cal_error_over_sigma": summary["cal_error_over_sigma_mean"],
        "cal_coverage": summary["cal_coverage_2sigma"],
        "abs_err": summary["abs_rel_error_pct_mean"],
        "cal_abs_err": summary["cal_abs_rel_error_pct_mean"],
    }


def volume_rows(scene: str, planner: str, summary: Mapping[str, Any], thesis: Mapping[str, float]) -> list[dict]:
    """``volume.md``'s rows of one scene's planner, one per estimator: the relative error (mean ± sd over
    the seeds), its mean magnitude, sigma^V / mu^V, |error| / sigma^V, the seeds whose V lies within
    mu^V ± 2 sigma^V; ``thesis`` (its ``relative_error_pct``, ``sigma_over_mu_pct``; empty: none) beside the
    thesis estimator's."""
    s, ps = summary, summary["per_seed"]
    rows = []
    for est, pre in ESTIMATORS.items():
        thesis_row = pre == "" and bool(thesis)
        rows.append(
            {
                "scene": scene,
                "planner": planner.replace("_", " "),
                "estimator": est,
                "seeds": len(ps),
                "rel_error_pct": f"{s[pre + 'rel_error_pct_mean']:+.2f} ± {s[pre + 'rel_error_pct_sd']:.2f}",
                "abs_rel_error_pct": fmt(s[pre + "abs_rel_error_pct_mean"], 2),
                "thesis_rel_error_pct": fmt(thesis.get("relative_error_pct"), 2) if thesis_row else "–",
                "sigma_over_mu_pct": f"{s[pre + 'sigma_over_mu_pct_mean']:.3f} ± {s[pre + 'sigma_over_mu_pct_sd']:.3f}",
                "thesis_sigma_over_mu_pct": fmt(thesis.get("sigma_over_mu_pct"), 2) if thesis_row else "–",
                "error_over_sigma": fmt(s[pre + "error_over_sigma_mean"], 2),
                "coverage_2sigma": f"{sum(q[pre + 'within_2sigma'] for q in ps)}/{len(ps)}",
            }
        )
    return rows


def flight_row(
    scene: str, planner: str, summary: Mapping[str, Any], sigmas: Mapping[str, float], survey_diff_m: FloatArray
) -> dict[str, Any]:
    """``volume_flights.csv``'s row of one scene's planner (means over the seeds): sigma^V with the GP's
    covariances, the calibrated sigma^V's parts, its error over the cells seen and unseen, the cells seen,
    the cells' true error against the sigma the thesis's implies (``sigmas``: :func:`sigma_numbers`), the
    final surface against the survey (``survey_diff_m``, m: median, rms, 99th percentile of |.|, cm), the
    budget flown and the planning time."""
    ps, d = summary["per_seed"], survey_diff_m
    return {
        "scene": scene,
        "planner": planner.replace("_", " "),
        "sigma_full_over_mu_pct": fmt(float(np.mean([q["sigma_full_over_mu_pct"] for q in ps])), 3),
        "coverage_2sigma_full": f"{sum(q['within_2sigma_full'] for q in ps)}/{len(ps)}",
        "cal_pose_sigma_m3": fmt(float(np.mean([q["cal_pose_sigma_m3"] for q in ps])), 3),
        "cal_gp_sigma_m3": fmt(float(np.mean([q["cal_gp_sigma_m3"] for q in ps])), 3),
        "cal_seen_error_over_sigma": fmt(
            float(np.mean([abs(q["cal_seen_error_m3"]) / q["cal_seen_sigma_m3"] for q in ps])), 2
        ),
        "cal_seen_coverage_2sigma": f"{sum(abs(q['cal_seen_error_m3']) <= 2 * q['cal_seen_sigma_m3'] for q in ps)}/{len(ps)}",
        "cal_unseen_cells": fmt(float(np.mean([q["cal_unseen_cells"] for q in ps])), 0),
        "cal_unseen_sigma_m3": fmt(float(np.mean([q["cal_unseen_sigma_m3"] for q in ps])), 3),
        "cal_unseen_error_m3": fmt(float(np.mean([q["cal_unseen_error_m3"] for q in ps])), 3),
        "cells_seen_pct": fmt(100 * float(np.mean([q["cells_seen"] for q in ps])), 1),
        "cell_rms_error_cm": fmt(sigmas["cell_rms_error_cm"], 1),
        "cell_sigma_cm": fmt(sigmas["cell_sigma_cm"], 2),
        "survey_median_cm": fmt(100 * float(np.median(d)), 1) if d.size else "–",
        "survey_rms_cm": fmt(100 * float(np.sqrt(np.mean(d**2))), 1) if d.size else "–",
        "survey_p99_cm": fmt(100 * float(np.percentile(np.abs(d), 99)), 1) if d.size else "–",
        "path_m": fmt(float(np.mean([q["path_length_m"] for q in ps])), 1),
        "returns": f"{np.mean([q['samples'] for q in ps]):.0f}",
        "flight_s": fmt(float(np.mean([q["flight_s"] for q in ps])), 0),
        "plan_s": fmt(float(np.mean([q["timings_s"]["plan"] for q in ps])), 2),
    }


def scene_rows(
    scene: str,
    extent_m: tuple[float, float, float, float],
    summaries: Mapping[str, Mapping[str, Any]],
    final_maps: Mapping[str, FloatArray],
    survey_diffs: Mapping[str, FloatArray],
    thesis: Mapping[str, Mapping[str, float]],
) -> tuple[list[dict], list[dict], dict[tuple[str, str], dict]]:
    """One scene's rows of ``volume.md`` (:func:`volume_rows`) and ``volume_flights.csv``
    (:func:`flight_row`), planner by planner of ``summaries`` (planner -> its summary over the seeds), and
    each planner's :func:`sigma_numbers` keyed (scene, planner).  The cells are the square wave's final
    map's (``final_maps``: planner -> heights (ny, nx) m; one cell without it); ``survey_diffs``:
    :func:`~ddtp.drone.survey.survey_differences`; ``thesis``: planner -> its thesis numbers (none: {})."""
    sq = final_maps.get("square_wave")
    cells = sq.size if sq is not None else 1
    rows, flights, sigmas = [], [], {}
    for p, s in summaries.items():
        sigmas[(scene, p)] = sigma_numbers(s, extent_m, cells)
        rows += volume_rows(scene, p, s, thesis.get(p, {}))
        flights.append(flight_row(scene, p, s, sigmas[(scene, p)], survey_diffs.get(p, np.zeros(0))))
    return rows, flights, sigmas


def value_range(values: Sequence[float], spec: str) -> str:
    """``min–max`` of ``values`` in the format ``spec`` (both, even where they are equal)."""
    return f"{min(values):{spec}}–{max(values):{spec}}"


SIGMA_SPANS = {  # sigma_numbers' key -> its format in the note
    "error_over_sigma": ".1f",
    "cell_rms_error_cm": ".1f",
    "cell_sigma_cm": ".2f",
    "returns": ".0f",
    "cal_error_over_sigma": ".2f",
    "cal_coverage": ".0%",
    "cal_abs_err": ".2f",
    "abs_err": ".2f",
}


def calibration_note(sigmas: Mapping[tuple[str, str], Mapping[str, float]]) -> dict[str, Any]:
    """What the measured errors say of sigma^V over the scenes' planners (``sigmas``: (scene, planner) ->
    :func:`sigma_numbers`): each number's range over them (``spans``), the flights whose thesis sigma^V is
    overconfident (mean |error| / sigma^V above 2: ``overconfident``), and those whose calibrated sigma^V is
    calibrated as asked (mean |error| / sigma^V in 0.5–1.3, coverage >= 90 %, |error| no worse than the
    thesis estimator's: ``calibrated``), each named ``<scene> <planner>``."""
    spans = {k: value_range([v[k] for v in sigmas.values()], f) for k, f in SIGMA_SPANS.items()}
    over = [f"{sc} {p.replace('_', ' ')}" for (sc, p), v in sigmas.items() if v["error_over_sigma"] > 2.0]
    ok = [
        f"{sc} {p.replace('_', ' ')}"
        for (sc, p), v in sigmas.items()
        if 0.5 <= v["cal_error_over_sigma"] <= 1.3 and v["cal_coverage"] >= 0.9 and v["cal_abs_err"] <= v["abs_err"]
    ]
    return {"spans": spans, "overconfident": over, "calibrated": ok}


def report_metrics(summaries: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> dict[str, Any]:
    """scene -> planner -> the :data:`REPORT_KEYS` of its summary over the seeds."""
    return {scene: {p: {k: s[k] for k in REPORT_KEYS} for p, s in sums.items()} for scene, sums in summaries.items()}


def volume_tables(
    scenes: Sequence[SceneFlights], thesis: Mapping[str, Mapping[str, float]]
) -> dict[str, list | dict[str, Any]]:
    """``volume.md``'s content over ``scenes``, scene by scene: ``rows`` (:func:`volume_rows`, ``thesis``:
    planner -> its thesis numbers, beside the first scene's), ``flight_rows`` (:func:`flight_row`), ``scenes``
    (:func:`scene_facts`), ``verdicts`` (scene -> :func:`planner_verdict` ``text``) and ``note``
    (:func:`calibration_note` over every scene's planners)."""
    rows, flight_rows, sigmas, facts, verdicts = [], [], {}, [], []
    for index, s in enumerate(scenes):
        r, f, sg = scene_rows(s.name, s.terrain.extent_m, s.summaries, s.finals, s.diffs, thesis if index == 0 else {})
        rows, flight_rows, sigmas = rows + r, flight_rows + f, sigmas | sg
        facts.append(scene_facts(s.name, s.terrain, s.files.terrain, s.summaries["square_wave"], s.files.survey))
        verdicts.append({"scene": s.name, "text": planner_verdict({p: q["per_seed"] for p, q in s.summaries.items()})})
    return {
        "scenes": facts,
        "rows": rows,
        "flight_rows": flight_rows,
        "verdicts": verdicts,
        "note": calibration_note(sigmas),
    }


# ------------------------------------------------------------------------- over random halls ----
def z_scores(flights: Sequence[Mapping[str, Any]], planner: str, pre: str) -> FloatArray:
    """z = (mu^V - V) / sigma^V of every flight of ``planner`` with the estimator ``pre``, in order."""
    return np.array(
        [
            (f[f"{pre}volume_m3"] - f["true_volume_m3"]) / f[f"{pre}sigma_v_m3"]
            for f in flights
            if f["planner"] == planner
        ]
    )


def calibration_z(flights: Sequence[Mapping[str, Any]], planners: Sequence[str]) -> dict[str, dict[str, FloatArray]]:
    """estimator -> planner -> :func:`z_scores` (the calibration figure's points)."""
    return {est: {p: z_scores(flights, p, pre) for p in planners} for est, pre in ESTIMATORS.items()}


def calibration_rows(flights: list[dict[str, Any]], planners: list[str]) -> list[dict[str, Any]]:
    """Per planner and estimator: the error, sigma^V / mu^V, |z| and the +-2 sigma coverage over the halls."""
    rows = []
    for p in planners:
        fs = [f for f in flights if f["planner"] == p]
        for est, pre in ESTIMATORS.items():
            err = np.array([f[f"{pre}rel_error_pct"] for f in fs])
            z = z_scores(fs, p, pre)
            rows.append(
                {
                    "planner": p.replace("_", " "),
                    "estimator": est,
                    "halls": len(fs),
                    "abs_rel_error_pct": fmt(float(np.abs(err).mean()), 2),
                    "rel_error_pct": f"{err.mean():+.2f} ± {err.std():.2f}",
                    "sigma_over_mu_pct": fmt(float(np.mean([f[f"{pre}sigma_over_mu_pct"] for f in fs])), 3),
                    "mean_abs_z": fmt(float(np.abs(z).mean()), 2),
                    "sd_z": fmt(float(z.std()), 2),
                    "coverage_2sigma": f"{int(np.sum(np.abs(z) <= 2))}/{len(fs)}",
                }
            )
    return rows


def calibration_verdict(rows: list[dict[str, Any]]) -> str:
    """The test of the calibrated sigma^V per planner, from :func:`calibration_rows`' numbers: mean |z| in
    0.5–1.3, ±2 sigma^V coverage >= 90 % and |error| no worse than the thesis estimator's."""
    ok, miss = [], []
    by = {(r["planner"], r["estimator"]): r for r in rows}
    for p in dict.fromkeys(r["planner"] for r in rows):
        c, t = by[(p, "calibrated")], by[(p, "thesis")]
        k, n = map(int, c["coverage_2sigma"].split("/"))
        good = (
            0.5 <= float(c["mean_abs_z"]) <= 1.3
            and k >= 0.9 * n
            and float(c["abs_rel_error_pct"]) <= float(t["abs_rel_error_pct"])
        )
        (ok if good else miss).append(p)
    return (
        f"**Calibrated as asked** (mean |z| in 0.5–1.3, ±2σ^V coverage ≥ 90 %, |error| no worse than the thesis "
        f"estimator's) over the random halls for: {', '.join(ok) if ok else 'none'}"
        + (f"; not for: {', '.join(miss)}." if miss else ".")
    )


def calibration_table(flights: list[dict[str, Any]], planners: list[str]) -> dict[str, Any]:
    """``volume_calibration.md``'s content over the random halls (``flights``: every planner of ``planners``
    once over each hall, in hall order, :func:`ddtp.drone.campaign.fly_halls`): ``rows``
    (:func:`calibration_rows`), every flight's true ``volumes`` (m^3), the ``verdict``
    (:func:`calibration_verdict`) and the ``planner_verdict`` (:func:`planner_verdict`, paired by hall)."""
    rows = calibration_rows(flights, planners)
    by_planner = {p: [f for f in flights if f["planner"] == p] for p in planners}  # in hall order: paired
    return {
        "rows": rows,
        "volumes": [f["true_volume_m3"] for f in flights],
        "verdict": calibration_verdict(rows),
        "planner_verdict": planner_verdict(by_planner, paired=True),
    }
