"""Two runs of the pipeline compared: the same code, config and data must give the same numbers.

Every value in ``reports/metrics/*.json`` of one run must equal the other's bit for bit, except
the measurements of speed, which no two runs share:

- whole files that are benchmarks (:data:`TIMING_FILES`): the DAG's stage times, the solver and
  training benchmarks (IPOPT there stops on a CPU-time limit, so even its objective is a timing);
- in every other file, the keys whose last part is a time or a rate measured on the clock
  (:data:`TIMING_KEY`: ``wall_s``, ``solve_s`` (a table's ``solve s``), ``solve_rel``, ``epoch_s``, ``..._s_median``, ``..._ms``,
  ``..._per_s``, a flight's ``timings_s``, the machine's ``cpu``, ...).  Durations that are *results* (a trajectory's ``T_s``, ``duration_s``)
  are compared like every other number.

``python -m ddtp.determinism RUN_A RUN_B`` (each a project root, or a ``reports/metrics`` folder)
prints every difference and exits 1 if there is one.  ``tests/test_pipeline.py`` runs the smoke DAG
twice from clean and asserts that there is none.
"""

from __future__ import annotations

import fnmatch
import json
import re
import sys
from pathlib import Path
from typing import Any

TIMING_FILES = ("pipeline_timing*.json", "benchmarks*.json", "bench_stage2.json")
TIMING_KEY = re.compile(
    r"(^|[_ ])(wall|solve|search|epoch|build|n4sid|jacobian|qp|step)[_ ]s(_median)?$"  # seconds on the clock
    r"|^solve_rel$"  # a solve time relative to another
    r"|^timings_s$|_ms$"  # a breakdown of a flight's wall time; milliseconds per ILC step
    r"|per_s$|_per_s_|roofline"  # rates measured on the clock
    r"|^cpu$"  # the machine that ran it
)


def _leaves(obj: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(obj, dict):
        out: dict[str, Any] = {}
        for k, v in obj.items():
            out.update(_leaves(v, f"{prefix}{k}."))
        return out
    if isinstance(obj, list):
        out = {}
        for i, v in enumerate(obj):
            out.update(_leaves(v, f"{prefix}{i}."))
        return out
    return {prefix[:-1]: obj}


def is_timing(file: str, key: str) -> bool:
    """Whether ``key`` of metrics file ``file`` is a measurement of speed (left out of the comparison)."""
    if any(fnmatch.fnmatch(file, pattern) for pattern in TIMING_FILES):
        return True
    return any(TIMING_KEY.search(part) for part in key.split("."))


def metrics_folder(path: str | Path) -> Path:
    path = Path(path)
    return path / "reports" / "metrics" if (path / "reports" / "metrics").is_dir() else path


def compared_values(path: str | Path) -> dict[tuple[str, str], Any]:
    """``(file, key) -> value`` for every value of a run's metrics that is not a timing."""
    out: dict[tuple[str, str], Any] = {}
    for file in sorted(metrics_folder(path).glob("*.json")):
        for key, value in _leaves(json.loads(file.read_text())).items():
            if not is_timing(file.name, key):
                out[(file.name, key)] = value
    return out


def differences(a: str | Path, b: str | Path) -> list[str]:
    """Each value that differs between two runs' metrics (timings left out), one line each; a file or
    key that only one run has counts as a difference."""
    va, vb = compared_values(a), compared_values(b)
    lines = []
    for file, key in sorted(va.keys() | vb.keys()):
        x, y = va.get((file, key), "<missing>"), vb.get((file, key), "<missing>")
        if x != y and not (isinstance(x, float) and isinstance(y, float) and x != x and y != y):  # NaN == NaN
            lines.append(f"{file}: {key}: {x!r} != {y!r}")
    return lines


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print(
            "usage: python -m ddtp.determinism RUN_A RUN_B  (project roots or reports/metrics folders)", file=sys.stderr
        )
        return 2
    empty = [a for a in args if not any(metrics_folder(a).glob("*.json"))]
    if empty:
        print(f"ddtp.determinism: no metrics (*.json) in {', '.join(empty)}", file=sys.stderr)
        return 2
    diff = differences(*args)
    n = len(compared_values(args[0]))
    for line in diff:
        print(line)
    print(f"ddtp.determinism: {len(diff)} of {n} values differ (timings left out)")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
