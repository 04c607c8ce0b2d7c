"""Stage ``table_2_2``: Table 2.2 (percent improvement over the non-optimised input of the same
duration, on the twin) from the ``ch2_results`` stages, with the thesis's values beside ours
(:func:`ddtp.optim.scores.table_2_2_rows`), and the retraining cycle's prediction σ per generation
(:func:`ddtp.optim.scores.retraining_sigma_rows`, from the ``train`` metrics of generations 2 and 3)."""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.io import read_json, write_text
from ddtp.names import a_max_tag, checkpoint_name
from ddtp.optim.scores import retraining_sigma_rows, table_2_2_rows
from ddtp.reports import load_thesis_results, render, table_metrics
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    metrics_dir = ctx.inp(cfg.paths.metrics_dir)
    results = {}
    for a in cfg.optim.results.table_a_max:
        path = metrics_dir / f"ch2_results_{a_max_tag(a)}.json"
        if not path.is_file():
            raise DataError(path, f"missing: run the ch2_results stage at optim.a_max_m_s2={a:g} first")
        results[a] = read_json(path)
    thesis = load_thesis_results(ctx.inp(cfg.paths.thesis_results))["table_2_2"]["rows"]
    rows, all_improve = table_2_2_rows(results, thesis)
    files = {k: metrics_dir / f"train_{checkpoint_name(cfg.model.name, k)}.json" for k in (2, 3)}
    training = {k: read_json(path) for k, path in files.items() if path.is_file()}
    model = next(iter(results.values()))["model"]
    sigma_rows = retraining_sigma_rows(training, results)
    text = render("table_2_2.md.j2", model=model, rows=rows, all_improve=all_improve, sigma_rows=sigma_rows)
    table = ctx.out(cfg.paths.tables_dir) / "table_2_2.md"
    write_text(table, text)
    out = {"rows": rows, "all_improve": all_improve}
    logged = {"all_improve": float(all_improve), **table_metrics("table_2_2", rows, ["shape", "a_max"])}  # every cell
    publish(cfg, ctx, out, artifacts={None: table}, logged=logged)
    return out
