"""Stage ``drone_flight``: the volume-estimation flights of Sec. 4.6 with one planner (``drone.planner``:
``square_wave``, ``greedy`` (4.16) or ``receding_horizon``) over one scene, once per seed of ``drone.seeds``
(:func:`ddtp.drone.campaign.fly_seeds`: every planner on the budget ``drone.budget``; both estimators, the
thesis's (4.13)-(4.15) and the calibrated one of :mod:`ddtp.drone.volume`).

Reads ``<drone_dir>/<scene>/terrain.npz`` and ``free_space.npz``; writes ``flight_<planner>.npz`` beside them
(:func:`ddtp.drone.store.flight_arrays`) and ``<metrics_dir>/drone_flight_<scene>_<planner>.json``.  Each
flight is an MLflow child run with the volume estimate and its sigma logged per step.
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext, config_keys
from ddtp.config.schema import Config
from ddtp.drone import store
from ddtp.drone.campaign import SETTINGS_PATHS, fly_seeds
from ddtp.io import write_json, write_npz
from ddtp.tracking import stage_run

CHILD_METRICS = ("rel_error_pct", "sigma_over_mu_pct", "cal_rel_error_pct", "cal_sigma_over_mu_pct")
KEYS = {argument: f"drone.{path}" for argument, path in SETTINGS_PATHS.items()}  # the library's arguments' keys


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc, name = cfg.drone, cfg.drone.planner
    sdir = store.scene_dir(cfg.paths.drone_dir, dc.scene)
    tz = store.load_npz(ctx.inp(sdir) / store.TERRAIN_FILE, "drone_terrain")
    fz = store.load_npz(ctx.inp(sdir) / store.FREE_FILE, "drone_localisation")
    terrain, free, v_true = store.terrain_from(tz), store.free_from(fz, dc.localisation.box), float(tz["volume_m3"])
    with config_keys(**KEYS):  # a bad budget, start or planner config fails before any flight
        results, metrics = fly_seeds(dc, terrain, free, float(tz["sigma_t"]), fz["features"], v_true, cfg.workers)
    tags = {"scene": dc.scene, "planner": name}
    with stage_run(cfg, ctx, tags) as log:
        for rec, r in zip(metrics["per_seed"], results):
            with log.child(f"{dc.scene}/{name}/seed{rec['seed']}", {**tags, "seed": rec["seed"]}) as child:
                for k, (vk, sk) in enumerate(zip(r.volume_m3, r.volume_sd_m3)):
                    child.metrics({"volume_m3": float(vk), "sigma_v_m3": float(sk)}, step=k)
                child.metrics({k: float(rec[k]) for k in CHILD_METRICS})
        out = ctx.out(sdir) / store.flight_file(name)
        write_npz(out, **store.flight_arrays(dc.seeds, results, metrics))
        mpath = ctx.out(cfg.paths.metrics_dir) / store.metrics_name("drone_flight", dc.scene, name)
        write_json(mpath, metrics)
        log.metrics({k: v for k, v in metrics.items() if k.endswith(("_mean", "coverage_2sigma"))})
        log.artifact(mpath)
    print(f"wrote {out}: error {metrics['rel_error_pct_mean']:+.2f} % over {len(results)} seeds")
    return metrics
