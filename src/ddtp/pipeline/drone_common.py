"""Chapter 4's shared pieces: the objects of ``ddtp.drone`` built from ``cfg.drone``, and the files
the drone stages pass on, one folder per scene (``<drone_dir>/<scene>/``: ``terrain.npz``, ``survey.npz``,
``free_space.npz``, ``flight_<planner>.npz``)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ddtp.cli import config_group
from ddtp.config.schema import DroneConfig
from ddtp.drone import Terrain, cone, from_dem, from_file
from ddtp.drone.mission import compare
from ddtp.drone.planning import FreeSpace
from ddtp.errors import ConfigError
from ddtp.io import read_npz

TERRAIN_FILE = "terrain.npz"
SURVEY_FILE = "survey.npz"
FREE_FILE = "free_space.npz"
PLANNERS = ("square_wave", "greedy", "receding_horizon")


def flight_file(planner: str) -> str:
    return f"flight_{planner}.npz"


def scene_dir(drone_dir: str, scene: str) -> str:
    """The folder of one scene's files (``drone.scene``, conf/drone/scene/<scene>.yaml)."""
    return f"{drone_dir}/{scene}"


def metrics_name(stage: str, scene: str, planner: str | None = None) -> str:
    """``<stage>_<scene>[_<planner>].json`` in the metrics folder."""
    return f"{stage}_{scene}" + (f"_{planner}" if planner else "") + ".json"


def load_npz(path: Path, stage: str) -> dict[str, np.ndarray]:
    return read_npz(path, f"missing (run the {stage} stage first)")


def build_terrain(dc: DroneConfig, root: Path) -> tuple[Terrain, float | None]:
    """The hall's terrain and, for the cone, its exact volume."""
    tc = dc.terrain
    if tc.source == "dem":
        t = from_dem(scale=tc.scale)
        return replace(t, heights_m=t.heights_m * tc.vertical_scale), None
    if tc.source == "sand":
        with config_group("drone.terrain.sand"):
            return tc.sand.terrain(), None
    if tc.source == "file":
        if not tc.file:
            raise ConfigError("drone.terrain.file", "source 'file' needs a height grid file")
        p = Path(tc.file)
        t = from_file(p if p.is_absolute() else root / p, tc.file_spacing_m)
        return replace(t, heights_m=t.heights_m * tc.vertical_scale), None
    t, exact = cone(tc.cone.radius_m, tc.cone.repose_deg, tc.cone.spacing_m, tc.cone.margin_m)
    return Terrain(t.heights_m, t.dx_m, t.dy_m, 0.0, 0.0), exact  # the hall's corner at the origin, like the DEM's


def terrain_from(arrays: dict[str, np.ndarray]) -> Terrain:
    return Terrain(
        arrays["heights_m"], float(arrays["dx_m"]), float(arrays["dy_m"]), float(arrays["x0_m"]), float(arrays["y0_m"])
    )


def features(dc: DroneConfig) -> np.ndarray:
    """Feature positions (N, 3) on the wall x = wall_x_m, panel by panel."""
    pts = []
    for p in dc.features.panels:
        yy, zz = np.meshgrid(np.linspace(p.y[0], p.y[1], p.ny), np.linspace(p.z[0], p.z[1], p.nz))
        pts.append(np.column_stack([np.full(yy.size, dc.features.wall_x_m), yy.ravel(), zz.ravel()]))
    if not pts:
        raise ConfigError("drone.features.panels", "no feature panel: the drone could not localise anywhere")
    return np.concatenate(pts)


def free_from(arrays: dict[str, np.ndarray], dc: DroneConfig) -> FreeSpace:
    return FreeSpace(
        arrays["xs"],
        arrays["ys"],
        arrays["q"],
        arrays["sigma"],
        float(arrays["tau"]),
        dc.localisation.box,
        [tuple(r) for r in arrays["no_fly"].reshape(-1, 4)],
        float(arrays["z"]),
        float(arrays["yaw"]),
    )


def summary(arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    return json.loads(str(arrays["summary_json"]))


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
