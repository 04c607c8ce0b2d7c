"""Screenshots of what people open: ``python scripts/screenshots.py [OUT_DIR]`` (``make screenshots``).

Writes ``reports/screenshots/`` (or OUT_DIR): ``index.png``, the top of the results page
(``reports/index.html``); ``mlflow_runs.png``, the runs table of Chapter 2's experiment in the MLflow
UI; ``mlflow_models.png``, the registered model ``nl2`` (its versions and aliases).  Uses the project's ``mlflow.db`` (run ``make repro``
first) and Debian's headless ``chromium``."""

from __future__ import annotations

import sys
from pathlib import Path

from ddtp.browse import Chromium, mlflow_ui
from ddtp.config import load, read_profile

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    cfg = load(ROOT, [f"profile={read_profile(ROOT)}"])
    out = Path(args[0]) if args else ROOT / cfg.paths.reports_dir / "screenshots"
    browser = Chromium()
    page = ROOT / cfg.paths.report_html
    if not page.is_file():
        print(f"error: {page} missing (run `dvc repro report`)", file=sys.stderr)
        return 2
    shots = [browser.screenshot(page.as_uri(), out / "index.png", size=(1200, 1800))]
    db = ROOT / cfg.tracking.db_file
    if not db.is_file():
        print(f"error: {db} missing (run `make repro`)", file=sys.stderr)
        return 2
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{db}"
    exp = MlflowClient(tracking_uri=uri).get_experiment_by_name(next(iter(cfg.tracking.experiments)))
    with mlflow_ui(uri, ROOT) as base:
        if exp is not None:
            url = f"{base}/#/experiments/{exp.experiment_id}?workflowType=machine_learning"
            shots.append(browser.screenshot(url, out / "mlflow_runs.png", size=(1400, 1000), wait_ms=8000))
        url = f"{base}/#/models/nl2?workflowType=machine_learning"  # its versions, aliases and tags
        shots.append(browser.screenshot(url, out / "mlflow_models.png", size=(1400, 800), wait_ms=8000))
    for shot in shots:
        print(f"screenshots: {shot.relative_to(ROOT) if shot.is_relative_to(ROOT) else shot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
