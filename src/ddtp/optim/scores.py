"""Sec. 2.5's scores read from what the evaluation wrote: the ANN's prediction error on the inputs it
optimised (Fig. 2.6), Table 2.2's rows beside the thesis's, and the retraining cycle's σ per generation.

Light on purpose (no solver is imported): the table and figure stages that read the results files
depend on this module alone.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ddtp.errors import DataError
from ddtp.io import read_json, read_npz
from ddtp.names import a_max_tag

if TYPE_CHECKING:
    from ddtp.model.ann import AxisANN

FloatArray = NDArray[np.float64]
MISSING = "missing: run the ch2_results stage at a_max {:g} m/s^2 first"


def load_results(folder: str | Path, a_max: Iterable[float]) -> dict[float, dict[str, NDArray[Any]]]:
    """The arrays the ``ch2_results`` runs wrote in ``folder`` (``a_max_<a>.npz``), by a_max in the
    order given (each once); a missing run raises :class:`~ddtp.errors.DataError` naming its file."""
    return {a: read_npz(Path(folder) / f"{a_max_tag(a)}.npz", MISSING.format(a)) for a in dict.fromkeys(a_max)}


def load_metrics(folder: str | Path, a_max: Iterable[float]) -> dict[float, dict[str, Any]]:
    """The metrics the ``ch2_results`` runs wrote in ``folder`` (``ch2_results_a_max_<a>.json``), by
    a_max in the order given (each once); a missing run raises :class:`~ddtp.errors.DataError` naming
    its file."""
    out = {}
    for a in dict.fromkeys(a_max):
        path = Path(folder) / f"ch2_results_{a_max_tag(a)}.json"
        if not path.is_file():
            raise DataError(path, MISSING.format(a))
        out[a] = read_json(path)
    return out


def prediction_sigma_um(models: Sequence[AxisANN], r_m: FloatArray, gamma_m: FloatArray) -> dict[str, float]:
    """Per axis, σ of the ANN's prediction error (the output ``gamma_m`` against the model's prediction
    on the input ``r_m``, both (M, 2) metres), µm."""
    return {ax: float(np.std(gamma_m[:, k] - models[k].predict([r_m[:, k]])[0]) * 1e6) for k, ax in enumerate("xy")}


def pooled_prediction_sigma_um(models: Sequence[AxisANN], pairs: Sequence[tuple[FloatArray, FloatArray]]) -> float:
    """σ of the ANN's prediction error pooled over both axes of every (input, output) pair (µm); NaN for
    no pair."""
    errs = [g[:, k] - models[k].predict([r[:, k]])[0] for r, g in pairs for k in range(2)]
    return float(np.std(np.concatenate(errs)) * 1e6) if errs else float("nan")


def ann_sigma_curves(
    models: Sequence[AxisANN],
    sweep: Mapping[float, Mapping[str, FloatArray]],
    groups: Mapping[str, Sequence[str]],
) -> dict[str, list[float]]:
    """Fig. 2.6's curves: per group, at each a_max of ``sweep`` (in its order; each the arrays one
    ``ch2_results`` run wrote), :func:`pooled_prediction_sigma_um` over the group's optimised inputs
    ``<shape>/optimised/r`` and their outputs on the twin ``<shape>/optimised/gamma`` (µm; a shape the
    run lacks is left out, NaN where none remains)."""
    curves: dict[str, list[float]] = {}
    for group, names in groups.items():
        curves[group] = []
        for npz in sweep.values():
            pairs = [(npz[f"{n}/optimised/r"], npz[f"{n}/optimised/gamma"]) for n in names if f"{n}/optimised/r" in npz]
            curves[group].append(pooled_prediction_sigma_um(models, pairs))
    return curves


def table_2_2_rows(
    results: Mapping[float, Mapping[str, Any]], thesis_rows: Sequence[Mapping[str, Any]]
) -> tuple[list[dict[str, Any]], bool]:
    """Table 2.2's rows from the results at each a_max (the metrics :func:`evaluate_case`'s cases make,
    ``{"cases": {shape: case}}``), with the thesis's values beside ours (``thesis_rows``: ``shape``,
    ``a_max``, ``time_s``, ``L1``, ``L2``, ``Linf``; None where the thesis has none), and whether every
    shape improves every norm over its baseline."""
    thesis = {(r["shape"], float(r["a_max"])): r for r in thesis_rows}
    rows, improve = [], True
    for a, m in results.items():
        for shape, c in m["cases"].items():
            th = thesis.get((shape, float(a)), {})
            imp = c["improvement_pct"]
            improve &= all(v > 0 for v in imp.values())
            tw = c["twin_um"]
            rows.append(
                {
                    "shape": shape,
                    "a_max": f"{a:g}",
                    "T s": f"{c['duration_s']:.3f}",
                    "T thesis": f"{th['time_s']:.3f}" if "time_s" in th else None,
                    "L1 %": imp["L1_um"],
                    "L1 thesis": th.get("L1"),
                    "L2 %": imp["L2_um"],
                    "L2 thesis": th.get("L2"),
                    "L∞ %": imp["Linf_um"],
                    "L∞ thesis": th.get("Linf"),
                    "L2 opt µm": tw["optimised"]["L2_um"],
                    "L2 base µm": tw["baseline"]["L2_um"],
                    "L2 stage 1 µm": tw["stage1"]["L2_um"],
                    "L2 kinematic µm": tw["kinematic"]["L2_um"],
                    "T kinematic s": f"{c['kinematic_duration_s']:.3f}",
                    "solve s": c["solve_s"],
                    "converged": "yes" if c["success"] else "no",
                }
            )
    return rows, improve


def retraining_sigma_rows(
    training: Mapping[int, Mapping[str, Any]], results: Mapping[float, Mapping[str, Any]]
) -> list[dict[str, Any]]:
    """Per generation, the ANN's prediction σ (µm, per axis) on optimised trajectories it had not been
    trained on: generation k - 1 on the training shapes it optimised, from the training metrics of
    generation k (``training``: k -> metrics with ``newest_set`` and ``x``/``y``
    ``sigma_start_model_on_newest_um``), then the results' ANN on the test shapes at each a_max (the
    mean over the shapes of :func:`evaluate_case`'s ``ann_sigma_um``; an a_max without it is left out)."""
    rows = []
    for k, m in training.items():
        rows.append(
            {
                "model": f"gen {k - 1}",
                "on": f"training shapes it optimised ({m.get('newest_set', '?')})",
                "σ x µm": m["x"].get("sigma_start_model_on_newest_um"),
                "σ y µm": m["y"].get("sigma_start_model_on_newest_um"),
            }
        )
    for a, m in results.items():
        sig = [c["ann_sigma_um"] for c in m["cases"].values() if "ann_sigma_um" in c]
        if sig:
            rows.append(
                {
                    "model": m["model"].rsplit("_", 1)[-1].replace("gen", "gen "),
                    "on": f"test shapes it optimised, a_max {a:g}",
                    "σ x µm": sum(s["x"] for s in sig) / len(sig),
                    "σ y µm": sum(s["y"] for s in sig) / len(sig),
                }
            )
    return rows
