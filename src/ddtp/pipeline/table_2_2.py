"""Stage ``table_2_2``: Table 2.2 (percent improvement over the non-optimised input of the same
duration, on the twin) from the ``ch2_results`` stages, with the thesis's values beside ours
(:func:`ddtp.optim.scores.table_2_2_rows`), and the retraining cycle's prediction σ per generation
(:func:`ddtp.optim.scores.retraining_sigma_rows`: generation k on the training shapes it optimised,
``retrain_inputs@gen<k+1>``, run on the twin, not yet trained on; the last on the test shapes)."""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.io import read_json, write_json, write_text
from ddtp.names import a_max_tag as tag
from ddtp.optim.scores import retraining_sigma_rows, table_2_2_rows
from ddtp.reports import load_thesis_results, render, table_metrics
from ddtp.tracking import stage_run

COLUMNS = ["shape", "a_max", "T s", "T thesis", "L1 %", "L1 thesis", "L2 %", "L2 thesis", "L∞ %", "L∞ thesis"]
DETAIL = [
    "shape",
    "a_max",
    "L2 opt µm",
    "L2 base µm",
    "L2 stage 1 µm",
    "L2 kinematic µm",
    "T kinematic s",
    "solve s",
    "converged",
]


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    metrics_dir = ctx.inp(cfg.paths.metrics_dir)
    results = {}
    for a in cfg.optim.results.table_a_max:
        path = metrics_dir / f"ch2_results_{tag(a)}.json"
        if not path.is_file():
            raise DataError(path, f"missing: run the ch2_results stage at optim.a_max_m_s2={a:g} first")
        results[a] = read_json(path)
    thesis = load_thesis_results(ctx.inp(cfg.paths.thesis_results))["table_2_2"]["rows"]
    rows, all_improve = table_2_2_rows(results, thesis)
    training = {
        k: read_json(metrics_dir / f"train_{cfg.model.name}_gen{k}.json")
        for k in (2, 3)
        if (metrics_dir / f"train_{cfg.model.name}_gen{k}.json").is_file()
    }
    text = render(
        "table_2_2.md.j2",
        model=next(iter(results.values()))["model"],
        rows=rows,
        columns=COLUMNS,
        detail=DETAIL,
        all_improve=all_improve,
        sigma_rows=retraining_sigma_rows(training, results),
    )
    table = ctx.out(cfg.paths.tables_dir) / "table_2_2.md"
    write_text(table, text)
    write_json(ctx.out(cfg.paths.metrics_dir) / "table_2_2.json", {"rows": rows, "all_improve": all_improve})
    with stage_run(cfg, ctx) as log:
        log.metrics({"all_improve": float(all_improve)})
        log.metrics(table_metrics("table_2_2", rows, ["shape", "a_max"]))  # every cell
        log.artifact(table)
    return {"rows": rows, "all_improve": all_improve}
