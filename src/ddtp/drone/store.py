"""The files Chapter 4's stages pass on, one folder per scene (``<drone_dir>/<scene>/``): ``terrain.npz``
(the height grid, its true volume (4.1) and sigma_t), ``survey.npz`` (the independent survey),
``free_space.npz`` (C_free (4.7): the lattice, q_pos, Sigma^chi (4.6), the features) and
``flight_<planner>.npz`` (per seed: waypoints, path, mu^V and sigma^V per step; the first seed's GP maps
at the snapshot steps; the flights' summary as JSON).  The arrays each file holds, and the objects of
:mod:`ddtp.drone` rebuilt from them, so a figure or a table can be redrawn from the files alone."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ddtp.drone.localisation import FlightBox
from ddtp.drone.planning import FreeSpace
from ddtp.drone.terrain import Terrain
from ddtp.io import read_npz

if TYPE_CHECKING:
    from ddtp.drone.mission import MissionResult

FloatArray = NDArray[np.float64]

TERRAIN_FILE = "terrain.npz"
SURVEY_FILE = "survey.npz"
FREE_FILE = "free_space.npz"
PLANNERS = ("square_wave", "greedy", "receding_horizon")  # the planners every scene is flown with


def flight_file(planner: str) -> str:
    """One planner's flights over a scene: ``flight_<planner>.npz``."""
    return f"flight_{planner}.npz"


def scene_dir(drone_dir: str, scene: str) -> str:
    """The folder of one scene's files (the scene's name: conf/drone/scene/<scene>.yaml)."""
    return f"{drone_dir}/{scene}"


def metrics_stem(stage: str, scene: str, planner: str | None = None) -> str:
    """``<stage>_<scene>[_<planner>]``: a scene's (and planner's) metrics file without its ``.json``."""
    return f"{stage}_{scene}" + (f"_{planner}" if planner else "")


def metrics_name(stage: str, scene: str, planner: str | None = None) -> str:
    """``<stage>_<scene>[_<planner>].json`` in the metrics folder."""
    return metrics_stem(stage, scene, planner) + ".json"


def load_npz(path: Path, stage: str) -> dict[str, np.ndarray]:
    """The arrays of one of these files; a missing file names the stage that writes it."""
    return read_npz(path, f"missing (run the {stage} stage first)")


@dataclass(frozen=True)
class SceneFiles:
    """One scene's files as its stages wrote them, as arrays: ``terrain.npz``, ``survey.npz``,
    ``free_space.npz`` and each planner's ``flight_<planner>.npz`` (planner -> its arrays)."""

    name: str
    terrain: dict[str, np.ndarray]
    survey: dict[str, np.ndarray]
    free: dict[str, np.ndarray]
    flights: dict[str, dict[str, np.ndarray]]


def load_scene(folder: Path, scene: str, planners: Sequence[str] = PLANNERS) -> SceneFiles:
    """Every file of the scene ``scene`` in ``folder`` (its :func:`scene_dir`), with the flights of
    ``planners``; a missing file names the stage that writes it (``<stage>@<scene>``, as ``dvc.yaml`` does)."""
    terrain = load_npz(folder / TERRAIN_FILE, f"drone_terrain@{scene}")
    flights = {p: load_npz(folder / flight_file(p), f"drone_flight@{scene}-{p}") for p in planners}
    free = load_npz(folder / FREE_FILE, f"drone_localisation@{scene}")
    survey = load_npz(folder / SURVEY_FILE, f"drone_terrain@{scene}")
    return SceneFiles(scene, terrain, survey, free, flights)


def terrain_arrays(terrain: Terrain, volume_m3: float, sigma_t: float) -> dict[str, Any]:
    """What ``terrain.npz`` holds: the grid and its placement, its true volume V (4.1) and sigma_t."""
    return {
        "heights_m": terrain.heights_m,
        "dx_m": terrain.dx_m,
        "dy_m": terrain.dy_m,
        "x0_m": terrain.x0_m,
        "y0_m": terrain.y0_m,
        "volume_m3": volume_m3,
        "sigma_t": sigma_t,
    }


def terrain_from(arrays: dict[str, np.ndarray]) -> Terrain:
    """The :class:`~ddtp.drone.terrain.Terrain` of ``terrain.npz``'s arrays."""
    return Terrain(
        arrays["heights_m"], float(arrays["dx_m"]), float(arrays["dy_m"]), float(arrays["x0_m"]), float(arrays["y0_m"])
    )


def free_arrays(free: FreeSpace, features_g: FloatArray) -> dict[str, Any]:
    """What ``free_space.npz`` holds: C_free's lattice, q_pos, Sigma^chi, tau, no-fly rectangles (n, 4),
    altitude and yaw, and the features (N, 3) they were computed from (the box is the config's)."""
    return {
        "xs": free.xs,
        "ys": free.ys,
        "q": free.q,
        "sigma": free.sigma,
        "tau": free.tau,
        "no_fly": np.asarray(free.no_fly, dtype=float).reshape(-1, 4),
        "z": free.z,
        "yaw": free.yaw,
        "features": features_g,
    }


def free_from(arrays: dict[str, np.ndarray], box: FlightBox) -> FreeSpace:
    """The :class:`~ddtp.drone.planning.FreeSpace` of ``free_space.npz``'s arrays inside the flight ``box``."""
    return FreeSpace(
        arrays["xs"],
        arrays["ys"],
        arrays["q"],
        arrays["sigma"],
        float(arrays["tau"]),
        box,
        [tuple(r) for r in arrays["no_fly"].reshape(-1, 4)],
        float(arrays["z"]),
        float(arrays["yaw"]),
    )


def summary(arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """A flight file's summary over its seeds (what ``drone_flight`` also writes as its metrics)."""
    return json.loads(str(arrays["summary_json"]))


def snapshots(flight: dict[str, np.ndarray]) -> dict[int, dict[str, np.ndarray]]:
    """A flight file's GP maps (first seed): step -> {"mean": heights (ny, nx) m, "sd": their sigma m}."""
    return {
        int(k.split("/")[0][8:]): {"mean": flight[k], "sd": flight[k.replace("/mean", "/sd")]}
        for k in flight
        if k.startswith("snapshot") and k.endswith("/mean")
    }


def final_map(flight: dict[str, np.ndarray]) -> np.ndarray | None:
    """A flight file's last GP mean map (first seed), heights (ny, nx) m; None where it kept none."""
    snaps = snapshots(flight)
    return snaps[max(snaps)]["mean"] if snaps else None


def flight_arrays(
    seeds: Sequence[int], results: Sequence[MissionResult], summary: dict[str, Any]
) -> dict[str, np.ndarray]:
    """What ``flight_<planner>.npz`` holds: per seed (``seed<s>/``) the waypoints (steps + 1, 2), the true
    path (n, 2), mu^V and sigma^V (steps + 1,) m^3 and the returns fused after every step; the GP maps kept
    (``snapshot<k>/mean``, ``/sd``, (ny, nx) m); ``summary`` as JSON (``summary_json``)."""
    arrays: dict[str, np.ndarray] = {}
    for seed, r in zip(seeds, results):
        for key in ("waypoints", "path_xy", "volume_m3", "volume_sd_m3", "samples"):
            arrays[f"seed{seed}/{key}"] = getattr(r, key)
        for step, maps in r.snapshots.items():
            arrays[f"snapshot{step}/mean"], arrays[f"snapshot{step}/sd"] = maps["mean"], maps["sd"]
    arrays["summary_json"] = np.array(json.dumps(summary))
    return arrays
