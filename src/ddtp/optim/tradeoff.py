"""The accuracy/time trade-off of Sec. 2.5 (Fig. 2.11): optimised points against the non-optimised curve.

The non-optimised input traced at constant speed gives a curve L2_base(T) (falling with T).  An
optimised trajectory (T_opt, L2_opt) is compared with it two ways: the accuracy gain at equal time,
1 - L2_opt / L2_base(T_opt), and the time at equal accuracy, T_opt / T_base(L2_opt), where T_base(L)
is the smallest T whose L2_base reaches L.  Both interpolate the curve linearly in log-log, as
Fig. 2.11 is drawn; outside the curve's T range they are None, never extrapolated.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ddtp.geometry.contour import Contour, pooled_l2


def interp_loglog(x: ArrayLike, y: ArrayLike, x0: float) -> float | None:
    """y(x0) on the log-log polyline through (x, y), x increasing; None outside [x_0, x_-1]."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if not x[0] <= x0 <= x[-1]:
        return None
    return float(np.exp(np.interp(np.log(x0), np.log(x), np.log(y))))


def time_at_accuracy(t: ArrayLike, l2: ArrayLike, target: float) -> float | None:
    """T_base(target): the smallest T on the curve (t increasing) whose L2 reaches ``target``, log-log
    between the grid points around the first crossing; the first T if it is reached there already, None
    if never."""
    t, l2 = np.asarray(t, dtype=float), np.asarray(l2, dtype=float)
    below = np.flatnonzero(l2 <= target)
    if len(below) == 0:
        return None
    j = below[0]
    if j == 0:
        return float(t[0])
    f = (np.log(target) - np.log(l2[j - 1])) / (np.log(l2[j]) - np.log(l2[j - 1]))
    return float(np.exp(np.log(t[j - 1]) + f * (np.log(t[j]) - np.log(t[j - 1]))))


def compare_to_baseline(t_s: float, l2: float, base_t_s: ArrayLike, base_l2: ArrayLike) -> dict[str, float | None]:
    """The trade-off numbers of one optimised point (T, L2) against the curve (``base_t_s``, ``base_l2``).

    Returns ``L2_baseline_same_T`` (L2_base(T)), ``accuracy_gain_pct`` (100 (1 - L2 / L2_base(T))),
    ``T_baseline_same_L2_s`` (T_base(L2)) and ``time_fraction_pct`` (100 T / T_base(L2)); None where the
    curve does not reach.  L2 in any unit, the curve's.
    """
    base = interp_loglog(base_t_s, base_l2, t_s)
    t_eq = time_at_accuracy(base_t_s, base_l2, l2)
    return {
        "L2_baseline_same_T": base,
        "accuracy_gain_pct": None if base is None else 100.0 * (1.0 - l2 / base),
        "T_baseline_same_L2_s": t_eq,
        "time_fraction_pct": None if t_eq is None else 100.0 * t_s / t_eq,
    }


def constant_speed_curve(
    contours: Mapping[str, Contour],
    t_grid_s: ArrayLike,
    make_input: Callable[[Contour, float], NDArray[np.float64]],
    run: Callable[[list[NDArray[np.float64]], list[str]], Sequence[NDArray[np.float64]]],
) -> list[float]:
    """The non-optimised curve L2_base(T) of a group of shapes, metres.

    At each total time T of ``t_grid_s`` every shape gets its share of T by path length (one speed for
    the whole group) and ``make_input(contour, T_shape)`` (the input traced at constant speed, as the
    machine would get it); ``run(inputs, labels)`` runs all of them at once (on the twin, in this
    order: T outer, shape inner) and the L2 (2.11b) is pooled over the group's outputs at each T.
    """
    t_grid = [float(t) for t in np.asarray(t_grid_s, dtype=float)]
    names = list(contours)
    length = sum(contours[n].length for n in names)
    inputs, keys = [], []
    for t_total in t_grid:
        for n in names:
            inputs.append(make_input(contours[n], t_total * contours[n].length / length))
            keys.append((t_total, n))
    outs = run(inputs, [f"T {t:.2f} s ({n})" for t, n in keys])
    return [pooled_l2(contours, {n: o for (t, n), o in zip(keys, outs) if t == t_total}) for t_total in t_grid]


def baseline_grid(duration_range_s: Sequence[float], points: int) -> NDArray[np.float64]:
    """The non-optimised curve's grid of total times T: ``points`` values, geometric over ``duration_range_s``."""
    return np.geomspace(duration_range_s[0], duration_range_s[1], points)


def tradeoff_points(
    results: Mapping[float, Mapping[str, NDArray[Any]]],
    contours: Mapping[str, Contour],
    groups: Mapping[str, Sequence[str]],
) -> dict[str, list[dict[str, Any]]]:
    """Fig. 2.11's points: per group and a_max (the keys of ``results``, each the arrays one
    ``ch2_results`` run wrote), the group's total T (the sum over its shapes, optimised and kinematic)
    and the L2 (2.11b) pooled over its outputs on the twin, µm: optimised, stage 1 alone, kinematic,
    and the optimised input's ANN prediction where every shape has one.  A shape the run lacks is left
    out of its group; a group with none of its shapes gets no point."""
    points: dict[str, list[dict[str, Any]]] = {g: [] for g in groups}
    for a, npz in results.items():
        for g, names in groups.items():
            names = tuple(n for n in names if f"{n}/duration_s" in npz)
            if not names:
                continue
            row = {
                "a_max": a,
                "T_s": sum(float(npz[f"{n}/duration_s"]) for n in names),
                "T_kinematic_s": sum(float(npz[f"{n}/kinematic_duration_s"]) for n in names),
            }
            for kind in ("optimised", "stage1", "kinematic"):
                row[f"L2_{kind}_um"] = pooled_l2(contours, {n: npz[f"{n}/{kind}/gamma"] for n in names}) * 1e6
            if all(f"{n}/optimised/predicted" in npz for n in names):
                row["L2_predicted_um"] = pooled_l2(contours, {n: npz[f"{n}/optimised/predicted"] for n in names}) * 1e6
            points[g].append(row)
    return points


def add_comparisons(
    points: Mapping[str, list[dict[str, Any]]], curves: Mapping[str, Mapping[str, Sequence[float]]]
) -> None:
    """The headline numbers of each point (:func:`compare_to_baseline` against its group's curve
    ``{"T_s": [...], "L2_um": [...]}``), added to the point in place: ``L2_baseline_same_T_um``,
    ``accuracy_gain_pct``, ``T_baseline_same_L2_s``, ``time_fraction_pct``.  A group without a curve
    is left as it is."""
    for g, rows in points.items():
        if g not in curves:
            continue
        tb, lb = np.array(curves[g]["T_s"]), np.array(curves[g]["L2_um"])
        for row in rows:
            c = compare_to_baseline(row["T_s"], row["L2_optimised_um"], tb, lb)
            row["L2_baseline_same_T_um"] = c.pop("L2_baseline_same_T")
            row.update(c)


def headline_ranges(rows: Sequence[Mapping[str, Any]]) -> dict[str, tuple[float, float] | None]:
    """The range (min, max) over a group's points of ``accuracy_gain_pct`` and of ``time_fraction_pct``
    (points where the curve does not reach left out; None where none remains)."""
    out: dict[str, tuple[float, float] | None] = {}
    for key in ("accuracy_gain_pct", "time_fraction_pct"):
        values = [r[key] for r in rows if r.get(key) is not None]
        out[key] = (min(values), max(values)) if values else None
    return out


def baseline_curves(
    groups: Mapping[str, Sequence[str]],
    contours: Mapping[str, Contour],
    t_grid_s: ArrayLike,
    make_input: Callable[[Contour, float], NDArray[np.float64]],
    run: Callable[[str, list[NDArray[np.float64]], list[str]], Sequence[NDArray[np.float64]]],
) -> dict[str, dict[str, list[float]]]:
    """The non-optimised curve of each group (:func:`constant_speed_curve` on its shapes, in order),
    ``{"T_s": [...], "L2_um": [...]}``; ``run(group, inputs, labels)`` runs a group's inputs (on the
    twin, one noise stream through the groups in order)."""
    t_grid = [float(t) for t in np.asarray(t_grid_s, dtype=float)]
    curves: dict[str, dict[str, list[float]]] = {}
    for g, names in groups.items():
        l2 = constant_speed_curve(
            {n: contours[n] for n in names}, t_grid_s, make_input, lambda inputs, labels, g=g: run(g, inputs, labels)
        )
        curves[g] = {"T_s": t_grid, "L2_um": [v * 1e6 for v in l2]}
    return curves


def tradeoff(
    results: Mapping[float, Mapping[str, NDArray[Any]]],
    contours: Mapping[str, Contour],
    groups: Mapping[str, Sequence[str]],
    shapes: Sequence[str],
    t_grid_s: ArrayLike,
    make_input: Callable[[Contour, float], NDArray[np.float64]],
    run: Callable[[str, list[NDArray[np.float64]], list[str]], Sequence[NDArray[np.float64]]],
) -> tuple[dict[str, list[dict[str, Any]]], dict[str, dict[str, list[float]]]]:
    """Fig. 2.11 whole: the points (:func:`tradeoff_points`), the non-optimised curve of each group
    with a point (:func:`baseline_curves`, on the group's shapes that are in ``contours`` and were
    optimised, ``shapes``) and the headline numbers added to the points (:func:`add_comparisons`).
    Returns (points, curves)."""
    points = tradeoff_points(results, contours, groups)
    present = {g: [n for n in groups[g] if n in contours and n in shapes] for g, rows in points.items() if rows}
    curves = baseline_curves(present, contours, t_grid_s, make_input, run)
    add_comparisons(points, curves)
    return points, curves


def gain_metrics(points: Mapping[str, Sequence[Mapping[str, Any]]]) -> dict[str, float]:
    """The accuracy gains of the points (:func:`add_comparisons`) flat for a tracking run,
    ``<group>_gain_pct_a_max_<a>``; a point without one is left out."""
    out: dict[str, float] = {}
    for g, rows in points.items():
        for row in rows:
            if row.get("accuracy_gain_pct") is not None:
                out[f"{g}_gain_pct_a_max_{row['a_max']:g}"] = row["accuracy_gain_pct"]
    return out
