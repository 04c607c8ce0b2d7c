"""The timing section of ``reports/benchmarks.md``: the whole DAG stage by stage (``make timing``).

``scripts/time_pipeline.py`` runs the pipeline with :mod:`ddtp.repro` and writes
``reports/metrics/pipeline_timing.json``: each stage's wall time (its ``dvc repro --single-item``:
the command plus DVC hashing its outputs and updating ``dvc.lock``), the total, and how many stages
ran at once.  With stages side by side the stage times add up to more than the total.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ddtp.reports import markdown_table

SECTION_START = "<!-- pipeline-timing:start -->"
SECTION_END = "<!-- pipeline-timing:end -->"


def timing_section(data: dict[str, Any]) -> list[str]:
    """The Markdown section of ``reports/benchmarks.md`` for a ``pipeline_timing.json``."""
    stages = data["stages"]
    total = data["total_s"]
    busy = sum(stages.values())
    rows = [
        {"stage": name, "wall s": s, "share of the stage time %": 100.0 * s / busy if busy else None}
        for name, s in sorted(stages.items(), key=lambda kv: -kv[1])
    ]
    minutes, seconds = divmod(total, 60.0)
    how = "from clean (every stage forced)" if data.get("forced") else "of the stages that had changed"
    lines = [
        SECTION_START,
        "## The whole DAG (`make timing`)",
        "",
        f"`{data['command']}` {how}, profile `{data['profile']}`, commit `{data['git_commit']}`, on {data['machine']}, "
        f"{data['date']}: **{int(minutes)} min {seconds:.0f} s** for {len(stages)} stages "
        f"(`reports/metrics/pipeline_timing.json`; a stage's time includes DVC hashing its outputs"
        + (
            f"; up to {data['max_parallel']} stages at once, the stage times add up to {busy / 60.0:.1f} min"
            if data.get("max_parallel", 1) > 1
            else ""
        )
        + ").",
        "",
        markdown_table(rows, ["stage", "wall s", "share of the stage time %"], digits=1),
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
