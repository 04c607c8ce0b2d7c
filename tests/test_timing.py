"""Stage wall times read off `dvc repro`'s output, and the benchmarks section they make."""

from __future__ import annotations

from ddtp.timing import SECTION_END, SECTION_START, parse_repro_output, replace_section, timing_section


def test_each_stage_lasts_until_the_next_one_starts():
    lines = [
        (0.5, "Running stage 'geometry':\n"), (0.6, "> python stages/geometry.py\n"), (3.0, "Updating lock file 'dvc.lock'\n"),
        (3.5, "Stage 'excitation' didn't change, skipping\n"),
        (4.0, "Running stage 'ch2_results@0.1':\n"), (40.0, "some output\n"),
    ]
    t = parse_repro_output(lines, end_s=50.0)
    assert t.stages == {"geometry": 3.5, "ch2_results@0.1": 46.0}
    assert t.skipped == ["excitation"]
    assert t.total_s == 50.0
    assert t.top(1) == [("ch2_results@0.1", 46.0)]


def test_the_section_is_replaced_not_appended_twice():
    data = {"stages": {"a": 30.0, "b": 90.0}, "total_s": 125.0, "forced": True, "command": "dvc repro --force",
            "profile": "smoke", "git_commit": "abc", "machine": "x86_64, 2 logical CPUs", "date": "2026-12-15 10:00"}
    first = replace_section("# Benchmarks\n\ntext\n", timing_section(data))
    assert first.count(SECTION_START) == 1 and "**2 min 5 s** for 2 stages" in first
    body = first.split(SECTION_START)[1]
    assert body.index("| b |") < body.index("| a |")   # slowest first
    data["total_s"] = 61.0
    second = replace_section(first, timing_section(data))
    assert second.count(SECTION_START) == 1 and second.count(SECTION_END) == 1
    assert "**1 min 1 s**" in second and "2 min 5 s" not in second
    assert second.startswith("# Benchmarks\n\ntext\n")
