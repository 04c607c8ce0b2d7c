"""Figures of Chapter 3 (PNG, matplotlib, headless): OB-ILC convergence, errors and models, each drawn
from the files the Chapter 3 stages wrote (:func:`ilc_campaign_figures`: the campaigns' figures)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from ddtp.io import atomic_path  # noqa: E402
from ddtp.names import ilc_run_label as run_label  # noqa: E402

DPI = 150
FloatArray = NDArray[np.float64]


def save(fig: plt.Figure, path: str | Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=DPI, bbox_inches="tight", format="png")
    plt.close(fig)


def fig_convergence(
    curves: Mapping[str, Sequence[float]],
    title: str,
    path: str | Path,
    thesis: Mapping[str, tuple[float, float]] | None = None,
    mark_iteration: int | None = None,
    spread: Mapping[str, Sequence[float]] | None = None,
) -> None:
    """rms error vs ILC iteration (Figs 3.3, 3.4, 3.8, 3.11, 3.12); thesis before/after as markers;
    ``spread``: a band of ± this around a curve (the seeds' standard deviation)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for label, rms in curves.items():
        k = np.arange(len(rms))
        (line,) = ax.semilogy(k, rms, marker="o", ms=3, lw=1.2, label=label)
        if spread and label in spread:
            m, sd = np.asarray(rms, dtype=float), np.asarray(spread[label], dtype=float)
            ax.fill_between(k, np.maximum(m - sd, m * 1e-3), m + sd, color=line.get_color(), alpha=0.18, lw=0)
        if thesis and label in thesis:
            b, a = thesis[label]
            ax.semilogy(
                [0, mark_iteration or len(rms) - 1], [b, a], ls="none", marker="x", ms=8, color=line.get_color()
            )
    if thesis:
        ax.plot([], [], ls="none", marker="x", color="k", label="thesis (before, after)")
    if mark_iteration is not None:
        ax.axvline(mark_iteration, color="0.6", lw=0.8, ls=":")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("ILC iteration k")
    ax.set_ylabel("rms error [µm]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, path)


def fig_error_time(rate_hz: float, errors: Mapping[str, FloatArray], title: str, path: str | Path) -> None:
    """||y(i) - Xi(i)|| vs time (Figs 3.5, 3.6)."""
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    for label, e in errors.items():
        ax.semilogy(np.arange(len(e)) / rate_hz, np.maximum(e, 1e-2), lw=1.0, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("error [µm]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, path)


def fig_detail(
    target: FloatArray, outputs: Mapping[str, FloatArray], band_um: float, path: str | Path, skip: int = 12
) -> None:
    """x-y detail of the trajectories before and after, with a band around the target (Fig. 3.7)."""
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(10, 4.4))
    # the detail: the window around the sample where the last output listed is furthest from the target,
    # past the start from rest (its first ``skip`` samples, where no input can help)
    last = list(outputs.values())[-1]
    err = np.linalg.norm(last - target, axis=1)
    err[:skip] = 0.0
    i = int(np.argmax(err))
    lo, hi = max(i - 12, 0), min(i + 12, len(target))
    for ax, sl in ((a0, slice(None)), (a1, slice(lo, hi))):
        t = target[sl] * 1e3
        ax.plot(t[:, 0], t[:, 1], "k--", lw=0.8, label="target Ξ")
        for label, y in outputs.items():
            ax.plot(y[sl, 0] * 1e3, y[sl, 1] * 1e3, lw=1.0, marker="." if ax is a1 else None, ms=3, label=label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.grid(True, alpha=0.3)
    # the band in data units on the detail
    t = target[lo:hi]
    d = np.gradient(t, axis=0)
    nrm = np.column_stack([-d[:, 1], d[:, 0]]) / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    for sgn in (-1, 1):
        b = (t + sgn * band_um * 1e-6 * nrm) * 1e3
        a1.plot(b[:, 0], b[:, 1], color="0.5", lw=0.6, ls=":", label=f"±{band_um:g} µm" if sgn > 0 else None)
    a0.set_title("whole letter", fontsize=10)
    a1.set_title(f"detail around sample {i}", fontsize=10)
    a1.legend(fontsize=7)
    save(fig, path)


def fig_stepsize(
    c: Sequence[float],
    after: Mapping[str, Sequence[float]],
    best: Sequence[float],
    path: str | Path,
    spread: Mapping[str, Sequence[float]] | None = None,
) -> None:
    """rms after a number of iterations vs the step-size decay c (Fig. 3.9), the thesis's best range shaded;
    ``spread``: error bars of ± this (the seeds' standard deviation)."""
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    ax.axvspan(best[0], best[1], color="0.85", label="thesis: best c")
    for label, v in after.items():
        err = spread.get(label) if spread else None
        ax.errorbar(c, v, yerr=err, marker="o", capsize=3, label=label)
    ax.set_yscale("log")
    ax.set_xlabel("c  (η_k = η_0 k^-c)")
    ax.set_ylabel("rms error [µm]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, path)


def fig_staircase(relative: FloatArray, deviations_m: Mapping[str, FloatArray], path: str | Path) -> None:
    """A network's x output minus its least-squares line along linear input families (Fig. 3.10)."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for label, dev in deviations_m.items():
        ax.plot(relative, dev * 1e6, lw=1.0, marker=".", ms=2, label=label)
    ax.set_xlabel("l / l0 − 1")
    ax.set_ylabel("output − linear fit [µm]")
    ax.ticklabel_format(axis="x", useOffset=False)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, path)


def _curves(summary: Mapping[str, Any], label_of: Callable[[Mapping[str, Any]], str]) -> dict[str, list[float]]:
    """A campaign's runs' rms per iteration, mean over the seeds, labelled."""
    return {label_of(r): r["rms_um"] for r in summary["runs"].values()}


def _spreads(summary: Mapping[str, Any], label_of: Callable[[Mapping[str, Any]], str]) -> dict[str, list[float]]:
    """The seeds' standard deviation around :func:`_curves`."""
    return {label_of(r): r["rms_sd_um"] for r in summary["runs"].values()}


def _over(summary: Mapping[str, Any]) -> str:
    return f"mean ± sd over {len(summary['seeds'])} seeds"


def ilc_campaign_figures(
    data: Mapping[str, tuple[Mapping[str, Any], Mapping[str, FloatArray]]],
    thesis: Mapping[str, Any],
    rate_hz: float,
    c: float,
    samples: Mapping[str, int],
    folder: str | Path,
    *,
    init_labels: Mapping[str, str],
    twin_marks: Mapping[str, tuple[float, float]],
    stepsize_after: Mapping[int, tuple[Sequence[float], Sequence[float]]],
    mark_iteration: int,
) -> list[str]:
    """Figs 3.3-3.9, 3.11 and 3.12 from the campaigns that ran, into ``folder``; the names written.

    Parameters
    ----------
    data
        Campaign name -> (its summary, its arrays), as the ``ilc_campaign`` stages wrote them
        (``sim_models``, ``sim_inits``, ``sim_stepsize``, ``twin_inits``, ``twin_models``: each
        figure is drawn where its campaign ran).
    thesis
        The thesis's Chapter 3 headlines (``thesis_results.yaml``): its starts, the step sizes it
        shows and its best range of c, drawn beside ours.
    rate_hz
        The input rate.
    c
        The step-size rate of the campaigns that do not sweep it (``ILCSettings.c``).
    samples
        N of the durations ``main`` and ``short``.
    init_labels
        Initialisation -> its name in the legends.
    twin_marks
        Fig. 3.11's thesis markers: start's label -> (rms before, after ``mark_iteration``) [µm].
    stepsize_after
        Fig. 3.9: iterations k -> (mean, sd over the seeds) of the rms after k, one per run of
        ``sim_stepsize`` in its order.
    mark_iteration
        The iteration marked on the twin's figures (the thesis's experiments report the rms after it).
    """
    folder = Path(folder)
    written: list[str] = []

    def fig(name: str) -> Path:
        written.append(name)
        return folder / name

    def by_model(r: Mapping[str, Any]) -> str:
        return f"{r['gradient']} gradients"

    def by_start(r: Mapping[str, Any]) -> str:
        return f"{r['gradient']}, {init_labels[r['init']]} start"

    def start(r: Mapping[str, Any]) -> str:
        return init_labels[r["init"]]

    n_main, n_short = samples["main"], samples["short"]
    if "sim_models" in data:
        m, a = data["sim_models"]
        fig_convergence(
            _curves(m, by_model),
            f"Fig. 3.3 (simulation, NL2 true): non-optimised start, c = {c:g}, N = {n_main}; {_over(m)}",
            fig("fig_3_3_sim_models.png"),
            spread=_spreads(m, by_model),
        )
        for g, fname, num in (("lm", "fig_3_5_sim_error_lm.png", "3.5"), ("nl1", "fig_3_6_sim_error_nl1.png", "3.6")):
            lab = run_label(g, "constant_speed", c)
            if f"{lab}/y_last" in a:
                xi = a["constant_speed/target"]
                k = int(np.sum(np.isfinite(a[f"{lab}/rms_um"][0]))) - 1  # the first seed's, whose outputs these are
                fig_error_time(
                    rate_hz,
                    {
                        "before": np.linalg.norm(a[f"{lab}/y_first"] - xi, axis=1) * 1e6,
                        f"after {k} iterations": np.linalg.norm(a[f"{lab}/y_last"] - xi, axis=1) * 1e6,
                    },
                    f"Fig. {num}: error vs time, {m['runs'][lab]['gradient']} gradients (simulation, seed {m['seeds'][0]})",
                    fig(fname),
                )
        lab_lm, lab_nl1 = run_label("lm", "constant_speed", c), run_label("nl1", "constant_speed", c)
        if f"{lab_lm}/y_last" in a:
            outs = {"before": a[f"{lab_lm}/y_first"], "after, LM": a[f"{lab_lm}/y_last"]}
            if f"{lab_nl1}/y_last" in a:
                outs["after, NL1"] = a[f"{lab_nl1}/y_last"]
            fig_detail(a["constant_speed/target"], outs, 20.0, fig("fig_3_7_sim_detail.png"))
    if "sim_inits" in data:
        m, _ = data["sim_inits"]
        sim0 = thesis["sim_initial_rms_um"]
        fig_convergence(
            _curves(m, by_start),
            f"Fig. 3.4 (simulation): two starts per model, c = {c:g}; thesis starts: "
            f"{sim0['lm_time_optimal']:g} (stage 1), {sim0['nl1_second_stage']:g} µm (stage 2); "
            f"{_over(m)}",
            fig("fig_3_4_sim_inits.png"),
            spread=_spreads(m, by_start),
        )
    if "sim_stepsize" in data:
        m, _ = data["sim_stepsize"]
        runs = list(m["runs"].values())
        shown = [r for r in runs if any(abs(r["c"] - cs) < 1e-9 for cs in thesis["step_sizes_shown"])]
        fig_convergence(
            {f"c = {r['c']:g}": r["rms_um"] for r in shown},
            f"Fig. 3.8 (simulation): step size η_k = η_0 k^-c, LM, stage-1 start; {_over(m)}",
            fig("fig_3_8_sim_stepsize.png"),
            spread={f"c = {r['c']:g}": r["rms_sd_um"] for r in shown},
        )
        fig_stepsize(
            [r["c"] for r in runs],
            {f"after {k} iterations": list(mean) for k, (mean, _) in stepsize_after.items()},
            thesis["best_step_size_c"],
            fig("fig_3_9_sim_stepsize_c.png"),
            spread={f"after {k} iterations": list(sd) for k, (_, sd) in stepsize_after.items()},
        )
    if "twin_inits" in data:
        m, _ = data["twin_inits"]
        fig_convergence(
            _curves(m, start),
            f"Fig. 3.11 (twin): LM gradients, c = {c:g}, letter r in {(n_main - 1) / rate_hz:.4f} s; {_over(m)}",
            fig("fig_3_11_twin_inits.png"),
            twin_marks,
            mark_iteration=mark_iteration,
            spread=_spreads(m, start),
        )
    if "twin_models" in data:
        m, _ = data["twin_models"]
        fig_convergence(
            _curves(m, by_model),
            f"Fig. 3.12 (twin): gradient models, letter r in {(n_short - 1) / rate_hz:.4f} s; {_over(m)}",
            fig("fig_3_12_twin_models.png"),
            mark_iteration=mark_iteration,
            spread=_spreads(m, by_model),
        )
    return written
