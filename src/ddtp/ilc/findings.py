"""The OB-ILC campaigns read back: per run the rms before and after, and the thesis's two findings of
Sec. 3.6 tested on the seeds of the process noise (:mod:`ddtp.ilc.seeds`).

A campaign's *summary* is the mapping a campaign writes beside its arrays
(:func:`ddtp.ilc.summary.summarise_campaign`): ``process``, ``samples``, ``seeds`` and ``runs``, label ->
run, each run with its ``gradient``, ``init``, ``c``, its means (``rms_um``, ``rms_sd_um``, before,
after, ``reduction``), ``status``, the median timings and ``per_seed`` (each seed's own ``rms_um``).

- :func:`lm_beats_nl1`: "LM gradients converge faster and lower than NL1 gradients" (Sec. 3.6), the
  rms after the iterations every seed of both runs reached, LM against NL1 at the same start and c, in
  every campaign where both ran ("faster" is not tested);
- :func:`best_c_in_range`: "c between 0.3 and 0.6 is best" (Fig. 3.9), per gradient model and start of
  the step-size campaign, after each of Fig. 3.9's iteration counts (:func:`stepsize_counts`);
- :func:`campaign_rows`: the campaigns' table, every run of every campaign beside the thesis's numbers;
  :func:`campaigns_table`: the table, both findings and what its report shows; :func:`figure_marks`:
  what the campaigns' figures mark beside the runs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ddtp.ilc.seeds import Comparison, RateVerdict, SeedSummary, best_rate, compare, finding, sample_sd, summarise
from ddtp.reports import fmt

Run = Mapping[str, Any]
Summary = Mapping[str, Any]

INIT_LABELS = {
    "constant_speed": "non-optimised",
    "stage1": "stage 1",
    "stage2_nl1": "stage 2 (NL1)",
    "stage2_nl2": "stage 2 (NL2)",
}
THESIS_TWIN = {  # our initialisation -> its key in the thesis's experimental results (Fig. 3.11)
    "constant_speed": "non_optimized",
    "stage1": "first_stage",
    "stage2_nl1": "second_stage_nl1",
    "stage2_nl2": "second_stage_nl2",
}
AFTER = 9  # the thesis's experiments report the rms after nine iterations


def init_label(init: str) -> str:
    """An initialisation as the tables and figures name it (``stage1`` -> "stage 1")."""
    return INIT_LABELS.get(init, init)


def seeds_of(run: Run) -> SeedSummary:
    """One run's rms per seed and trial, from its summary."""
    return summarise([p["rms_um"] for p in run["per_seed"]])


def reached(*runs: Run) -> int:
    """The iterations every seed of these runs reached (a seed whose QP failed stops early)."""
    return int(min(seeds_of(r).trials.min() for r in runs)) - 1


def stepsize_counts(runs: Sequence[Run]) -> list[int]:
    """Fig. 3.9's iteration counts: 10 and the last that every seed reached (only that where it is below 10)."""
    last = reached(*runs)
    return sorted({min(10, last), last})


def record(cmp: Comparison) -> dict[str, Any]:
    """A comparison for the metrics file (an interval without end, for one seed, as null: JSON has no inf)."""
    return {k: (v if not isinstance(v, float) or np.isfinite(v) else None) for k, v in dataclasses.asdict(cmp).items()}


@dataclass(frozen=True)
class ModelPair:
    """LM against NL1 at one start and c of one campaign, after ``iterations`` (``comparison``: a = LM)."""

    campaign: str
    init: str
    c: float
    iterations: int
    comparison: Comparison


def lm_beats_nl1(data: Mapping[str, Summary]) -> list[ModelPair]:
    """Every (campaign, start, c) where both LM and NL1 ran, LM (a) against NL1 (b) on the same seeds,
    after the iterations every seed of both reached; campaigns and runs in their order."""
    pairs = []
    for name, m in data.items():
        by = {(r["init"], r["c"], r["gradient"]): r for r in m["runs"].values()}
        for (init, c, g), lm in by.items():
            nl1 = by.get((init, c, "NL1"))
            if g == "LM" and nl1 is not None:
                k = reached(lm, nl1)
                pairs.append(ModelPair(name, init, c, k, compare(seeds_of(lm).at(k), seeds_of(nl1).at(k))))
    return pairs


def best_c_in_range(runs: Sequence[Run], lo: float, hi: float) -> dict[tuple[str, str], dict[int, RateVerdict]]:
    """(gradient, start) -> iteration count (:func:`stepsize_counts`) -> the best c inside ``[lo, hi]``
    against the best outside it (:func:`ddtp.ilc.seeds.best_rate`), for each group of ``runs`` (those of
    a step-size campaign) that has a c in the range."""
    groups: dict[tuple[str, str], list[Run]] = {}
    for r in runs:
        groups.setdefault((r["gradient"], r["init"]), []).append(r)
    return {
        key: {k: best_rate([r["c"] for r in rs], [seeds_of(r).at(k) for r in rs], lo, hi) for k in stepsize_counts(rs)}
        for key, rs in groups.items()
        if any(lo - 1e-12 <= r["c"] <= hi + 1e-12 for r in rs)
    }


NOT_TESTED = "not tested (no c in the range)"


@dataclass(frozen=True)
class Findings:
    """The two findings of Sec. 3.6 tested: ``models`` (None: no campaign ran both LM and NL1) and
    ``rates`` (None: no step-size campaign), each with its verdict (:func:`ddtp.ilc.seeds.finding`)."""

    models: list[ModelPair] | None
    models_verdict: str | None
    rates: dict[tuple[str, str], dict[int, RateVerdict]] | None
    rates_verdict: str | None
    best_c: tuple[float, float]

    def metrics(self) -> dict[str, Any]:
        """Both findings for the metrics file (only those tested)."""
        out: dict[str, Any] = {}
        if self.models is not None:
            out["lm_beats_nl1"] = {
                "verdict": self.models_verdict,
                "comparisons": [
                    {
                        "campaign": p.campaign,
                        "init": p.init,
                        "c": p.c,
                        "iterations": p.iterations,
                        **record(p.comparison),
                        "lm": p.comparison.verdict,
                    }
                    for p in self.models
                ],
            }
        if self.rates is not None:
            out["best_c_in_range"] = {
                "verdict": self.rates_verdict,
                "range": list(self.best_c),
                "groups": [
                    {
                        "gradient": g,
                        "init": init,
                        "counts": {
                            str(k): {
                                "best_c": t.best_c,
                                "inside_c": t.inside_c,
                                "outside_c": t.outside_c,
                                **(record(t.comparison) if t.comparison else {}),
                                "range": t.verdict,
                            }
                            for k, t in tests.items()
                        },
                    }
                    for (g, init), tests in self.rates.items()
                ],
            }
        return out


def assess_findings(data: Mapping[str, Summary], best_c: Sequence[float], stepsize: str = "sim_stepsize") -> Findings:
    """Both findings on the campaigns ``data`` (name -> summary): :func:`lm_beats_nl1` on every campaign,
    :func:`best_c_in_range` on the campaign ``stepsize`` (when it ran) for ``best_c`` = (lo, hi)."""
    lo, hi = best_c
    pairs = lm_beats_nl1(data)
    models = pairs or None
    models_verdict = finding([p.comparison.verdict for p in pairs]) if pairs else None
    rates, rates_verdict = None, None
    if stepsize in data:
        rates = best_c_in_range(list(data[stepsize]["runs"].values()), lo, hi)
        verdicts = [t.verdict for tests in rates.values() for t in tests.values()]
        rates_verdict = finding(verdicts) if verdicts else NOT_TESTED
    return Findings(models, models_verdict, rates, rates_verdict, (lo, hi))


def thesis_values(campaign: str, init: str, thesis: Mapping[str, Any]) -> list[float | None]:
    """The thesis's rms (before, after nine iterations) [µm] for a run, where it gives them: the twin's
    four starts (Fig. 3.11) and, in simulation, the stage-1 and stage-2 (NL1) starts of Fig. 3.4.
    ``thesis``: its Chapter 3 headlines (``thesis_results.yaml``)."""
    ex = thesis["experimental_letter_r_0783s"]
    values = ex.get(THESIS_TWIN.get(init, ""), [None, None]) if campaign == "twin_inits" else [None, None]
    if campaign.startswith("sim") and init == "stage1":
        values = [thesis["sim_initial_rms_um"]["lm_time_optimal"], None]
    if campaign.startswith("sim") and init == "stage2_nl1":
        values = [thesis["sim_initial_rms_um"]["nl1_second_stage"], None]
    return values


def campaign_rows(data: Mapping[str, Summary], thesis: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The campaigns' table: per run of every campaign, the rms before, after :data:`AFTER` iterations
    and after the last (mean and sd over the seeds), the reduction, the thesis's values, the median
    Jacobian and QP times [ms]."""
    rows = []
    for name, m in data.items():
        for r in m["runs"].values():
            rms = r["rms_um"]
            seeds = seeds_of(r)
            after9 = seeds.at(AFTER) if len(rms) > AFTER else None
            th = thesis_values(name, r["init"], thesis)
            rows.append(
                {
                    "campaign": name,
                    "process": m["process"],
                    "N": m["samples"],
                    "gradient": r["gradient"],
                    "init": init_label(r["init"]),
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
                    "thesis_before_um": th[0],
                    "thesis_after_9_um": th[1],
                    "jacobian_ms": (r["jacobian_s_median"] or 0) * 1e3,
                    "qp_ms": (r["qp_s_median"] or 0) * 1e3,
                }
            )
    return rows


def twin_reduction_after_9(rows: Sequence[Mapping[str, Any]]) -> float | None:
    """rms before over rms after nine iterations of the twin's non-optimised start (the thesis's
    305.6 -> 13.0 µm), None where the twin campaign did not run that far."""
    ns = [r for r in rows if r["campaign"] == "twin_inits" and r["init"] == INIT_LABELS["constant_speed"]]
    return ns[0]["rms_before_um"] / ns[0]["rms_after_9_um"] if ns and ns[0]["rms_after_9_um"] else None


def pm(mean: float | None, sd: float | None) -> str:
    """A table cell "mean ± sd" [µm] (an en dash where there is no mean)."""
    return "–" if mean is None else f"{fmt(mean, 1)} ± {fmt(sd, 2)}"


def campaign_cells(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """:func:`campaign_rows` as table cells: c as ``%g``, the rms values as :func:`pm`, the reduction to
    one decimal (``rms_before``, ``rms_after_9``, ``rms_after``; the other cells as they are)."""
    return [
        {
            **r,
            "c": f"{r['c']:g}",
            "rms_before": pm(r["rms_before_um"], r["rms_before_sd_um"]),
            "rms_after_9": pm(r["rms_after_9_um"], r["rms_after_9_sd_um"]),
            "rms_after": pm(r["rms_after_um"], r["rms_after_sd_um"]),
            "reduction": f"{r['reduction']:.1f}",
        }
        for r in rows
    ]


def seed_counts(data: Mapping[str, Summary]) -> list[str]:
    """The campaigns' numbers of seeds, each once, sorted (as text)."""
    return sorted({str(len(m["seeds"])) for m in data.values()})


def twin_marks(thesis: Mapping[str, Any]) -> dict[str, tuple[float, float]]:
    """Fig. 3.11's thesis markers: each start's label -> the thesis's rms (before, after nine iterations) [µm]."""
    ex = thesis["experimental_letter_r_0783s"]
    return {f"{INIT_LABELS[i]}": tuple(ex[t]) for i, t in THESIS_TWIN.items()}


def stepsize_after(
    data: Mapping[str, Summary], stepsize: str = "sim_stepsize"
) -> dict[int, tuple[list[float], list[float]]]:
    """Fig. 3.9: for each of :func:`stepsize_counts`, the mean and the sd over the seeds of the rms after
    that many iterations, one per run of the campaign ``stepsize`` in its order (none where it did not run)."""
    if stepsize not in data:
        return {}
    runs = list(data[stepsize]["runs"].values())
    at = {k: [seeds_of(r).at(k) for r in runs] for k in stepsize_counts(runs)}
    return {k: ([float(v.mean()) for v in vals], [sample_sd(v) for v in vals]) for k, vals in at.items()}


def figure_marks(data: Mapping[str, Summary], thesis: Mapping[str, Any]) -> dict[str, Any]:
    """What the campaigns' figures mark beside the runs (the keyword arguments of
    :func:`ddtp.plotting.chapter3.ilc_campaign_figures`): the starts' legend names, Fig. 3.11's thesis
    markers (:func:`twin_marks`), Fig. 3.9's rms after (:func:`stepsize_after`) and the iteration the
    thesis's experiments report (:data:`AFTER`)."""
    return {
        "init_labels": INIT_LABELS,
        "twin_marks": twin_marks(thesis),
        "stepsize_after": stepsize_after(data),
        "mark_iteration": AFTER,
    }


@dataclass(frozen=True)
class CampaignsTable:
    """The campaigns' table (:func:`campaigns_table`): its rows (:func:`campaign_rows`), the findings
    (:func:`assess_findings`), the campaigns' seed counts (:func:`seed_counts`) and the twin's
    non-optimised reduction after nine iterations (:func:`twin_reduction_after_9`)."""

    rows: list[dict[str, Any]]
    findings: Findings
    seed_counts: list[str]
    twin_reduction_after_9: float | None

    def metrics(self) -> dict[str, Any]:
        """For the metrics file: ``rows``, ``findings`` (:meth:`Findings.metrics`) and the reduction."""
        return {
            "rows": self.rows,
            "findings": self.findings.metrics(),
            "twin_non_optimised_reduction_after_9": self.twin_reduction_after_9,
        }

    def logged(self) -> dict[str, float]:
        """For the run: the number of ``runs`` and the twin's reduction (where it ran that far)."""
        out: dict[str, float] = {"runs": len(self.rows)}
        if self.twin_reduction_after_9:
            out["twin_non_optimised_reduction_after_9"] = self.twin_reduction_after_9
        return out

    def context(self) -> dict[str, Any]:
        """The table's part of ``ilc_campaigns.md.j2``: seed counts, findings, the start's label, the cells."""
        return {
            "seed_counts": self.seed_counts,
            "findings": self.findings,
            "label": init_label,
            "rows": campaign_cells(self.rows),
        }


def campaigns_table(data: Mapping[str, Summary], thesis: Mapping[str, Any]) -> CampaignsTable:
    """The campaigns ``data`` (name -> summary) against the thesis's Chapter 3 headlines ``thesis``:
    every run beside its numbers, and both findings tested with its best range of c."""
    rows = campaign_rows(data, thesis)
    findings = assess_findings(data, thesis["best_step_size_c"])
    return CampaignsTable(rows, findings, seed_counts(data), twin_reduction_after_9(rows))
