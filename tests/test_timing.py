"""The benchmarks section made from `make timing`'s per-stage wall times."""

from __future__ import annotations

from ddtp.timing import SECTION_END, SECTION_START, replace_section, timing_section


def test_the_section_is_replaced_not_appended_twice():
    data = {
        "stages": {"a": 30.0, "b": 90.0},
        "total_s": 125.0,
        "forced": True,
        "command": "dvc repro --force",
        "profile": "default",
        "git_commit": "abc",
        "machine": "x86_64, 2 logical CPUs",
        "date": "2026-12-15 10:00",
    }
    first = replace_section("# Benchmarks\n\ntext\n", timing_section(data))
    assert first.count(SECTION_START) == 1 and "**2 min 5 s** for 2 stages" in first
    body = first.split(SECTION_START)[1]
    assert body.index("| b |") < body.index("| a |")  # slowest first
    data["total_s"] = 61.0
    second = replace_section(first, timing_section(data))
    assert second.count(SECTION_START) == 1 and second.count(SECTION_END) == 1
    assert "**1 min 1 s**" in second and "2 min 5 s" not in second
    assert second.startswith("# Benchmarks\n\ntext\n")


def test_stages_side_by_side_show_their_sum_beside_the_total():
    data = {
        "stages": {"a": 60.0, "b": 60.0},
        "total_s": 70.0,
        "forced": True,
        "command": "python -m ddtp.repro --force",
        "profile": "smoke",
        "git_commit": "abc",
        "machine": "x86_64, 2 logical CPUs",
        "date": "2026-12-15 10:00",
        "max_parallel": 2,
    }
    text = "\n".join(timing_section(data))
    assert "**1 min 10 s** for 2 stages" in text and "up to 2 stages at once, the stage times add up to 2.0 min" in text
    assert "| a | 60.0 | 50.0 |" in text  # share of the summed stage time, not of the shorter total


def test_each_profile_has_its_own_section_and_file():
    from ddtp.timing import markers, timing_file

    base = {"stages": {"a": 3.0}, "forced": True, "command": "c", "git_commit": "abc", "machine": "m", "date": "d"}
    default = {**base, "profile": "default", "total_s": 600.0}
    smoke = {**base, "profile": "smoke", "total_s": 240.0}
    text = replace_section(replace_section("# Benchmarks\n", timing_section(default)), timing_section(smoke))
    assert "**10 min 0 s**" in text and "**4 min 0 s**" in text and "`make timing-smoke`" in text
    again = replace_section(text, timing_section({**smoke, "total_s": 200.0}))
    assert "**10 min 0 s**" in again and "**3 min 20 s**" in again and "4 min 0 s" not in again
    assert again.count(markers("smoke")[0]) == 1 and again.count(SECTION_START) == 1
    assert timing_file("default") == "pipeline_timing.json" and timing_file("smoke") == "pipeline_timing_smoke.json"


def test_sections_of_the_profiles_timed_in_their_order(tmp_path):
    from ddtp.io import write_json
    from ddtp.timing import timing_file, timing_sections

    data = {
        "stages": {"a": 30.0},
        "total_s": 30.0,
        "command": "dvc repro",
        "git_commit": "abc",
        "machine": "m",
        "date": "d",
    }
    assert timing_sections(tmp_path) == []
    write_json(tmp_path / timing_file("smoke"), {**data, "profile": "smoke"})
    write_json(tmp_path / timing_file("default"), {**data, "profile": "default"})
    default, smoke = timing_sections(tmp_path)
    assert default == "\n".join(timing_section({**data, "profile": "default"})) and default.startswith(SECTION_START)
    assert "on the smoke profile" in smoke and smoke.endswith("<!-- pipeline-timing-smoke:end -->")
    assert timing_sections(tmp_path, ["smoke"]) == [smoke]
