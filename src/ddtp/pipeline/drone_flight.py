"""Stage ``drone_flight``: the volume-estimation flights of Sec. 4.6 with one planner
(``drone.planner``: ``square_wave``, ``greedy`` (4.16) or ``receding_horizon``), once per seed
(:func:`ddtp.drone.campaign.flight_tasks`, side by side over `workers` processes).

Every planner flies the same budget: ``drone.budget.steps`` steps of length R = (square wave's
length) / steps from ``drone.start_xy``, at the altitude and yaw of ``drone.localisation``.  A seed
draws the vision, IMU and LiDAR noise.  Each flight's returns give two estimates: the thesis's
(4.13)-(4.15) and the calibrated one of :mod:`ddtp.drone.volume`.  Each flight is an MLflow child run
with the volume estimate and its sigma logged per step.  Writes ``<drone_dir>/<scene>/flight_<planner>.npz``
(per seed: waypoints, path, volume and sigma per step; the first seed's GP maps at the snapshot steps) and
``<metrics_dir>/drone_flight_<scene>_<planner>.json``.
"""

from __future__ import annotations

import time
from typing import Any

from ddtp.cli import StageContext, config_keys
from ddtp.config.schema import Config
from ddtp.drone.campaign import flight_tasks, flights_summary, seed_record
from ddtp.drone.store import (
    FREE_FILE,
    TERRAIN_FILE,
    flight_arrays,
    flight_file,
    free_from,
    load_npz,
    metrics_name,
    scene_dir,
    terrain_from,
)
from ddtp.io import write_json, write_npz
from ddtp.parallel import call, process_map
from ddtp.tracking import stage_run

CHILD_METRICS = ("rel_error_pct", "sigma_over_mu_pct", "cal_rel_error_pct", "cal_sigma_over_mu_pct")
P = "drone.planners"
KEYS = {  # the library's arguments -> the config keys they come from
    "planner": "drone.planner",
    "rect": f"{P}.square_wave.rect",
    "legs": f"{P}.square_wave.legs",
    "steps": "drone.budget.steps",
    "seeds": "drone.seeds",
    "start_xy": "drone.start_xy",
    "free": "drone.localisation.altitude_m",
    "horizon": f"{P}.receding_horizon.horizon",
    "beam": f"{P}.receding_horizon.beam",
}


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc, name = cfg.drone, cfg.drone.planner
    sdir = scene_dir(cfg.paths.drone_dir, dc.scene)
    tz = load_npz(ctx.inp(sdir) / TERRAIN_FILE, "drone_terrain")
    fz = load_npz(ctx.inp(sdir) / FREE_FILE, "drone_localisation")
    v_true = float(tz["volume_m3"])
    with config_keys(**KEYS):  # a bad budget, start or planner config fails before any flight
        tasks = flight_tasks(
            dc, terrain_from(tz), free_from(fz, dc.localisation.box), float(tz["sigma_t"]), fz["features"]
        )
    t0 = time.perf_counter()
    results = process_map(call, tasks, cfg.workers)  # the seeds side by side (0 workers: one per core)
    wall = time.perf_counter() - t0
    per_seed = [seed_record(s, r, v_true) for s, r in zip(dc.seeds, results)]
    with stage_run(cfg, ctx, {"scene": dc.scene, "planner": name}) as log:
        for rec, r in zip(per_seed, results):
            seed = rec["seed"]
            with log.child(
                f"{dc.scene}/{name}/seed{seed}", {"scene": dc.scene, "planner": name, "seed": seed}
            ) as child:
                for k, (vk, sk) in enumerate(zip(r.volume_m3, r.volume_sd_m3)):
                    child.metrics({"volume_m3": float(vk), "sigma_v_m3": float(sk)}, step=k)
                child.metrics({k: float(rec[k]) for k in CHILD_METRICS})
            print(
                f"{dc.scene} {name} seed {seed}: V = {rec['volume_m3']:.2f} m^3 (true {v_true:.2f}), error {rec['rel_error_pct']:+.2f} %, "
                f"sigma/mu {rec['sigma_over_mu_pct']:.3f} % (with covariances {rec['sigma_full_over_mu_pct']:.3f} %); "
                f"calibrated: error {rec['cal_rel_error_pct']:+.2f} %, sigma/mu {rec['cal_sigma_over_mu_pct']:.3f} %, "
                f"{rec['samples']} returns, {r.flight_s:.0f} s flown, {r.timings_s['wall']:.1f} s wall"
            )
        metrics = flights_summary(dc, per_seed, v_true, wall)
        write_npz(ctx.out(sdir) / flight_file(name), **flight_arrays(dc.seeds, results, metrics))
        mpath = ctx.out(cfg.paths.metrics_dir) / metrics_name("drone_flight", dc.scene, name)
        write_json(mpath, metrics)
        log.metrics({k: v for k, v in metrics.items() if k.endswith(("_mean", "coverage_2sigma"))})
        log.artifact(mpath)
    return metrics
