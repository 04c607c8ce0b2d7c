"""Figures of Chapter 3 (PNG, matplotlib, headless): OB-ILC convergence, errors and models."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from ddtp.io import atomic_path  # noqa: E402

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
