"""Stage-by-stage wall time of a ``dvc repro`` run, read from its own output.

``dvc repro`` prints ``Running stage '<name>':`` before each stage it runs (and ``Stage '<name>'
didn't change, skipping`` for the others).  A stage's wall time is the time from its line to the
next stage's line (or to the end of the run): the command itself plus DVC's hashing and lock
update of its outputs, i.e. what the stage costs inside ``dvc repro``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ddtp.reports import markdown_table

_RUNNING = re.compile(r"Running stage '([^']+)'")
_SKIPPED = re.compile(r"Stage '([^']+)' didn't change, skipping")

SECTION_START = "<!-- pipeline-timing:start -->"
SECTION_END = "<!-- pipeline-timing:end -->"


@dataclass
class ReproTiming:
    """Per-stage wall times of one ``dvc repro`` (seconds, in the order the stages ran)."""

    stages: dict[str, float] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    total_s: float = 0.0

    def top(self, n: int = 5) -> list[tuple[str, float]]:
        """The ``n`` slowest stages, slowest first."""
        return sorted(self.stages.items(), key=lambda kv: -kv[1])[:n]


def parse_repro_output(lines: Iterable[tuple[float, str]], end_s: float) -> ReproTiming:
    """Stage wall times from ``(seconds since start, line)`` pairs of ``dvc repro``'s output.

    Parameters
    ----------
    lines
        Each output line with the time it was read, seconds since the run started.
    end_s
        When the run ended (seconds since start).
    """
    timing = ReproTiming(total_s=end_s)
    current: tuple[str, float] | None = None
    for t, line in lines:
        if m := _RUNNING.search(line):
            if current is not None:
                timing.stages[current[0]] = t - current[1]
            current = (m.group(1), t)
        elif m := _SKIPPED.search(line):
            timing.skipped.append(m.group(1))
    if current is not None:
        timing.stages[current[0]] = end_s - current[1]
    return timing


def timing_section(data: dict[str, Any]) -> list[str]:
    """The Markdown section of ``reports/benchmarks.md`` for a ``pipeline_timing.json``."""
    stages = data["stages"]
    total = data["total_s"]
    rows = [{"stage": name, "wall s": s, "share %": 100.0 * s / total if total else None}
            for name, s in sorted(stages.items(), key=lambda kv: -kv[1])]
    minutes, seconds = divmod(total, 60.0)
    how = "from clean (every stage forced)" if data.get("forced") else "of the stages that had changed"
    lines = [
        SECTION_START,
        "## The whole DAG (`make timing`)",
        "",
        f"`{data['command']}` {how}, profile `{data['profile']}`, commit `{data['git_commit']}`, on {data['machine']}, "
        f"{data['date']}: **{int(minutes)} min {seconds:.0f} s** for {len(stages)} stages "
        f"(`reports/metrics/pipeline_timing.json`; a stage's time includes DVC hashing its outputs).",
        "",
        markdown_table(rows, ["stage", "wall s", "share %"], digits=1),
        SECTION_END,
    ]
    return lines


def replace_section(text: str, section: Sequence[str]) -> str:
    """``text`` with its timing section replaced by ``section`` (appended if it has none)."""
    block = "\n".join(section)
    if SECTION_START in text and SECTION_END in text:
        head, rest = text.split(SECTION_START, 1)
        _, tail = rest.split(SECTION_END, 1)
        return head + block + tail
    return text.rstrip("\n") + "\n\n" + block + "\n"
