"""Time the whole DAG stage by stage: ``python scripts/time_pipeline.py [--no-force] [dvc repro args]``.

Runs ``dvc repro`` (``--force`` by default: every stage, as from a fresh clone), reads each
stage's wall time off its output (:mod:`ddtp.timing`), writes ``reports/metrics/pipeline_timing.json``
and the timing section of ``reports/benchmarks.md``, and records that file in ``dvc.lock``
(``dvc commit benchmarks``) so the lock matches the tree.  ``make timing`` calls it.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as dt
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

from ddtp.config import load, read_profile
from ddtp.io import write_json, write_text
from ddtp.timing import parse_repro_output, replace_section, timing_section
from ddtp.tracking import git_commit

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-force", action="store_true", help="run only the stages that changed (plain dvc repro)")
    args, extra = ap.parse_known_args(argv)
    cmd = ["dvc", "repro", *([] if args.no_force else ["--force"]), *extra]
    cfg = load(ROOT, [f"profile={read_profile(ROOT)}"])
    commit = git_commit(ROOT)
    lines: list[tuple[float, str]] = []
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
    assert proc.stdout is not None
    for line in proc.stdout:
        lines.append((time.perf_counter() - t0, line))
        sys.stdout.write(line)
        sys.stdout.flush()
    rc = proc.wait()
    end = time.perf_counter() - t0
    if rc != 0:
        print(f"error: `{' '.join(cmd)}` failed with exit code {rc}; no timing written", file=sys.stderr)
        return rc
    timing = parse_repro_output(lines, end)
    data = {
        "command": " ".join(cmd), "forced": not args.no_force, "profile": cfg.profile_name, "git_commit": commit,
        "machine": f"{platform.machine()}, {os.cpu_count()} logical CPUs",
        "date": dt.datetime.now().strftime("%Y-%m-%d %H:%M"), **dataclasses.asdict(timing),
    }
    mdir = ROOT / cfg.paths.metrics_dir
    write_json(mdir / "pipeline_timing.json", data)
    bench = ROOT / cfg.paths.reports_dir / "benchmarks.md"
    if bench.is_file():
        write_text(bench, replace_section(bench.read_text(), timing_section(data)))
        subprocess.run(["dvc", "commit", "--force", "benchmarks"], cwd=ROOT, check=True)
    minutes, seconds = divmod(end, 60.0)
    print(f"time_pipeline: {len(timing.stages)} stages in {int(minutes)} min {seconds:.0f} s; slowest: "
          + ", ".join(f"{n} {s:.0f} s" for n, s in timing.top(5)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
