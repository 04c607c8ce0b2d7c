"""The timing sections of ``reports/benchmarks.md``: the whole DAG stage by stage (``make timing``, and
``make timing-smoke`` for the smoke profile the tests run).

``scripts/time_pipeline.py`` runs the pipeline with :mod:`ddtp.repro` and writes
``reports/metrics/pipeline_timing.json`` (``pipeline_timing_<profile>.json`` for a profile other
than the default): each stage's wall time (its command plus DVC hashing its outputs and caching
them), the total, and how many stages ran at once.  With stages side by side the stage times add up
to more than the total.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ddtp.io import read_json
from ddtp.reports import markdown_table

SECTION_START = "<!-- pipeline-timing:start -->"
SECTION_END = "<!-- pipeline-timing:end -->"
DEFAULT_PROFILE = "default"
PROFILES_TIMED = ("default", "smoke")  # the `make timing` (and `make timing-smoke`) sections, when written


def timing_file(profile: str) -> str:
    """The timing file's name in the metrics folder: ``pipeline_timing.json`` for the default profile."""
    return "pipeline_timing.json" if profile == DEFAULT_PROFILE else f"pipeline_timing_{profile}.json"


def markers(profile: str) -> tuple[str, str]:
    """The section's start and end comments (the default profile's are :data:`SECTION_START`, :data:`SECTION_END`)."""
    if profile == DEFAULT_PROFILE:
        return SECTION_START, SECTION_END
    return f"<!-- pipeline-timing-{profile}:start -->", f"<!-- pipeline-timing-{profile}:end -->"


def timing_section(data: dict[str, Any]) -> list[str]:
    """The Markdown section of ``reports/benchmarks.md`` for a ``pipeline_timing*.json``."""
    stages = data["stages"]
    total = data["total_s"]
    busy = sum(stages.values())
    rows = [
        {"stage": name, "wall s": s, "share of the stage time %": 100.0 * s / busy if busy else None}
        for name, s in sorted(stages.items(), key=lambda kv: -kv[1])
    ]
    minutes, seconds = divmod(total, 60.0)
    how = "from clean (every stage forced)" if data.get("forced") else "of the stages that had changed"
    start, end = markers(data["profile"])
    title = (
        "## The whole DAG (`make timing`)"
        if data["profile"] == DEFAULT_PROFILE
        else f"## The whole DAG on the {data['profile']} profile (`make timing-{data['profile']}`, in a fresh clone)"
    )
    lines = [
        start,
        title,
        "",
        f"`{data['command']}` {how}, profile `{data['profile']}`, commit `{data['git_commit']}`, on {data['machine']}, "
        f"{data['date']}: **{int(minutes)} min {seconds:.0f} s** for {len(stages)} stages "
        f"(`reports/metrics/{timing_file(data['profile'])}`; a stage's time includes DVC hashing its outputs"
        + (
            f"; up to {data['max_parallel']} stages at once, the stage times add up to {busy / 60.0:.1f} min"
            if data.get("max_parallel", 1) > 1
            else ""
        )
        + ").",
        "",
        markdown_table(rows, ["stage", "wall s", "share of the stage time %"], digits=1),
        end,
    ]
    return lines


def timing_sections(metrics_dir: str | Path, profiles: Sequence[str] = PROFILES_TIMED) -> list[str]:
    """The sections (:func:`timing_section`, each one text) of the ``profiles`` whose timing file
    (:func:`timing_file`) is in ``metrics_dir``, in that order; none for a profile never timed."""
    files = [Path(metrics_dir) / timing_file(p) for p in profiles]
    return ["\n".join(timing_section(read_json(f))) for f in files if f.is_file()]


def replace_section(text: str, section: Sequence[str]) -> str:
    """``text`` with the timing section of ``section``'s profile (its first and last lines, the markers)
    replaced by ``section`` (appended if it has none)."""
    block = "\n".join(section)
    start, end = section[0], section[-1]
    if start in text and end in text:
        head, rest = text.split(start, 1)
        _, tail = rest.split(end, 1)
        return head + block + tail
    return text.rstrip("\n") + "\n\n" + block + "\n"
