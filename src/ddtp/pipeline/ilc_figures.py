"""Stage ``ilc_figures``: Figs 3.3-3.9, 3.11, 3.12 and the campaigns' table, beside the thesis.

Reads the campaigns of ``ilc_campaign`` (``<ilc_dir>/<campaign>.npz``, every campaign of
``ilc.campaigns``) and writes the figures and
``<tables_dir>/ilc_campaigns.md`` / ``.csv``: per run, the rms before, after 9 iterations (the
thesis's experimental count) and after the last, mean ± sd over the seeds of the process noise,
beside the thesis's numbers where it gives them; above the table, the thesis's two findings of
Sec. 3.6 ("LM beats NL1", "c in 0.3–0.6 is best") tested on the seeds (``ddtp.ilc.seeds``).
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

import numpy as np
import pandas as pd

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.ilc.seeds import HIGHER, LOWER, TIE, SeedSummary, best_rate, compare, finding, sample_sd, summarise
from ddtp.io import atomic_path, write_json, write_text
from ddtp.names import ilc_run_label as run_label
from ddtp.plotting.chapter3 import fig_convergence, fig_detail, fig_error_time, fig_stepsize
from ddtp.reports import fmt, load_thesis_results
from ddtp.tracking import stage_run

INIT_LABELS = {
    "constant_speed": "non-optimised",
    "stage1": "stage 1",
    "stage2_nl1": "stage 2 (NL1)",
    "stage2_nl2": "stage 2 (NL2)",
}
THESIS_TWIN = {
    "constant_speed": "non_optimized",
    "stage1": "first_stage",
    "stage2_nl1": "second_stage_nl1",
    "stage2_nl2": "second_stage_nl2",
}
AFTER = 9  # the thesis's experiments report the rms after nine iterations


def _campaign(cfg: Config, ctx: StageContext, name: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    npath = ctx.inp(cfg.paths.ilc_dir) / f"{name}.npz"
    if not npath.is_file():
        raise DataError(npath, f"missing (expected campaign {name!r} written by ilc_campaign)")
    with np.load(npath) as npz:
        arrays = {k: npz[k] for k in npz.files}
    return json.loads(str(arrays.pop("summary_json"))), arrays


def _seeds(run: dict[str, Any]) -> SeedSummary:
    """One run's rms per seed and trial, from its summary (``ilc_campaign``)."""
    return summarise([p["rms_um"] for p in run["per_seed"]])


def _reached(*runs: dict[str, Any]) -> int:
    """The iterations every seed of these runs reached (a seed whose QP failed stops early)."""
    return int(min(_seeds(r).trials.min() for r in runs)) - 1


def _stepsize_counts(runs: list[dict[str, Any]]) -> list[int]:
    """Fig. 3.9's iteration counts: 10 and the last that every seed reached (only that where it is below 10)."""
    last = _reached(*runs)
    return sorted({min(10, last), last})


def _pm(mean: float | None, sd: float | None) -> str:
    return "–" if mean is None else f"{fmt(mean, 1)} ± {fmt(sd, 2)}"


def _record(cmp: Any) -> dict[str, Any]:
    """A comparison for the metrics file (an interval without end, for one seed, as null: JSON has no inf)."""
    return {k: (v if not isinstance(v, float) or np.isfinite(v) else None) for k, v in dataclasses.asdict(cmp).items()}


def _findings(data: dict[str, Any], best_c: list[float]) -> tuple[list[str], dict[str, Any]]:
    """The two findings of Sec. 3.6 tested on the seeds: "LM beats NL1" (the rms after the iterations
    every seed of both runs reached, every campaign and start where both ran; "faster" is not tested)
    and "c in [lo, hi] is best" (Fig. 3.9's counts, per gradient model and start of ``sim_stepsize``)."""
    lines: list[str] = []
    out: dict[str, Any] = {}
    pairs = []
    for name, (m, _) in data.items():
        by = {(r["init"], r["c"], r["gradient"]): r for r in m["runs"].values()}
        for (init, c, g), lm in by.items():
            nl1 = by.get((init, c, "NL1"))
            if g == "LM" and nl1 is not None:
                k = _reached(lm, nl1)
                pairs.append((name, init, c, k, compare(_seeds(lm).at(k), _seeds(nl1).at(k))))
    if pairs:
        verdict = finding([p[-1].verdict for p in pairs])
        lines.append(
            f'- **LM beats NL1** (the thesis: "LM gradients converge faster and lower than NL1 gradients, in simulation '
            f'and experiment"): **{verdict}** here; the rms after the last iteration (lower, not faster), LM vs NL1:'
        )
        for name, init, c, k, cmp in pairs:
            lines.append(
                f"  - {name}, {INIT_LABELS.get(init, init)} start, c = {c:g}, {k} iterations, {cmp.seeds} seeds: "
                f"LM {cmp.a_mean:.1f} ± {cmp.a_sd:.2f}, NL1 {cmp.b_mean:.1f} ± {cmp.b_sd:.2f} µm; "
                f"NL1 − LM {cmp.diff:+.1f} ± {cmp.half_width:.2f} µm: LM {cmp.verdict}"
            )
        out["lm_beats_nl1"] = {
            "verdict": verdict,
            "comparisons": [
                {"campaign": n, "init": i, "c": c, "iterations": k, **_record(cmp), "lm": cmp.verdict}
                for n, i, c, k, cmp in pairs
            ],
        }
    if "sim_stepsize" in data:
        lo, hi = best_c
        groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
        for r in data["sim_stepsize"][0]["runs"].values():
            groups.setdefault((r["gradient"], r["init"]), []).append(r)
        tested = {
            key: {
                k: best_rate([r["c"] for r in runs], [_seeds(r).at(k) for r in runs], lo, hi)
                for k in _stepsize_counts(runs)
            }
            for key, runs in groups.items()
            if any(lo - 1e-12 <= r["c"] <= hi + 1e-12 for r in runs)
        }
        verdicts = [t.verdict for tests in tested.values() for t in tests.values()]
        verdict = finding(verdicts) if verdicts else "not tested (no c in the range)"
        lines.append(
            f'- **c in {lo:g}–{hi:g} is best** (Fig. 3.9: "fast decreases in the error without compromising the value at '
            f'a steady state"): **{verdict}** here; the best c inside the range against the best outside it:'
        )
        for (g, init), tests in tested.items():
            for k, t in tests.items():
                head = f"  - {g}, {INIT_LABELS.get(init, init)} start, after {k} iterations"
                if t.comparison is None:
                    lines.append(f"{head}: every c lies in the range (best {t.best_c:g}), nothing to compare it with")
                    continue
                cmp = t.comparison
                lines.append(
                    f"{head}, {cmp.seeds} seeds: c = {t.inside_c:g} {cmp.a_mean:.1f} ± {cmp.a_sd:.2f}, "
                    f"c = {t.outside_c:g} {cmp.b_mean:.1f} ± {cmp.b_sd:.2f} µm (best of all c = {t.best_c:g}); "
                    f"outside − inside {cmp.diff:+.1f} ± {cmp.half_width:.2f} µm: "
                    + {LOWER: "the range's best is lower", HIGHER: f"c = {t.outside_c:g} is lower", TIE: TIE}[
                        cmp.verdict
                    ]
                )
        out["best_c_in_range"] = {
            "verdict": verdict,
            "range": [lo, hi],
            "groups": [
                {
                    "gradient": g,
                    "init": init,
                    "counts": {
                        str(k): {
                            "best_c": t.best_c,
                            "inside_c": t.inside_c,
                            "outside_c": t.outside_c,
                            **(_record(t.comparison) if t.comparison else {}),
                            "range": t.verdict,
                        }
                        for k, t in tests.items()
                    },
                }
                for (g, init), tests in tested.items()
            ],
        }
    return lines, out


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ic = cfg.ilc
    rate = float(cfg.plant.input_rate_hz)
    th = load_thesis_results(ctx.inp(cfg.paths.thesis_results))["chapter_3_headlines"]
    figs = ctx.out(cfg.paths.figures_dir)
    c0 = ic.settings.c
    data = {name: _campaign(cfg, ctx, name) for name in ic.campaigns}
    written: list[str] = []

    def curves(name: str, label_of: Any) -> dict[str, list[float]]:
        """The runs' rms per iteration, mean over the seeds."""
        m, _ = data[name]
        return {label_of(r): r["rms_um"] for r in m["runs"].values()}

    def spreads(name: str, label_of: Any) -> dict[str, list[float]]:
        """The seeds' standard deviation around :func:`curves`."""
        m, _ = data[name]
        return {label_of(r): r["rms_sd_um"] for r in m["runs"].values()}

    def over(m: dict[str, Any]) -> str:
        return f"mean ± sd over {len(m['seeds'])} seeds"

    def fig(name: str) -> Any:
        written.append(name)
        return figs / name

    n_main = int(round(ic.durations_s["main"] * rate)) + 1
    n_short = int(round(ic.durations_s["short"] * rate)) + 1
    if "sim_models" in data:
        by_model = lambda r: f"{r['gradient']} gradients"  # noqa: E731
        m, a = data["sim_models"]
        fig_convergence(
            curves("sim_models", by_model),
            f"Fig. 3.3 (simulation, NL2 true): non-optimised start, c = {c0:g}, N = {n_main}; {over(m)}",
            fig("fig_3_3_sim_models.png"),
            spread=spreads("sim_models", by_model),
        )
        for g, fname, num in (("lm", "fig_3_5_sim_error_lm.png", "3.5"), ("nl1", "fig_3_6_sim_error_nl1.png", "3.6")):
            lab = run_label(g, "constant_speed", c0)
            if f"{lab}/y_last" in a:
                xi = a["constant_speed/target"]
                k = int(np.sum(np.isfinite(a[f"{lab}/rms_um"][0]))) - 1  # the first seed's, whose outputs these are
                fig_error_time(
                    rate,
                    {
                        "before": np.linalg.norm(a[f"{lab}/y_first"] - xi, axis=1) * 1e6,
                        f"after {k} iterations": np.linalg.norm(a[f"{lab}/y_last"] - xi, axis=1) * 1e6,
                    },
                    f"Fig. {num}: error vs time, {m['runs'][lab]['gradient']} gradients (simulation, seed {m['seeds'][0]})",
                    fig(fname),
                )
        lab_lm, lab_nl1 = run_label("lm", "constant_speed", c0), run_label("nl1", "constant_speed", c0)
        if f"{lab_lm}/y_last" in a:
            outs = {"before": a[f"{lab_lm}/y_first"], "after, LM": a[f"{lab_lm}/y_last"]}
            if f"{lab_nl1}/y_last" in a:
                outs["after, NL1"] = a[f"{lab_nl1}/y_last"]
            fig_detail(a["constant_speed/target"], outs, 20.0, fig("fig_3_7_sim_detail.png"))
    if "sim_inits" in data:
        sim0 = th["sim_initial_rms_um"]
        by_start = lambda r: f"{r['gradient']}, {INIT_LABELS[r['init']]} start"  # noqa: E731
        fig_convergence(
            curves("sim_inits", by_start),
            f"Fig. 3.4 (simulation): two starts per model, c = {c0:g}; thesis starts: "
            f"{sim0['lm_time_optimal']:g} (stage 1), {sim0['nl1_second_stage']:g} µm (stage 2); "
            f"{over(data['sim_inits'][0])}",
            fig("fig_3_4_sim_inits.png"),
            spread=spreads("sim_inits", by_start),
        )
    if "sim_stepsize" in data:
        m, a = data["sim_stepsize"]
        runs = list(m["runs"].values())
        shown = [r for r in runs if any(abs(r["c"] - c) < 1e-9 for c in th["step_sizes_shown"])]
        fig_convergence(
            {f"c = {r['c']:g}": r["rms_um"] for r in shown},
            f"Fig. 3.8 (simulation): step size η_k = η_0 k^-c, LM, stage-1 start; {over(m)}",
            fig("fig_3_8_sim_stepsize.png"),
            spread={f"c = {r['c']:g}": r["rms_sd_um"] for r in shown},
        )
        cs = [r["c"] for r in runs]
        at = {k: [_seeds(r).at(k) for r in runs] for k in _stepsize_counts(runs)}
        fig_stepsize(
            cs,
            {f"after {k} iterations": [float(v.mean()) for v in vals] for k, vals in at.items()},
            th["best_step_size_c"],
            fig("fig_3_9_sim_stepsize_c.png"),
            spread={f"after {k} iterations": [sample_sd(v) for v in vals] for k, vals in at.items()},
        )
    if "twin_inits" in data:
        ex = th["experimental_letter_r_0783s"]
        marks = {f"{INIT_LABELS[i]}": tuple(ex[t]) for i, t in THESIS_TWIN.items()}
        fig_convergence(
            curves("twin_inits", lambda r: INIT_LABELS[r["init"]]),
            f"Fig. 3.11 (twin): LM gradients, c = {c0:g}, letter r in {(n_main - 1) / rate:.4f} s; "
            f"{over(data['twin_inits'][0])}",
            fig("fig_3_11_twin_inits.png"),
            marks,
            mark_iteration=AFTER,
            spread=spreads("twin_inits", lambda r: INIT_LABELS[r["init"]]),
        )
    if "twin_models" in data:
        fig_convergence(
            curves("twin_models", lambda r: f"{r['gradient']} gradients"),
            f"Fig. 3.12 (twin): gradient models, letter r in {(n_short - 1) / rate:.4f} s; "
            f"{over(data['twin_models'][0])}",
            fig("fig_3_12_twin_models.png"),
            mark_iteration=AFTER,
            spread=spreads("twin_models", lambda r: f"{r['gradient']} gradients"),
        )
    # the table: every run of every campaign
    rows = []
    ex = th["experimental_letter_r_0783s"]
    for name, (m, _) in data.items():
        for r in m["runs"].values():
            rms = r["rms_um"]
            seeds = _seeds(r)
            after9 = seeds.at(AFTER) if len(rms) > AFTER else None
            thesis = ex.get(THESIS_TWIN.get(r["init"], ""), [None, None]) if name == "twin_inits" else [None, None]
            if name.startswith("sim") and r["init"] == "stage1":
                thesis = [th["sim_initial_rms_um"]["lm_time_optimal"], None]
            if name.startswith("sim") and r["init"] == "stage2_nl1":
                thesis = [th["sim_initial_rms_um"]["nl1_second_stage"], None]
            rows.append(
                {
                    "campaign": name,
                    "process": m["process"],
                    "N": m["samples"],
                    "gradient": r["gradient"],
                    "init": INIT_LABELS.get(r["init"], r["init"]),
                    "c": r["c"],
                    "iterations": len(rms) - 1,
                    "seeds": seeds.seeds,
                    "rms_before_um": r["rms_before_um"],
                    "rms_before_sd_um": r["rms_before_sd_um"],
                    "rms_after_9_um": float(after9.mean()) if after9 is not None else None,
                    "rms_after_9_sd_um": sample_sd(after9) if after9 is not None else None,
                    "rms_after_um": r["rms_after_um"],
                    "rms_after_sd_um": r["rms_after_sd_um"],
                    "reduction": r["reduction"],
                    "status": r["status"],
                    "thesis_before_um": thesis[0],
                    "thesis_after_9_um": thesis[1],
                    "jacobian_ms": (r["jacobian_s_median"] or 0) * 1e3,
                    "qp_ms": (r["qp_s_median"] or 0) * 1e3,
                }
            )
    finding_lines, findings = _findings(data, th["best_step_size_c"])
    tables = ctx.out(cfg.paths.tables_dir)
    with atomic_path(tables / "ilc_campaigns.csv") as tmp:
        pd.DataFrame(rows).to_csv(tmp, index=False, float_format="%.3f")
    lines = [
        "# Chapter 3: OB-ILC campaigns, rms error [µm] before and after",
        "",
        f"Measured by the `ilc_campaign` stages, profile `{cfg.profile_name}`; target letter r, η_k = η_0 k^-c with "
        f"η_0 = {ic.settings.eta0:g}. rms = sqrt(mean_i ||y(i) − Ξ(i)||²). *nl2*: NL2 with a {ic.processes['nl2'].disturbance_um:g} µm",
        "non-repeating disturbance as the true process (the thesis's simulations); *twin*: the stage twin (its experiments).",
        "The thesis gives rms values only for the experiments (Fig. 3.11, after nine iterations) and the starts of Fig. 3.4.",
        "",
        f"Every run is repeated over the seeds of the process noise ({'/'.join(sorted({str(len(m['seeds'])) for m, _ in data.values()}))} here; seed s is the same noise for every",
        "run of a campaign, so runs compare on the same draws): rms values are the mean ± sd over the seeds, ÷ the ratio of",
        "the means; the timings are medians over every iteration of every seed.",
        "",
        "The thesis's findings, tested on these runs (`ddtp.ilc.seeds`: the 95 % confidence interval of the mean paired",
        "difference, Student's t over the seeds, must exclude zero):",
        "",
        *finding_lines,
        "",
        "| campaign | process | N | gradient | start | c | iter. | seeds | rms before | after 9 | after last | ÷ | thesis before | thesis after 9 | Jacobian ms | QP ms | status |",
        "|" + "---|" * 17,
    ]
    for r in rows:
        lines.append(
            "| "
            + " | ".join(
                [
                    r["campaign"],
                    r["process"],
                    str(r["N"]),
                    r["gradient"],
                    r["init"],
                    f"{r['c']:g}",
                    str(r["iterations"]),
                    str(r["seeds"]),
                    _pm(r["rms_before_um"], r["rms_before_sd_um"]),
                    _pm(r["rms_after_9_um"], r["rms_after_9_sd_um"]),
                    _pm(r["rms_after_um"], r["rms_after_sd_um"]),
                    f"{r['reduction']:.1f}",
                    fmt(r["thesis_before_um"], 1),
                    fmt(r["thesis_after_9_um"], 1),
                    fmt(r["jacobian_ms"], 1),
                    fmt(r["qp_ms"], 1),
                    r["status"],
                ]
            )
            + " |"
        )
    lines.append("")
    write_text(tables / "ilc_campaigns.md", "\n".join(lines))
    twin_ns = [r for r in rows if r["campaign"] == "twin_inits" and r["init"] == INIT_LABELS["constant_speed"]]
    metrics = {
        "figures": written,
        "rows": rows,
        "findings": findings,
        "twin_non_optimised_reduction_after_9": (
            twin_ns[0]["rms_before_um"] / twin_ns[0]["rms_after_9_um"]
            if twin_ns and twin_ns[0]["rms_after_9_um"]
            else None
        ),
    }
    mpath = ctx.out(cfg.paths.metrics_dir) / "ilc_figures.json"
    write_json(mpath, metrics)
    with stage_run(cfg, ctx) as log:
        log.metrics({"figures": len(written), "runs": len(rows)})
        if metrics["twin_non_optimised_reduction_after_9"]:
            log.metrics({"twin_non_optimised_reduction_after_9": metrics["twin_non_optimised_reduction_after_9"]})
        for f in written:
            log.artifact(figs / f, "figures")
        log.artifact(tables / "ilc_campaigns.md", "tables")
        log.artifact(mpath)
    print(
        f"ilc_figures: {len(written)} figures, {len(rows)} runs; twin non-optimised ÷ after 9: "
        f"{metrics['twin_non_optimised_reduction_after_9']}"
    )
    return metrics
