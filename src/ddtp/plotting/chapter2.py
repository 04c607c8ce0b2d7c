"""Figures of Chapter 2 (PNG, matplotlib, headless)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from ddtp.experiments.dataset import Trajectory  # noqa: E402
from ddtp.geometry.contour import Contour  # noqa: E402
from ddtp.io import atomic_path  # noqa: E402

DPI = 150


def _save(fig: plt.Figure, path: str | Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=DPI, bbox_inches="tight", format="png")
    plt.close(fig)


def _outline(ax: plt.Axes, c: Contour, **kw: object) -> None:
    v = c.vertices
    if c.closed:
        v = np.vstack([v, v[:1]])
    ax.plot(v[:, 0] * 1e3, v[:, 1] * 1e3, **kw)  # type: ignore[arg-type]


def fig_test_cases(
    letters: Sequence[Contour], airfoil: Contour, times_s: Mapping[str, float], path: str | Path
) -> None:
    """Fig. 2.2: the letters and airfoil test cases, with their kinematic times at a_max = 1."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.6), gridspec_kw={"width_ratios": [1.3, 1]})
    for c in letters:
        _outline(a1, c, color="k", lw=1.2)
        x0, x1, y0, y1 = c.bounds
        label = c.name.removeprefix("letter_")
        a1.text(
            (x0 + x1) / 2 * 1e3,
            y1 * 1e3 + 0.4,
            f"{label}: {times_s.get(c.name, float('nan')):.2f} s",
            ha="center",
            va="bottom",
            fontsize=8,
        )
    a1.set_title("Letters test case", pad=14)
    a1.margins(y=0.25)
    _outline(a2, airfoil, color="k", lw=1.2)
    le = airfoil.vertices[np.argmin(airfoil.vertices[:, 0])]
    te = airfoil.vertices[np.argmax(airfoil.vertices[:, 0])]
    a2.annotate("L", le * 1e3, xytext=(-12, 8), textcoords="offset points")
    a2.annotate("T", te * 1e3, xytext=(4, 4), textcoords="offset points")
    a2.set_title(f"Eppler e344 airfoil with spar cut-out: {times_s.get(airfoil.name, float('nan')):.2f} s")
    for ax in (a1, a2):
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 2.2: test cases (kinematic time-optimal traversal at a_max = 1 m/s²)", fontsize=10)
    _save(fig, path)


def fig_training_sample(
    trajectories: Sequence[Trajectory], workspace_m: tuple[float, float, float, float], path: str | Path
) -> None:
    """Fig. 2.5: a sample of the training data in the workspace (inputs and outputs)."""
    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    x0, x1, y0, y1 = workspace_m
    ax.add_patch(plt.Rectangle((x0 * 1e3, y0 * 1e3), (x1 - x0) * 1e3, (y1 - y0) * 1e3, color="#fff3b0", zorder=0))
    for t in trajectories:
        label = t.meta["shape"] if t.meta["source"] != "random" else "random"
        line = ax.plot(t.r[:, 0] * 1e3, t.r[:, 1] * 1e3, lw=0.8, label=f"{label} (input)")[0]
        if t.gamma is not None:
            ax.plot(t.gamma[:, 0] * 1e3, t.gamma[:, 1] * 1e3, lw=0.6, ls="--", color=line.get_color(), alpha=0.8)
    ax.set_xlim(x0 * 1e3 - 5, x1 * 1e3 + 5)
    ax.set_ylim(y0 * 1e3 - 5, y1 * 1e3 + 5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title("Fig. 2.5: sample of the logged training data (solid: input r, dashed: output γ)", fontsize=9)
    _save(fig, path)


def fig_singular_values(sv: NDArray[np.float64], order: int, path: str | Path) -> None:
    """Singular values of the N4SID projection, for the choice of the model order."""
    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    k = np.arange(1, len(sv) + 1)
    ax.semilogy(k, sv, "o-", ms=4)
    ax.axvline(order + 0.5, color="r", ls="--", lw=1, label=f"order n = {order}")
    ax.set_xlabel("index")
    ax.set_ylabel("singular value")
    ax.set_title("N4SID: singular values of the weighted oblique projection", fontsize=9)
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    _save(fig, path)


def fig_calibration(
    contour: Contour, runs: Mapping[str, tuple[NDArray[np.float64], NDArray[np.float64]]], path: str | Path
) -> None:
    """The calibration letter traced at constant speed: input and output for each duration."""
    fig, axes = plt.subplots(1, len(runs), figsize=(5 * len(runs), 4.4))
    axes = np.atleast_1d(axes)
    for ax, (title, (_r, g)) in zip(axes, runs.items()):
        _outline(ax, contour, color="0.6", lw=2.5, label="target Ξ")
        ax.plot(g[:, 0] * 1e3, g[:, 1] * 1e3, lw=1.0, label="output γ")
        ax.set_title(title, fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    _save(fig, path)


def fig_training_curves(curves: Mapping[str, Sequence[float]], path: str | Path) -> None:
    """Validation sigma per epoch for each axis."""
    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    for name, values in curves.items():
        ax.semilogy(np.arange(1, len(values) + 1), values, label=name)
    ax.set_xlabel("epoch")
    ax.set_ylabel("validation σ [µm]")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title("ANN training: prediction error on validation trajectories", fontsize=9)
    _save(fig, path)


def _progress(c: Contour, gamma: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Distance to Xi and the arc length of the closest point, unwrapped over a closed contour's seam."""
    d, s = c.project(gamma)
    if c.closed:
        s = np.where(
            np.arange(len(s)) == 0, np.where(s[0] > c.length / 2, s[0] - c.length, s[0]), s
        )  # start at 0, not L
        jumps = np.diff(s)
        s = s - np.concatenate(
            [
                [0.0],
                np.cumsum(
                    np.where(jumps < -c.length / 2, -c.length, 0.0) + np.where(jumps > c.length / 2, c.length, 0.0)
                ),
            ]
        )
    return d, s


TRACE_STYLE = {
    "baseline": ("tab:red", "non-optimised"),
    "kinematic": ("tab:orange", "kinematic time-optimal"),
    "stage1": ("tab:blue", "stage 1 only"),
    "optimised": ("tab:green", "optimised (stage 2)"),
}


def fig_xy_detail(
    c: Contour,
    outputs: Mapping[str, NDArray[np.float64]],
    tolerance_m: float,
    title: str,
    path: str | Path,
    half_width_m: float = 4e-4,
    centre_m: NDArray[np.float64] | None = None,
) -> None:
    """Fig. 2.8 / 2.9: the outputs on the twin in the plane, and a detail at ``centre_m`` (default:
    where the baseline strays most)."""
    span = np.ptp(c.vertices, axis=0)
    if span[0] > 2.5 * span[1]:  # a long flat part (the airfoil): the whole of it above, the detail below
        fig, (ax, det) = plt.subplots(2, 1, figsize=(9, 8.2), gridspec_kw={"height_ratios": [1, 2.2]})
    else:
        fig, (ax, det) = plt.subplots(1, 2, figsize=(10, 5.0))
    if centre_m is None:
        worst = (
            outputs["baseline"][np.argmax(c.distance(outputs["baseline"]))] if "baseline" in outputs else c.vertices[0]
        )
        _, s_w = c.project(worst[None, :])
        centre = c.point_at(s_w)[0]
    else:
        centre = np.asarray(centre_m, dtype=float)
    for a in (ax, det):
        _outline(a, c, color="k", lw=0.8, label="target Ξ")
        for kind, g in outputs.items():
            col, lab = TRACE_STYLE.get(kind, ("gray", kind))
            a.plot(g[:, 0] * 1e3, g[:, 1] * 1e3, color=col, lw=1.0, label=lab)
        a.set_aspect("equal")
        a.set_xlabel("x [mm]")
        a.set_ylabel("y [mm]")
    # the tolerance band: the contour's samples with circles of radius mu would clutter; draw
    # offset copies of the contour along its normals instead
    s = np.linspace(0.0, c.length, 4000)
    p, t = c.point_at(s), c.tangent_at(s)
    n = np.column_stack([-t[:, 1], t[:, 0]])
    for sign in (-1, 1):
        q = p + sign * tolerance_m * n
        det.plot(q[:, 0] * 1e3, q[:, 1] * 1e3, color="k", lw=0.5, ls=":")
    det.set_xlim((centre[0] - half_width_m) * 1e3, (centre[0] + half_width_m) * 1e3)
    det.set_ylim((centre[1] - half_width_m) * 1e3, (centre[1] + half_width_m) * 1e3)
    det.set_title(f"detail: ±{tolerance_m * 1e6:.0f} µm band (dotted)", fontsize=9)
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=len(labels), frameon=False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 0.96))
    _save(fig, path)


def fig_deviation_speed(
    c: Contour, outputs: Mapping[str, NDArray[np.float64]], rate_hz: float, title: str, path: str | Path
) -> None:
    """Fig. 2.10: deviation from Xi and the output's speed |d gamma/dt| against the progress s (the arc
    length of the closest point of Xi; the projected speed ds/dt jumps wherever the output cuts a
    corner and its closest point changes segment, so the speed itself is drawn)."""
    fig, (top, bot) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for kind, g in outputs.items():
        col, lab = TRACE_STYLE.get(kind, ("gray", kind))
        d, s = _progress(c, g)
        top.plot(s * 1e3, d * 1e6, color=col, lw=0.9, label=lab)
        speed = np.linalg.norm(np.diff(g, axis=0), axis=1) * rate_hz
        bot.plot(s[1:] * 1e3, speed * 1e3, color=col, lw=0.9, label=lab)
    top.set_ylabel("deviation [µm]")
    top.set_yscale("log")
    top.grid(alpha=0.3, which="both")
    top.legend(fontsize=7)
    top.set_title(title, fontsize=9)
    bot.set_ylabel("speed |dγ/dt| [mm/s]")
    bot.set_xlabel("progress s [mm]")
    bot.grid(alpha=0.3)
    _save(fig, path)


TRACE_KINDS = ("baseline", "stage1", "optimised")  # the outputs Figs 2.8-2.10 draw, in drawing order


def _trace_outputs(npz: Mapping[str, NDArray[np.float64]], shape: str) -> dict[str, NDArray[np.float64]]:
    return {k: npz[f"{shape}/{k}/gamma"] for k in TRACE_KINDS if f"{shape}/{k}/gamma" in npz}


def figs_on_the_twin(
    contours: Mapping[str, Contour],
    letter_r: Mapping[str, NDArray[np.float64]],
    a_letter: float,
    airfoil: Mapping[str, NDArray[np.float64]],
    a_airfoil: float,
    tolerance_m: float,
    rate_hz: float,
    folder: Path,
) -> list[str]:
    """Figs 2.8, 2.9 and 2.10 from the traces ``ch2_results`` wrote (``letter_r``: its arrays at
    ``a_letter``, ``airfoil``: at ``a_airfoil``): letter r's outputs in the plane with a detail where
    the non-optimised input strays most (2.8), the airfoil's with a detail at its trailing edge, the
    largest x (2.9), and their deviation and speed against progress (2.10a, 2.10b).  A shape whose
    optimised output is not in its arrays is not drawn.  Returns the names of the files written in
    ``folder``."""
    written = []
    if "letter_r/optimised/gamma" in letter_r:
        c, outs = contours["letter_r"], _trace_outputs(letter_r, "letter_r")
        title = f"letter r, a_max {a_letter:g} m/s², on the twin"
        fig_xy_detail(c, outs, tolerance_m, f"Fig. 2.8: {title}", folder / "fig_2_8_letter_r.png")
        fig_deviation_speed(c, outs, rate_hz, f"Fig. 2.10a: {title}", folder / "fig_2_10a_letter_r.png")
        written += ["fig_2_8_letter_r.png", "fig_2_10a_letter_r.png"]
    if "airfoil/optimised/gamma" in airfoil:
        c, outs = contours["airfoil"], _trace_outputs(airfoil, "airfoil")
        te = c.vertices[np.argmax(c.vertices[:, 0])]  # the trailing edge: the largest x
        title = f"airfoil, a_max {a_airfoil:g} m/s², on the twin"
        detail = f"Fig. 2.9: {title}; detail at the trailing edge ({te[0] * 1e3:.1f}, {te[1] * 1e3:.1f}) mm"
        fig_xy_detail(c, outs, tolerance_m, detail, folder / "fig_2_9_airfoil.png", centre_m=te)
        fig_deviation_speed(c, outs, rate_hz, f"Fig. 2.10b: {title}", folder / "fig_2_10b_airfoil.png")
        written += ["fig_2_9_airfoil.png", "fig_2_10b_airfoil.png"]
    return written


def fig_ann_sigma(sweep: Sequence[float], sigmas_um: Mapping[str, Sequence[float]], ann: str, path: str | Path) -> None:
    """Fig. 2.6 over the a_max sweep: the ANN's prediction sigma on the optimised inputs, per group."""
    fig, ax = plt.subplots(figsize=(6, 3.8))
    for group, sig in sigmas_um.items():
        if not all(np.isnan(sig)):
            ax.plot(sweep, sig, marker="o", label=group)
    ax.set_xscale("log")
    ax.set_xlabel("a_max [m/s²]")
    ax.set_ylabel("ANN prediction σ on the optimised input [µm]")
    ax.set_title(f"Fig. 2.6: ANN `{ann}` against the twin (both axes pooled)", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    _save(fig, path)


def fig_horizon(
    groups: Mapping[str, Sequence[Mapping[str, Any]]], n_points: int, tolerance_m: float, a_max: float, path: str | Path
) -> None:
    """Fig. 2.12: trajectory and computation time of the receding-horizon stage 1 over the horizon H,
    relative to the one-shot solve (H = N); from ``horizon_study.json``'s groups."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    for g, rows in groups.items():
        hs_ = [r["H"] for r in rows]
        a1.plot(hs_, [r["T_rel"] for r in rows], marker="o", label=g)
        a2.plot(hs_, [r["solve_rel"] for r in rows], marker="o", label=g)
    for ax, lab in ((a1, "trajectory time / one-shot"), (a2, "computation time / one-shot")):
        ax.set_xscale("log", base=2)
        ax.set_xlabel("horizon H [points]")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    a1.set_title(f"Fig. 2.12: stage 1, N = {n_points}, ±{tolerance_m * 1e6:.0f} µm, a_max {a_max:g} m/s²", fontsize=9)
    _save(fig, path)


def fig_tradeoff(
    points: Mapping[str, Sequence[Mapping[str, Any]]],
    curves: Mapping[str, Mapping[str, Sequence[float]]],
    path: str | Path,
) -> None:
    """Fig. 2.11: L2 on the twin against T per group (optimised, stage 1, kinematic, and the
    non-optimised curve), and T against a_max; from ``ch2_tradeoff.json``'s points and curves."""
    groups = [g for g in points if points[g]]
    fig, axes = plt.subplots(2, len(groups), figsize=(5.2 * len(groups), 7.5), squeeze=False)
    for j, g in enumerate(groups):
        rows = points[g]
        ax = axes[0, j]
        if g in curves:
            ax.loglog(
                curves[g]["T_s"],
                curves[g]["L2_um"],
                color=TRACE_STYLE["baseline"][0],
                marker=".",
                label="non-optimised (twin)",
            )
        t = [r["T_s"] for r in rows]
        for kind in ("optimised", "stage1"):
            col, lab = TRACE_STYLE[kind]
            ax.loglog(t, [r[f"L2_{kind}_um"] for r in rows], color=col, marker="o", label=f"{lab} (twin)")
        if all("L2_predicted_um" in r for r in rows):
            ax.loglog(
                t,
                [r["L2_predicted_um"] for r in rows],
                color=TRACE_STYLE["optimised"][0],
                ls="--",
                marker="x",
                label="optimised (ANN prediction)",
            )
        col, lab = TRACE_STYLE["kinematic"]
        ax.loglog(
            [r["T_kinematic_s"] for r in rows],
            [r["L2_kinematic_um"] for r in rows],
            color=col,
            marker="s",
            label=f"{lab} (twin)",
        )
        ax.set_xlabel("trajectory time T [s]")
        ax.set_ylabel("L2 deviation [µm]")
        ax.set_title(f"Fig. 2.11: {g}", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
        ax2 = axes[1, j]
        ax2.loglog([r["a_max"] for r in rows], t, marker="o", color=TRACE_STYLE["optimised"][0], label="optimised")
        ax2.loglog(
            [r["a_max"] for r in rows],
            [r["T_kinematic_s"] for r in rows],
            marker="s",
            color=TRACE_STYLE["kinematic"][0],
            label="kinematic time-optimal",
        )
        ax2.set_xlabel("a_max [m/s²]")
        ax2.set_ylabel("T [s]")
        ax2.grid(alpha=0.3, which="both")
        ax2.legend(fontsize=7)
    _save(fig, path)


def training_sample(logs: Sequence[Trajectory], count: int) -> list[Trajectory]:
    """Fig. 2.5's sample of ``logs``: the first ``count - 1`` random trajectories and one spiral (a
    regular shape when there is no spiral), at most ``count`` in all."""
    rand = [t for t in logs if t.meta["source"] == "random"]
    spirals = [t for t in logs if t.meta["shape"].startswith("spiral")]
    regular = [t for t in logs if t.meta["source"] == "regular"]
    picked = rand[: max(count - 1, 0)]
    picked += spirals[:1] or regular[:1]
    return picked[:count]
