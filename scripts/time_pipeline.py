"""Time the whole DAG stage by stage: ``python scripts/time_pipeline.py [--no-force] [-j N]``.

Runs the pipeline as ``make repro`` does (:mod:`ddtp.repro`: ``dvc repro`` with independent stages
side by side; ``--force`` by default: every stage, as from a fresh clone), writes each stage's wall
time and the total to ``reports/metrics/pipeline_timing.json`` and the timing section of
``reports/benchmarks.md``, and records that file in ``dvc.lock`` (``dvc commit benchmarks``) so the
lock matches the tree; then reruns the ``report`` stage, whose page quotes this timing.  It refuses a tree
with uncommitted or untracked code or config (``--allow-dirty`` to run anyway): its outputs are the ones
committed, and must come from the code on main.  ``make timing`` calls it.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import subprocess
import sys
from pathlib import Path

from ddtp.config import load, read_profile
from ddtp.io import write_json, write_text
from ddtp.repro import repro, timing_hints
from ddtp.timing import replace_section, timing_section
from ddtp.tracking import git_commit

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-force", action="store_true", help="run only the stages that changed")
    ap.add_argument("-j", "--jobs", type=int, default=0, help="stages at once (default 0: one per core)")
    ap.add_argument("--allow-dirty", action="store_true", help="run on a tree with uncommitted code or config")
    args = ap.parse_args(argv)
    # its outputs (dvc.lock, reports/) are what gets committed: from the committed code and config only
    dirty = subprocess.run(
        ["git", "status", "--porcelain", "--", "src", "stages", "conf", "dvc.yaml", "params.yaml"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    ).stdout.strip()
    if dirty and not args.allow_dirty:
        first = dirty.splitlines()[0].strip()
        print(
            f"error: uncommitted or untracked files under src/, stages/, conf/ ({first}, ...): commit them first, "
            "so that the outputs match the code, or pass --allow-dirty",
            file=sys.stderr,
        )
        return 2
    cfg = load(ROOT, [f"profile={read_profile(ROOT)}"])
    commit = git_commit(ROOT)
    timing_file = ROOT / cfg.paths.metrics_dir / "pipeline_timing.json"
    weights, wide = timing_hints(ROOT)
    report = repro(ROOT, force=not args.no_force, jobs=args.jobs, weights=weights, wide=wide)
    if report.failed:
        print(f"error: stage {report.failed} failed; no timing written", file=sys.stderr)
        return 1
    data = {
        "command": "python -m ddtp.repro"
        + ("" if args.no_force else " --force")
        + (f" -j {args.jobs}" if args.jobs else ""),
        "forced": not args.no_force,
        "profile": cfg.profile_name,
        "git_commit": commit,
        "machine": f"{platform.machine()}, {os.cpu_count()} logical CPUs",
        "date": dt.datetime.now().strftime("%Y-%m-%d %H:%M"),
        "stages": report.stage_s,
        "total_s": report.total_s,
        "max_parallel": report.max_parallel,
        "stage_sum_s": sum(report.stage_s.values()),
        "stage_cpu_s": report.stage_cpu_s,
    }
    write_json(timing_file, data)
    bench = ROOT / cfg.paths.reports_dir / "benchmarks.md"
    if bench.is_file():
        write_text(bench, replace_section(bench.read_text(), timing_section(data)))
        subprocess.run(["dvc", "commit", "--force", "benchmarks"], cwd=ROOT, check=True)
    # the results page reads the timing just written (it says how long the DAG took): a few seconds
    subprocess.run(["dvc", "repro", "report"], cwd=ROOT, check=True)
    minutes, seconds = divmod(report.total_s, 60.0)
    print(
        f"time_pipeline: {len(report.outcomes)} stages in {int(minutes)} min {seconds:.0f} s; slowest: "
        + ", ".join(f"{n} {s:.0f} s" for n, s in report.top(5))
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
