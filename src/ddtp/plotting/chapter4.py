"""Figures of Chapter 4 (PNG, matplotlib, headless): the scene, slopes, q_pos, maps, volume and the survey;
:func:`simulation_figures` and :func:`scene_figures` draw a scene's set from the files its stages wrote."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from ddtp.drone.planning import FreeSpace  # noqa: E402
from ddtp.drone.store import snapshots  # noqa: E402
from ddtp.drone.survey import cell_centres, survey_surfaces  # noqa: E402
from ddtp.drone.terrain import Terrain  # noqa: E402
from ddtp.plotting.chapter3 import save  # noqa: E402

if TYPE_CHECKING:
    from ddtp.drone.evaluation import CameraView, SceneFlights

FloatArray = NDArray[np.float64]
PLANNER_STYLE = {"square_wave": ("tab:blue", "-"), "greedy": ("tab:red", "--"), "receding_horizon": ("tab:green", "-.")}


def fig_scene(
    x: FloatArray, y: FloatArray, h: FloatArray, features: FloatArray, drone_xyz: FloatArray, path: str | Path
) -> None:
    """Fig. 4.1: the scaled terrain, the mapped features on the wall, the drone (not to scale)."""
    fig = plt.figure(figsize=(7.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    step = max(1, len(x) // 120)
    xx, yy = np.meshgrid(x[::step], y[::step])
    ax.plot_surface(xx, yy, h[::step, ::step], cmap="terrain", linewidth=0, antialiased=False, alpha=0.9)
    ax.scatter(
        features[:, 0], features[:, 1], features[:, 2], c=np.arange(len(features)), cmap="tab20", s=18, depthshade=False
    )
    ax.scatter(*drone_xyz, marker="X", s=80, color="k")
    ax.text(*drone_xyz, "  drone", fontsize=8)
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", zlim=(0, max(10.0, float(features[:, 2].max()))))
    ax.set_box_aspect((np.ptp(x), np.ptp(y), 10.0))
    ax.set_title("Fig 4.1: the scaled DEM in the hall and the wall's visual features")
    save(fig, path)


def fig_slopes(slopes: FloatArray, sigma_t: float, path: str | Path) -> None:
    """Fig. 4.4: the slope histogram and the fitted N(0, sigma_t)."""
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    lim = float(np.percentile(np.abs(slopes), 99.5))
    ax.hist(slopes, bins=120, range=(-lim, lim), density=True, color="0.7", label="terrain slopes dh/dx, dh/dy")
    s = np.linspace(-lim, lim, 400)
    ax.plot(
        s,
        np.exp(-0.5 * (s / sigma_t) ** 2) / (sigma_t * np.sqrt(2 * np.pi)),
        "k",
        label=f"N(0, σ_t), σ_t = {sigma_t:.3f}",
    )
    ax.set(xlabel="slope [-]", ylabel="density", title="Fig 4.4: slope distribution")
    ax.legend(fontsize=8)
    save(fig, path)


def _constraints(ax: plt.Axes, no_fly: FloatArray) -> None:
    for x0, x1, y0, y1 in no_fly:
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, hatch="///", edgecolor="darkorange", lw=1.0))


def fig_truth_qpos(
    x: FloatArray,
    y: FloatArray,
    h: FloatArray,
    xs: FloatArray,
    ys: FloatArray,
    q: FloatArray,
    free: FloatArray,
    no_fly: FloatArray,
    paths: Mapping[str, FloatArray],
    z: float,
    path: str | Path,
    yaw: float = 0.0,
) -> None:
    """Fig. 4.5: ground truth height (left); q_pos at z and the yaw, with the planners' paths (right)."""
    fig, axs = plt.subplots(1, 2, figsize=(12.0, 5.0))
    im = axs[0].pcolormesh(x, y, h, cmap="terrain", shading="auto")
    fig.colorbar(im, ax=axs[0], label="height [m]")
    axs[0].set(title="ground truth", xlabel="x [m]", ylabel="y [m]", aspect="equal")
    im = axs[1].pcolormesh(xs, ys, np.where(q > 0, q, np.nan), cmap="viridis_r", shading="auto")
    fig.colorbar(im, ax=axs[1], label="q_pos [1/m]")
    axs[1].contour(xs, ys, free.astype(float), levels=[0.5], colors="k", linewidths=0.8)
    _constraints(axs[1], no_fly)
    for name, p in paths.items():
        c, ls = PLANNER_STYLE.get(name, ("k", ":"))
        axs[1].plot(p[:, 0], p[:, 1], color=c, ls=ls, lw=1.4, label=name.replace("_", " "))
    axs[1].legend(fontsize=8, loc="lower left")
    axs[1].set(
        title=f"quality of fix q_pos at z = {z:g} m, yaw {yaw:g} (black: edge of C_free; hatched: no-fly)",
        xlabel="x [m]",
        ylabel="y [m]",
        aspect="equal",
    )
    save(fig, path)


def fig_maps(
    gx: FloatArray,
    gy: FloatArray,
    snapshots: Mapping[int, Mapping[str, FloatArray]],
    waypoints: FloatArray,
    title: str,
    path: str | Path,
) -> None:
    """Figs 4.6 / 4.7 (simulation), 4.9 / 4.10 (warehouse): uncertainty map (top) and surface reconstruction
    (bottom) after each snapshot step."""
    steps = sorted(snapshots)
    fig, axs = plt.subplots(2, len(steps), figsize=(5.5 * len(steps), 9.0), squeeze=False)
    vmax_sd = max(float(np.percentile(snapshots[s]["sd"], 95)) for s in steps)
    hmin = min(float(snapshots[s]["mean"].min()) for s in steps)
    hmax = max(float(snapshots[s]["mean"].max()) for s in steps)
    for j, s in enumerate(steps):
        im = axs[0, j].pcolormesh(gx, gy, snapshots[s]["sd"], cmap="magma_r", vmin=0, vmax=vmax_sd, shading="auto")
        fig.colorbar(im, ax=axs[0, j], label="σ of height [m]")
        axs[0, j].plot(waypoints[: s + 1, 0], waypoints[: s + 1, 1], "c.-", lw=1, ms=3)
        axs[0, j].set(title=f"uncertainty after {s} steps", aspect="equal", xlabel="x [m]", ylabel="y [m]")
        im = axs[1, j].pcolormesh(gx, gy, snapshots[s]["mean"], cmap="terrain", vmin=hmin, vmax=hmax, shading="auto")
        fig.colorbar(im, ax=axs[1, j], label="height [m]")
        axs[1, j].set(title=f"reconstruction after {s} steps", aspect="equal", xlabel="x [m]", ylabel="y [m]")
    fig.suptitle(title)
    save(fig, path)


def fig_volume(
    curves: Mapping[str, tuple[FloatArray, FloatArray, FloatArray]], v_true: float, path: str | Path
) -> None:
    """Fig. 4.8: volume estimate +- sigma^V vs LiDAR returns fused, one panel per planner (first seed)."""
    fig, axs = plt.subplots(1, len(curves), figsize=(5.0 * len(curves), 3.8), squeeze=False, sharey=True)
    for ax, (name, (n, v, sd)) in zip(axs[0], curves.items()):
        c, _ = PLANNER_STYLE.get(name, ("k", "-"))
        n = np.asarray(n) / 1e3
        ax.fill_between(n, v - sd, v + sd, color=c, alpha=0.25, label="± σ^V")
        ax.plot(n, v, color=c, marker=".", ms=3, label="μ^V")
        ax.axhline(v_true, color="k", lw=0.8, ls="--", label="true V")
        ax.set(title=name.replace("_", " "), xlabel="LiDAR returns fused [10³]", ylabel="volume [m³]")
        ax.set_ylim(v_true * 0.85, v_true * 1.15)
        ax.legend(fontsize=8)
    fig.suptitle("Fig 4.8: volume estimate and its uncertainty along the flight")
    save(fig, path)


def fig_survey(
    x_edges: FloatArray,
    y_edges: FloatArray,
    survey_heights: FloatArray,
    truth_heights: FloatArray,
    y_band: tuple[float, float],
    title: str,
    path: str | Path,
) -> None:
    """Fig. 4.11: the independent survey's surface (its points' mean height per cell), beside the true
    terrain on the same cells (which the thesis, in its warehouse, did not have); Fig. 4.12's band dashed."""
    fig, axs = plt.subplots(1, 2, figsize=(11.0, 4.8), sharey=True)
    finite = survey_heights[np.isfinite(survey_heights)]
    lo, hi = float(min(finite.min(), truth_heights.min())), float(max(finite.max(), truth_heights.max()))
    for ax, h, name in ((axs[0], survey_heights, "independent survey"), (axs[1], truth_heights, "truth")):
        im = ax.pcolormesh(x_edges, y_edges, h, cmap="terrain", vmin=lo, vmax=hi, shading="flat")
        for yb in y_band:
            ax.axhline(yb, color="k", lw=0.8, ls="--")
        ax.set(title=name, aspect="equal", xlabel="x [m]")
    axs[0].set_ylabel("y [m]")
    fig.colorbar(im, ax=axs, label="height [m]")
    fig.suptitle(title)
    save(fig, path)


def fig_survey_heights(
    differences: Mapping[str, FloatArray], y_band: tuple[float, float], title: str, path: str | Path
) -> None:
    """Fig. 4.12: histograms of the height difference between each planner's surface and the independent
    survey at the survey's points with y in ``y_band`` (overlapping, translucent: where they agree the
    colours mix)."""
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    allv = np.concatenate([np.asarray(d) for d in differences.values()])
    lim = float(np.percentile(np.abs(allv), 99.5)) if allv.size else 1.0
    bins = np.linspace(-lim, lim, 81)
    for name, d in differences.items():
        c, _ = PLANNER_STYLE.get(name, ("k", ":"))
        d = np.asarray(d)
        ax.hist(
            d,
            bins=bins,
            color=c,
            alpha=0.45,
            label=f"{name.replace('_', ' ')}: median {np.median(d):+.3f} m, rms {np.sqrt(np.mean(d**2)):.3f} m",
        )
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set(
        xlabel="height of the LiDAR surface − survey [m]",
        ylabel="survey points",
        title=f"{title} ({y_band[0]:g} ≤ y ≤ {y_band[1]:g} m)",
    )
    ax.legend(fontsize=8)
    save(fig, path)


def fig_volume_calibration(z: Mapping[str, Mapping[str, FloatArray]], path: str | Path) -> None:
    """z = (mu^V - V) / sigma^V of every flight over the random halls, one panel per estimator, one row of
    points per planner, on a symmetric-log axis (the thesis estimator's z reach the hundreds); the band
    |z| <= 2 shaded, where 95 % of the flights fall if sigma^V is right."""
    fig, axs = plt.subplots(1, len(z), figsize=(6.0 * len(z), 3.6), squeeze=False, sharey=True)
    for ax, (est, per) in zip(axs[0], z.items()):
        ax.axvspan(-2, 2, color="0.9", zorder=0)
        for k, (name, v) in enumerate(per.items()):
            c, _ = PLANNER_STYLE.get(name, ("k", ":"))
            jitter = np.linspace(-0.15, 0.15, len(v)) if len(v) > 1 else np.zeros(len(v))
            ax.scatter(v, k + jitter, color=c, s=18, label=name.replace("_", " "))
        ax.set_xscale("symlog", linthresh=2.0)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set(title=f"{est} estimator", xlabel="z = (μ^V − V) / σ^V")
        ax.set_yticks(range(len(per)), [n.replace("_", " ") for n in per])
    fig.suptitle("σ^V over random halls: each flight's error in its own σ^V")
    save(fig, path)


def fig_camera_view(
    uv: FloatArray, visible: NDArray[np.bool_], width_px: int, height_px: int, title: str, path: str | Path
) -> None:
    """Fig. 4.2: the image plane of the camera at one pose and the features it detects, P_im of (4.4):
    those in front of it whose projection falls inside the frame."""
    fig, ax = plt.subplots(figsize=(6.4, 0.75 * 6.4 * height_px / width_px + 1.0))
    ax.add_patch(Rectangle((0, 0), width_px, height_px, fill=False, color="k", lw=1.0))
    ax.scatter(uv[visible, 0], uv[visible, 1], s=14, color="tab:red", label=f"detected P_im ({int(visible.sum())})")
    ax.set_xlim(-0.05 * width_px, 1.05 * width_px)
    ax.set_ylim(1.05 * height_px, -0.05 * height_px)  # image rows grow downwards
    ax.set_aspect("equal")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title, fontsize=9)
    save(fig, path)


# ------------------------------------------------------------------- a scene's figures, from its files ----
SIMULATION_MAPS = {  # Figs 4.6 / 4.7 of the first scene (the thesis's simulation)
    "square_wave": "fig_4_6_maps_square_wave.png",
    "greedy": "fig_4_7_maps_greedy.png",
    "receding_horizon": "fig_4_7b_maps_receding_horizon.png",
}
WAREHOUSE_MAPS = {"square_wave": "4_9", "greedy": "4_10", "receding_horizon": "4_10b"}  # Figs 4.9 / 4.10


def maps_figure(index: int, scene: str, planner: str) -> str:
    """The file of a planner's maps: Figs 4.6 / 4.7 for the first scene (the thesis's simulation), 4.9 /
    4.10 for any further one (its warehouse experiment)."""
    if index == 0:
        return SIMULATION_MAPS[planner]
    return f"fig_{WAREHOUSE_MAPS[planner]}_maps_{scene}_{planner}.png"


def simulation_figures(
    folder: Path,
    terrain: Terrain,
    features_g: FloatArray,
    start_xyz: FloatArray,
    view: tuple[FloatArray, NDArray[np.bool_], float],
    camera_px: tuple[int, int],
    free: FreeSpace,
    free_map: NDArray[np.bool_],
    flights: Mapping[str, Mapping[str, FloatArray]],
    seeds: Mapping[str, int],
    v_true: float,
) -> list[Path]:
    """Figs 4.1, 4.2, 4.5 and 4.8 of the first scene into ``folder``: the scene, the camera's image at the
    start (``view``: image coordinates, detected, q_pos; ``camera_px``: width, height), the truth and q_pos
    with C_free (``free_map``) and each planner's waypoints, and mu^V ± sigma^V along each planner's flight
    (``flights``: planner -> its flight file's arrays; ``seeds``: planner -> the seed drawn).  Returns the files."""
    fig_scene(terrain.x_m, terrain.y_m, terrain.heights_m, features_g, start_xyz, folder / "fig_4_1_scene.png")
    uv, vis, q = view
    fig_camera_view(
        uv,
        vis,
        camera_px[0],
        camera_px[1],
        f"Fig. 4.2: the camera's image at the start ({start_xyz[0]:g}, {start_xyz[1]:g}, {start_xyz[2]:g}) m, yaw "
        f"{np.degrees(float(free.yaw)):g}°: q_pos (4.7) = {q:.1f} 1/m",
        folder / "fig_4_2_camera_view.png",
    )
    fig_truth_qpos(
        terrain.x_m,
        terrain.y_m,
        terrain.heights_m,
        free.xs,
        free.ys,
        free.q,
        free_map,
        np.asarray(free.no_fly, dtype=float).reshape(-1, 4),
        {p: f[f"seed{seeds[p]}/waypoints"] for p, f in flights.items()},
        free.z,
        folder / "fig_4_5_truth_qpos.png",
        yaw=free.yaw,
    )
    fig_volume(
        {
            p: (f[f"seed{seeds[p]}/samples"], f[f"seed{seeds[p]}/volume_m3"], f[f"seed{seeds[p]}/volume_sd_m3"])
            for p, f in flights.items()
        },
        v_true,
        folder / "fig_4_8_volume.png",
    )
    return [folder / f"fig_4_{n}.png" for n in ("1_scene", "2_camera_view", "5_truth_qpos", "8_volume")]


def scene_figures(
    folder: Path,
    index: int,
    scene: str,
    terrain: Terrain,
    flights: Mapping[str, Mapping[str, FloatArray]],
    seeds: Mapping[str, int],
    survey_points: FloatArray,
    y_band: tuple[float, float],
    differences: Mapping[str, FloatArray],
) -> list[Path]:
    """Every scene's maps and survey figures into ``folder``: each planner's uncertainty and reconstruction
    at its snapshot steps (:func:`maps_figure`), Fig. 4.11 (the survey's surface beside the truth on the
    map's cells) and Fig. 4.12 (``differences``: the square wave's and greedy's surfaces minus the survey,
    :func:`ddtp.drone.survey.survey_differences`).  Returns the files drawn."""
    shape, drawn = None, []
    for p, f in flights.items():
        snaps = snapshots(f)
        if not snaps:
            continue
        shape = snaps[max(snaps)]["mean"].shape
        _, _, gx, gy = cell_centres(terrain.extent_m, shape)
        title = f"{scene}: {p.replace('_', ' ')} (seed {seeds[p]})"
        drawn.append(folder / maps_figure(index, scene, p))
        fig_maps(gx, gy, snaps, f[f"seed{seeds[p]}/waypoints"], title, drawn[-1])
    if shape is None:
        return drawn
    ex, ey, surveyed, truth = survey_surfaces(terrain, shape, survey_points)
    fig_survey(
        ex,
        ey,
        surveyed,
        truth,
        y_band,
        f"Fig 4.11: {scene}, the independent survey",
        folder / f"fig_4_11_survey_{scene}.png",
    )
    fig_survey_heights(
        {p: differences[p] for p in ("square_wave", "greedy") if p in differences},
        y_band,
        f"Fig 4.12: {scene}, LiDAR surfaces against the survey",
        folder / f"fig_4_12_survey_heights_{scene}.png",
    )
    return [*drawn, folder / f"fig_4_11_survey_{scene}.png", folder / f"fig_4_12_survey_heights_{scene}.png"]


def volume_figures(
    folder: Path, scenes: Sequence[SceneFlights], view: CameraView, y_band: tuple[float, float]
) -> list[Path]:
    """``drone_report``'s figures into ``folder``: :func:`simulation_figures` of the first scene (the
    camera's ``view`` at the start, :func:`ddtp.drone.evaluation.camera_view`), then every scene's
    :func:`scene_figures` (the survey compared in ``y_band``, m), from the scenes' files
    (:func:`ddtp.drone.evaluation.scene_flights`).  Returns the files drawn, in that order."""
    first = scenes[0]
    drawn = simulation_figures(
        folder,
        first.terrain,
        first.files.free["features"],
        view.start_xyz,
        (view.uv, view.detected, view.q_pos),
        view.image_px,
        first.free,
        first.free_map,
        first.files.flights,
        first.seeds,
        first.volume_m3,
    )
    for index, s in enumerate(scenes):
        points = s.files.survey["points"]
        drawn += scene_figures(folder, index, s.name, s.terrain, s.files.flights, s.seeds, points, y_band, s.diffs)
    return drawn
