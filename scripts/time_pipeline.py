"""Time the whole DAG stage by stage: ``python scripts/time_pipeline.py [--profile P] [--no-force] [-j N]``.

Runs the pipeline as ``make repro`` does (:mod:`ddtp.repro`: independent stages side by side;
``--force`` by default: every stage, as from a fresh clone), writes each stage's wall time and the
total to ``reports/metrics/pipeline_timing.json`` and the timing section of ``reports/benchmarks.md``,
and records that file in ``dvc.lock`` (``dvc commit benchmarks``) so the lock matches the tree; then
reruns the ``report`` stage, whose page quotes this timing.  It refuses a tree with uncommitted or
untracked code or config (``--allow-dirty`` to run anyway): its outputs are the ones committed, and
must come from the code on main.  ``make timing`` calls it.

``--profile smoke`` (``make timing-smoke``) times the DAG of another profile in a fresh clone of this
one's last commit, every stage beside another as the tests run it (``--all-parallel``), numba compiling
from cold as in CI; only its timing comes back (``pipeline_timing_smoke.json`` and its section of
``benchmarks.md``), this tree's outputs are left as they are.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

from ddtp.config import load, read_profile
from ddtp.io import write_json, write_text
from ddtp.repro import last_timing, repro, timing_hints
from ddtp.timing import replace_section, timing_file, timing_section
from ddtp.tracking import git_commit

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-force", action="store_true", help="run only the stages that changed")
    ap.add_argument("-j", "--jobs", type=int, default=0, help="stages at once (default 0: one per core)")
    ap.add_argument("--allow-dirty", action="store_true", help="run on a tree with uncommitted code or config")
    ap.add_argument(
        "--cold", action="store_true", help="every stage command a new process (python -m ddtp.repro --cold)"
    )
    ap.add_argument(
        "--profile", default=None, help="time this profile's DAG in a fresh clone (default: params.yaml's, here)"
    )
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
    here = read_profile(ROOT)
    profile = args.profile or here
    cfg = load(ROOT, [f"profile={profile}"])
    commit = git_commit(ROOT)
    out_file = ROOT / cfg.paths.metrics_dir / timing_file(profile)
    if profile == here:
        weights, wide = timing_hints(ROOT)
        report = repro(ROOT, force=not args.no_force, jobs=args.jobs, weights=weights, wide=wide, warm=not args.cold)
        beside = False
    else:
        report = _in_a_clone(profile, out_file, args.jobs, warm=not args.cold)
        beside = True
    if report.failed:
        print(f"error: stage {report.failed} failed; no timing written", file=sys.stderr)
        return 1
    data = {
        "command": "python -m ddtp.repro"
        + ("" if args.no_force and profile == here else " --force")
        + (" --all-parallel" if beside else "")
        + (f" -j {args.jobs}" if args.jobs else "")
        + (" --cold" if args.cold else ""),
        "forced": not args.no_force or profile != here,
        "profile": profile,
        "git_commit": commit,
        "machine": f"{platform.machine()}, {os.cpu_count()} logical CPUs",
        "date": dt.datetime.now().strftime("%Y-%m-%d %H:%M"),
        "stages": report.stage_s,
        "total_s": report.total_s,
        "max_parallel": report.max_parallel,
        "stage_sum_s": sum(report.stage_s.values()),
        "stage_cpu_s": report.stage_cpu_s,
    }
    write_json(out_file, data)
    bench = ROOT / cfg.paths.reports_dir / "benchmarks.md"
    if bench.is_file():
        write_text(bench, replace_section(bench.read_text(), timing_section(data)))
        subprocess.run(["dvc", "commit", "--force", "benchmarks"], cwd=ROOT, check=True)
    # the results page reads the timing just written (it says how long the DAG took): a few seconds, that
    # stage alone (its inputs are committed files; after --profile smoke, this tree's upstream outputs may be
    # missing, and a plain `dvc repro report` would rerun them, the trainings included)
    subprocess.run(["dvc", "repro", "--single-item", "report"], cwd=ROOT, check=True)
    minutes, seconds = divmod(report.total_s, 60.0)
    if beside:
        print(f"time_pipeline: profile {profile} in a fresh clone of {commit[:7]}", file=sys.stderr)
    print(
        f"time_pipeline: {len(report.outcomes)} stages in {int(minutes)} min {seconds:.0f} s; slowest: "
        + ", ".join(f"{n} {s:.0f} s" for n, s in report.top(5))
    )
    return 0


def _in_a_clone(profile: str, out_file: Path, jobs: int, warm: bool = True):
    """:func:`ddtp.repro.repro` of every stage of ``profile`` in a fresh clone of this tree's last
    commit, running its own ``src`` (not this tree's editable install), the timed stages beside others."""
    from dvc.utils.serialize import modify_yaml

    with tempfile.TemporaryDirectory(prefix=f"ddtp-timing-{profile}-") as tmp:
        clone = Path(tmp) / "project"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        with modify_yaml(clone / "params.yaml") as params:
            params["profile"] = profile
        os.environ["PYTHONPATH"] = os.pathsep.join([str(clone / "src"), *filter(None, [os.environ.get("PYTHONPATH")])])
        weights, _ = last_timing(profile, out_file)
        here = Path.cwd()
        os.chdir(clone)  # DVC names a stage relative to the working folder: "geometry", not ".../dvc.yaml:geometry"
        try:
            return repro(clone, force=True, jobs=jobs, timed_alone=False, weights=weights, warm=warm)
        finally:
            from ddtp.tracking import flush

            flush(clone)  # the stages' MLflow runs, before the clone goes
            os.chdir(here)


if __name__ == "__main__":
    sys.exit(main())
