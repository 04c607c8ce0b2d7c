"""The ablation of our two-stage problem: each departure from the thesis's (2.8) and (2.10) switched back
alone, scored against ours on the shapes both solved, and the verdict whether the default should follow
the thesis.

A variant is a partial settings tree merged over ours (``{"stage1": {"smoothness_weight": 1.0}}``).
A case whose stage 1 did not converge has no answer: it gets no stage 2 and no twin run, and a
variant's means compare it with ours only on the shapes both solved.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from omegaconf import OmegaConf

from ddtp.config.schema import PlantConfig
from ddtp.errors import ArgumentError
from ddtp.geometry.contour import Contour, deviation_norms
from ddtp.model.ann import AxisANN
from ddtp.optim.two_stage import TwoStageResult, optimise_many
from ddtp.plant import StageTwin
from ddtp.sysid import LTIModel

OURS = "ours"


def variant_settings(ours: Any, variants: Mapping[str, Any], max_iterations: int) -> dict[str, Any]:
    """name -> the settings of each variant: ``ours`` first, then each of ``variants`` merged over them
    with stage 1's IPOPT budget ``max_iterations`` (a variant may set its own).

    Raises :class:`ArgumentError` ``variants.<name>`` for a variant named ``ours`` or one whose keys or
    types the settings lack."""
    out = {OURS: ours}
    budget = {"stage1": {"max_iterations": max_iterations}}
    for name, change in variants.items():
        if name == OURS:
            raise ArgumentError(f"variants.{name}", f"'{OURS}' names our own settings")
        try:
            out[name] = OmegaConf.merge(ours, budget, change)
        except Exception as exc:  # omegaconf's validation errors: a key or a type the settings lack
            raise ArgumentError(f"variants.{name}", str(exc).splitlines()[0]) from exc
    return out


def settings_text(change: Any, prefix: str = "optim.") -> str:
    """A variant's settings as ``key = value`` pairs (``optim.stage1.smoothness_weight = 1.0``)."""
    change = OmegaConf.to_container(change) if OmegaConf.is_config(change) else change
    if not isinstance(change, dict):
        return f"`{prefix[:-1]} = {change}`"
    return ", ".join(settings_text(v, f"{prefix}{k}.") for k, v in change.items())


def case_rows(
    keys: Sequence[tuple[str, float, str]],
    results: Sequence[TwoStageResult],
    contours: Mapping[str, Contour],
    run: Callable[[list[NDArray[np.float64]]], Sequence[NDArray[np.float64]]],
) -> list[dict[str, Any]]:
    """One row per case (variant, a_max, shape) of ``keys`` with its two-stage result: T, twin L2 (2.11b)
    in µm (NaN where stage 1 did not converge), solve time, the solvers' statuses, and how it scores
    against ours on the same a_max and shape: ``scored`` (both converged) and ``T_over_ours``.

    ``run(inputs)`` runs one variant's solved inputs, in the order of ``keys`` (on the twin, a noise
    stream of its own per variant, so that the variants differ only in their settings)."""
    rows = []
    for v in dict.fromkeys(k[0] for k in keys):
        mine = [(k, r) for k, r in zip(keys, results) if k[0] == v]
        solved = [(k, r) for k, r in mine if r.stage1.success]
        outs = dict(zip((k for k, _ in solved), run([r.r_m for _, r in solved])))
        for key, res in mine:
            _, a, s = key
            rows.append(
                {
                    "variant": v,
                    "a_max_m_s2": a,
                    "shape": s,
                    "T_s": res.duration_s,
                    "twin_L2_um": deviation_norms(contours[s], outs[key]).as_um()["L2_um"] if key in outs else np.nan,
                    "solve_s": res.wall_s,
                    "stage1_status": str(res.stage1.status),
                    "stage2_status": str(res.stage2.status) if res.stage2 else "",
                    "converged": res.stage1.success,
                }
            )
    ours = {(r["a_max_m_s2"], r["shape"]): r for r in rows if r["variant"] == OURS}
    for r in rows:  # compared where both have an answer
        mine_ = ours[(r["a_max_m_s2"], r["shape"])]
        r["scored"] = r["converged"] and mine_["converged"]
        r["T_over_ours"] = r["T_s"] / mine_["T_s"] if r["scored"] else np.nan
    return rows


def run_cases(
    contours: Mapping[str, Contour],
    variants: Mapping[str, Any],
    a_max: Sequence[float],
    lti: LTIModel,
    models: tuple[AxisANN, AxisANN],
    plant: PlantConfig,
    seed: int,
    workers: int = 0,
) -> list[dict[str, Any]]:
    """Every case (variant, a_max, shape), in that order, solved stage 1 -> stage 2
    (:func:`ddtp.optim.two_stage.optimise_many`, ``workers`` 0: one per core) with ``variants[v]`` at
    that a_max (m/s²) and the ANN pair ``models``, and run on the twin of ``plant``: the rows of
    :func:`case_rows`.  A case whose stage 1 did not converge is not refined (its last iterate, often
    many times too long, is no answer) and not run; each variant's runs draw one noise stream of their
    own, seeded with ``seed``, so that the rows differ only in the settings a variant changes."""
    keys = [(v, float(a), s) for v in variants for a in a_max for s in contours]
    jobs = [(contours[s], OmegaConf.merge(variants[v], {"a_max_m_s2": a})) for v, a, s in keys]
    results = optimise_many(jobs, lti, models, plant, workers, refine_failed=False)
    twin = StageTwin(plant)
    return case_rows(keys, results, contours, lambda inputs: twin.run(inputs, np.random.default_rng(seed)))


def _mean(values: list[float]) -> float:
    """The mean, NaN for none (written as a dash in the table)."""
    return float(np.mean(values)) if values else float("nan")


def summarise(
    rows: Sequence[Mapping[str, Any]], variants: Sequence[str], a_max: Sequence[float]
) -> list[dict[str, Any]]:
    """Per variant and a_max (in that order) the ablation table's row: how many stage 1 solves converged
    (``"k/n"``), and over the scored shapes the mean T relative to ours, the mean twin L2 and ours on
    the same shapes (µm), and the mean solve time over every case (s)."""
    ours = {(r["a_max_m_s2"], r["shape"]): r for r in rows if r["variant"] == OURS}
    summary = []
    for v in variants:
        for a in map(float, a_max):
            sel = [r for r in rows if r["variant"] == v and r["a_max_m_s2"] == a]
            done = [r for r in sel if r["scored"]]
            summary.append(
                {
                    "variant": v,
                    "a_max": a,
                    "stage 1 converged": f"{sum(r['converged'] for r in sel)}/{len(sel)}",
                    "T / ours": _mean([r["T_over_ours"] for r in done]),
                    "twin L2 µm": _mean([r["twin_L2_um"] for r in done]),
                    "ours on those shapes µm": _mean([ours[(a, r["shape"])]["twin_L2_um"] for r in done]),
                    "solve s": float(np.mean([r["solve_s"] for r in sel])),
                }
            )
    return summary


def summary_metrics(summary: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """The run's metrics: each row of :func:`summarise` with an answer as ``<variant>/a_max_<a>/L2_um``,
    its mean twin L2 (µm)."""
    return {
        f"{r['variant']}/a_max_{r['a_max']:g}/L2_um": r["twin L2 µm"] for r in summary if not np.isnan(r["twin L2 µm"])
    }


def verdict(summary: Sequence[Mapping[str, Any]]) -> list[str]:
    """One line per variant (after a blank first line): whether, at every a_max, switching it back gave a
    lower mean twin L2 than ours on the same shapes at a mean T no longer than ours, with every stage 1
    converged (then our default should follow the thesis)."""
    lines = [""]
    for v in dict.fromkeys(r["variant"] for r in summary if r["variant"] != OURS):
        sel = [r for r in summary if r["variant"] == v]
        solved = [r for r in sel if not np.isnan(r["twin L2 µm"])]
        all_converged = all(r["stage 1 converged"].split("/")[0] == r["stage 1 converged"].split("/")[1] for r in sel)
        better = all_converged and all(
            r["twin L2 µm"] < r["ours on those shapes µm"] and r["T / ours"] <= 1.0 for r in sel
        )
        l2 = ", ".join(f"{r['ours on those shapes µm']:.1f} → {r['twin L2 µm']:.1f} µm" for r in solved)
        t = ", ".join(f"{100 * (r['T / ours'] - 1):+.1f} %" for r in solved)
        a_max = ", ".join(f"{r['a_max']:g}" for r in solved)
        conv = ", ".join(f"{r['stage 1 converged']} at a_max {r['a_max']:g}" for r in sel)
        head = f"- `{v}`: " + (f"mean twin L2 {l2}, T {t} (a_max {a_max}); " if solved else "")
        lines.append(
            head
            + f"stage 1 converged {conv}: "
            + ("**the thesis's form is better here: the default should follow it**." if better else "ours stays.")
        )
    return lines
