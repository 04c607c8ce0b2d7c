"""An OB-ILC campaign's results as a file: per run its rms per seed and trial, a summary over the
seeds, the first seed's first and last input and output.

A campaign runs a *plan* of (gradient model, initialisation, step-size rate c) once per seed of the
process noise (:mod:`ddtp.ilc.seeds`); :func:`summarise_campaign` turns its trial runs
(:class:`ddtp.ilc.campaign.TrialRun`, seed-major) into the summary and the arrays that
:func:`write_campaign` stores in one ``.npz`` and :func:`read_campaign` (:func:`read_campaigns`) reads
back (what the figures and the campaigns' table are drawn from, :mod:`ddtp.ilc.findings`);
:func:`seed_runs` and :func:`campaign_metrics` are what a campaign's run logs.  Importing this module needs
neither OSQP nor torch.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from ddtp.ilc.seeds import combined_status, sample_sd, summarise
from ddtp.io import read_npz, write_npz
from ddtp.names import ilc_run_label

FloatArray = NDArray[np.float64]
SUMMARY_KEY = "summary_json"  # the summary, as JSON text, beside the arrays in one .npz


class _Record(Protocol):
    jacobian_s: float
    qp_s: float
    qp_iterations: int
    message: str


class _Named(Protocol):
    name: str


class _Trials(Protocol):
    rms_um: list[float]
    records: Sequence[_Record]
    first: tuple[FloatArray, FloatArray] | None
    last: tuple[FloatArray, FloatArray] | None
    status: str
    message: str
    wall_s: float

    @property
    def reduction(self) -> float: ...


T = TypeVar("T", bound=_Trials)


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def summarise_run(
    gradient: str, init: str, c: float, seeds: Sequence[int], trials: Sequence[_Trials]
) -> dict[str, Any]:
    """One run of a plan over its seeds (``trials[k]``: seed ``seeds[k]``'s run).

    The rms per trial as mean and sd over the seeds (:func:`ddtp.ilc.seeds.summarise`: a seed that
    stopped early counts with its last trial), before and after, their ratio (``reduction``, of the
    means), one status for the seeds (:func:`ddtp.ilc.seeds.combined_status`), the median wall time
    per seed and the medians over every SQP step of every seed of the Jacobian and QP times [s] and
    the QP's iterations, the QP solves OSQP called inaccurate, and each seed's own curve, status,
    message and wall time (``per_seed``).  ``gradient``: the model's name (``LM``)."""
    per_seed = [
        {"seed": s, "rms_um": res.rms_um, "status": res.status, "message": res.message, "wall_s": res.wall_s}
        for s, res in zip(seeds, trials)
    ]
    recs = [r for res in trials for r in res.records]
    over = summarise([res.rms_um for res in trials])
    before, after = over.at(0), over.at(None)
    return {
        "gradient": gradient,
        "init": init,
        "c": c,
        "seeds": list(seeds),
        "status": combined_status([res.status for res in trials]),
        "message": "; ".join(f"seed {p['seed']}: {p['message']}" for p in per_seed if p["message"]),
        "rms_um": over.mean.tolist(),  # mean over the seeds, per trial
        "rms_sd_um": over.sd.tolist(),
        "rms_before_um": float(before.mean()),
        "rms_before_sd_um": sample_sd(before),
        "rms_after_um": float(after.mean()),
        "rms_after_sd_um": sample_sd(after),
        "reduction": float(before.mean() / after.mean()),
        "trials": int(over.rms.shape[1]),
        "wall_s": float(np.median([res.wall_s for res in trials])),
        "jacobian_s_median": _median([r.jacobian_s for r in recs]),
        "qp_s_median": _median([r.qp_s for r in recs]),
        "qp_iterations_median": _median([r.qp_iterations for r in recs]),
        "step_s_median": _median([r.jacobian_s + r.qp_s for r in recs]),
        "qp_inaccurate": sum("inaccurate" in r.message for r in recs),
        "per_seed": per_seed,
    }


def summarise_campaign(
    name: str,
    process: str,
    duration: str,
    seeds: Sequence[int],
    plan: Sequence[tuple[str, str, float]],
    models: Mapping[str, _Named],
    starts: Mapping[str, tuple[FloatArray, Any]],
    results: Sequence[_Trials],
) -> tuple[dict[str, Any], dict[str, FloatArray]]:
    """A campaign's summary and arrays.

    Parameters
    ----------
    name, process, duration
        The campaign, its process and its duration's name, as the summary records them.
    seeds
        The noise streams every run of the plan ran on.
    plan
        (gradient, initialisation, c) of each run.
    models
        Gradient key of the plan -> the model (its ``name``, ``LM``, is what the summary records).
    starts
        Initialisation -> (target Xi (N, 2) [m], initial input), as the runs started.
    results
        The trial runs, seed-major: ``results[k * len(plan) + j]`` is run ``j`` on seed ``seeds[k]``.

    Returns
    -------
    (summary, arrays): the summary (``runs``: label (:func:`ddtp.names.ilc_run_label`) ->
    :func:`summarise_run`); the arrays ``<init>/target``, and per run ``<label>/rms_um`` (seeds, trials),
    NaN past a seed's last trial, and the first seed's ``u_first``, ``y_first``, ``u_last``, ``y_last``.
    """
    arrays: dict[str, FloatArray] = {}
    runs: dict[str, Any] = {}
    for j, (g, init, c) in enumerate(plan):
        label = ilc_run_label(g, init, c)
        arrays[f"{init}/target"] = starts[init][0]
        mine = [results[k * len(plan) + j] for k in range(len(seeds))]
        runs[label] = summarise_run(models[g].name, init, c, seeds, mine)
        arrays[f"{label}/rms_um"] = summarise([res.rms_um for res in mine]).rms
        first = mine[0]
        assert first.first is not None and first.last is not None
        arrays[f"{label}/u_first"], arrays[f"{label}/y_first"] = first.first
        arrays[f"{label}/u_last"], arrays[f"{label}/y_last"] = first.last
    summary = {
        "campaign": name,
        "process": process,
        "duration": duration,
        "samples": int(len(next(iter(arrays.values())))),
        "seeds": list(seeds),
        "runs": runs,
    }
    return summary, arrays


def seed_runs(
    plan: Sequence[tuple[str, str, float]], seeds: Sequence[int], results: Sequence[T]
) -> list[tuple[str, dict[str, Any], T]]:
    """Each trial run of a campaign on its own, run-major (the plan's order, then the seeds'): its name
    ``<label>/seed<s>`` (:func:`ddtp.names.ilc_run_label`), its tags ``gradient`` (the plan's key),
    ``init``, ``c``, ``seed``, and the run; ``results`` seed-major, as :func:`summarise_campaign`'s."""
    return [
        (f"{ilc_run_label(g, i, c)}/seed{s}", {"gradient": g, "init": i, "c": c, "seed": s}, results[k * len(plan) + j])
        for j, (g, i, c) in enumerate(plan)
        for k, s in enumerate(seeds)
    ]


def campaign_metrics(summary: Mapping[str, Any]) -> dict[str, float]:
    """A campaign's headline numbers from its summary: its ``runs``, the best and the worst rms after
    (means over the seeds) [um]."""
    after = [r["rms_after_um"] for r in summary["runs"].values()]
    return {"runs": len(after), "best_rms_after_um": min(after), "worst_rms_after_um": max(after)}


def read_campaigns(
    folder: str | os.PathLike[str], names: Iterable[str], writer: str = "the stage that writes them"
) -> dict[str, tuple[dict[str, Any], dict[str, FloatArray]]]:
    """Campaign name -> (summary, arrays) (:func:`read_campaign`) of ``<folder>/<name>.npz``, for each of
    ``names``; a missing file's :class:`~ddtp.errors.DataError` names ``writer``, what writes it."""
    return {
        n: read_campaign(Path(folder) / f"{n}.npz", f"missing (expected campaign {n!r} written by {writer})")
        for n in names
    }


def write_campaign(path: str | os.PathLike[str], summary: dict[str, Any], arrays: dict[str, FloatArray]) -> None:
    """A campaign's arrays and its summary (JSON text under :data:`SUMMARY_KEY`, last) in one compressed ``.npz``."""
    write_npz(path, **arrays, **{SUMMARY_KEY: np.array(json.dumps(summary))})


def read_campaign(
    path: str | os.PathLike[str], missing: str = "missing"
) -> tuple[dict[str, Any], dict[str, FloatArray]]:
    """(summary, arrays) of a campaign written by :func:`write_campaign`; ``missing``: the
    :class:`~ddtp.errors.DataError`'s message when there is no such file."""
    arrays = read_npz(path, missing)
    return json.loads(str(arrays.pop(SUMMARY_KEY))), arrays
