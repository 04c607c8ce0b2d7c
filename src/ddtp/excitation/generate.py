"""The generation-1 excitation set: random motion plus regular shapes at constant speeds."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from tqdm.auto import tqdm

from ddtp.config.schema import ExcitationConfig, PlantConfig
from ddtp.errors import ConfigError
from ddtp.excitation.random_motion import random_motions
from ddtp.excitation.regular import feasible_speed, traversal
from ddtp.experiments.dataset import Trajectory, TrajectorySet
from ddtp.geometry.contour import Contour
from ddtp.plant.twin import settle_padding


def generate_excitation(
    cfg: ExcitationConfig,
    plant: PlantConfig,
    shapes: Sequence[Contour],
    generation: int = 1,
    progress: bool = False,
) -> TrajectorySet:
    """Random trajectories and constant-speed traversals of ``shapes``.

    Parameters
    ----------
    cfg
        Excitation settings (``conf/excitation``, sizes from the profile).
    plant
        The machine: workspace, input rate and limits the inputs must respect.
    shapes
        Regular training geometries, already placed in the workspace.

    Returns
    -------
    TrajectorySet
        Inputs only (no outputs yet), each followed by a hold of ``cfg.hold_s``.
    """
    rate = float(plant.input_rate_hz)
    w = plant.workspace
    rm = cfg.random
    box = (w.x_min_m + rm.margin_m, w.x_max_m - rm.margin_m, w.y_min_m + rm.margin_m, w.y_max_m - rm.margin_m)
    if box[0] >= box[1] or box[2] >= box[3]:
        raise ConfigError("excitation.random.margin_m", f"leaves no room in the workspace ({rm.margin_m} m)")
    if rm.a_max_m_s2[1] > plant.limits.a_abs_max_m_s2:
        raise ConfigError(
            "excitation.random.a_max_m_s2",
            f"upper end {rm.a_max_m_s2[1]} exceeds the machine's absolute limit {plant.limits.a_abs_max_m_s2} m/s^2",
        )
    if cfg.regular.a_cap_m_s2 > plant.limits.a_abs_max_m_s2:
        raise ConfigError(
            "excitation.regular.a_cap_m_s2",
            f"{cfg.regular.a_cap_m_s2} exceeds the machine's absolute limit {plant.limits.a_abs_max_m_s2} m/s^2",
        )
    ss = np.random.SeedSequence(cfg.seed)
    seeds = ss.generate_state(rm.count + len(shapes) * cfg.regular.speeds_per_shape + 1, dtype=np.uint32)
    out: list[Trajectory] = []
    k = 0
    workspace = (w.x_min_m, w.x_max_m, w.y_min_m, w.y_max_m)
    motions, lims, used = random_motions(
        [int(x) for x in seeds[: rm.count]],
        tuple(rm.duration_s),
        tuple(rm.v_max_m_s),
        tuple(rm.a_max_m_s2),  # type: ignore[arg-type]
        tuple(rm.j_max_m_s3),
        tuple(rm.retarget_s),
        box,
        rate,
        accept_box=workspace,  # type: ignore[arg-type]
    )
    for r, lim, seed in zip(motions, lims, used):
        meta = dict(
            source="random",
            shape="random",
            speed_m_s=float("nan"),
            a_max_m_s2=lim.a_max,
            generation=generation,
            seed=seed,
            rate_hz=rate,
        )
        out.append(Trajectory(settle_padding(r, cfg.hold_s, rate), meta))
        k += 1
    reg = cfg.regular
    lo, hi = reg.speed_m_s
    for shape in tqdm(shapes, desc="regular shapes", disable=not progress, leave=False):
        for _ in range(reg.speeds_per_shape):
            rng = np.random.default_rng(int(seeds[k]))
            wanted = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
            laps = reg.laps if shape.closed else 1
            wanted = max(wanted, shape.length * laps / reg.max_duration_s)
            v = feasible_speed(shape, wanted, reg.a_cap_m_s2, rate, reg.laps)
            r = traversal(shape, v, reg.laps, rate)
            meta = dict(
                source="regular",
                shape=shape.name,
                speed_m_s=v,
                a_max_m_s2=float("nan"),
                generation=generation,
                seed=int(seeds[k]),
                rate_hz=rate,
            )
            out.append(Trajectory(settle_padding(r, cfg.hold_s, rate), meta))
            k += 1
    return TrajectorySet(out)


def excitation_summary(inputs: TrajectorySet, rate_hz: float) -> dict[str, float]:
    """Counts and durations (seconds at ``rate_hz``) of an input set: all of it, and its random and
    regular parts (``meta['source']``)."""
    random = [t for t in inputs if t.meta["source"] == "random"]
    return {
        "trajectories": len(inputs),
        "random": len(random),
        "regular": len(inputs) - len(random),
        "duration_s": inputs.total_samples / rate_hz,
        "random_duration_s": sum(len(t.r) for t in random) / rate_hz,
    }
