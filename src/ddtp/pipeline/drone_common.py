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
