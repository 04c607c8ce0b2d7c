"""ddtp.report.page: the results page from what the stages wrote."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ddtp.errors import ArgumentError, DataError
from ddtp.report.page import Provenance, build_page, comparison_table, demote, figure_number
from ddtp.report.settings import Claim, Comparison, ReportSettings

CAPTIONS = {
    "2.8": {"kind": "result", "caption": "Letter r optimised."},
    "2.9": {"kind": "result", "caption": "Experimental results. The airfoil's trailing edge, close up."},
    "2.1": {"kind": "diagram", "caption": "The controller."},
}
THESIS = {"t": {"sigma": [3.2, 6.0], "rows": [{"m": "a", "s": 3.0}]}}


def reports(tmp_path: Path) -> Path:
    (tmp_path / "figures").mkdir(exist_ok=True)
    (tmp_path / "tables").mkdir(exist_ok=True)
    for name in ("fig_2_8_letter_r.png", "fig_2_10b_extra.png", "own_plot.png", "calib.png"):
        (tmp_path / "figures" / name).write_bytes(b"png")
    (tmp_path / "tables" / "t.md").write_text("# Table T\n\n## detail\n\n| a |\n|---|\n| 1 |\n")
    (tmp_path / "calib.md").write_text("# Calibration\n\n![runs](figures/calib.png)\n")
    (tmp_path / "tables" / "t.csv").write_text("m,s,thesis_s\na,5.0,3.0\nb,x,1\n")
    return tmp_path


def settings(**kw) -> ReportSettings:
    base = {
        "title": "Results",
        "chapters": {"2": "Chapter 2"},
        "tables": ["2:tables/t.md", "2:calib.md"],
        "claims": [
            Claim(chapter=2, text="σ | ANN", thesis="t.sigma", ours="m:s", unit="µm", better="lower", pairwise=True)
        ],
        "comparisons": [
            Comparison(title="Table T", chapter=2, source="tables/t.csv", keys=["m"], pairs=["s=thesis_s"])
        ],
    }
    return ReportSettings(**{**base, **kw})


def page(tmp_path, **kw):
    root = reports(tmp_path)
    figures = sorted(f"figures/{p.name}" for p in (root / "figures").iterdir())
    return build_page(
        settings(**kw),
        reports_dir=root,
        thesis=THESIS,
        captions=CAPTIONS,
        metrics={"m": {"s": [4.0, 9.0]}},
        figures=figures,
        provenance=Provenance("smoke", "abc123", {"total_s": 125.0, "stages": {"a": 1, "b": 2}, "git_commit": "abc"}),
    )


def test_figure_numbers():
    assert figure_number("fig_2_10_letter_r.png") == "2.10" and figure_number("fig_4_7b_maps.png") == "4.7"
    assert figure_number("sysid_singular_values.png") is None


def test_the_page(tmp_path):
    text, results = page(tmp_path)
    assert "Profile `smoke`, commit `abc123`." in text and "2 stages in 2 min 5 s" in text
    # the claim: its row (| escaped) and its verdict, pair by pair (x 4 against 3.2, y 9 against 6)
    assert "| σ \\| ANN | 3.2–6\u00a0µm | 4–9\u00a0µm | worse than the thesis |" in text
    assert results[0].verdict.value == "worse than the thesis" and "0 of 1 claims" in text
    assert "- No cause established yet:\n  - σ | ANN: thesis 3.2–6\u00a0µm, here 4–9\u00a0µm" in text
    # figures under their thesis number and caption; the thesis's 2.9 (a result) has no counterpart;
    # its diagram 2.1 is not asked for; a figure an embedded table shows is not repeated
    assert "**Fig. 2.8** (thesis): Letter r optimised." in text and "Here: `fig_2_8_letter_r.png`" in text
    assert "Fig. 2.9 (Experimental results. The airfoil's trailing edge, close up)" in text and "Fig. 2.1 (" not in text
    assert text.count("figures/calib.png") == 1
    assert "## Figures beyond the thesis" in text and "![own_plot.png](figures/own_plot.png)" in text
    # embedded tables sit under the chapter; the comparison gives the difference
    assert "### Table T\n" in text and "#### detail" in text
    assert "| a | 5 | 3 | +2 |" in text and "| b | – | 1 | – |" in text


def test_a_claim_that_differs_is_listed_with_its_cause(tmp_path):
    c = Claim(chapter=2, text="gain", thesis="t.sigma", ours="m:s[1]", better="lower", why="The twin is easier.")
    text, results = page(tmp_path, claims=[c])
    assert results[0].verdict.value == "worse than the thesis"
    assert "- The twin is easier.\n  - gain: thesis 3.2–6, here 9 (worse than the thesis)" in text


def test_errors_name_the_entry(tmp_path):
    bad = Claim(chapter=2, text="x", thesis="t.sigma", ours="m:s[")
    with pytest.raises(ArgumentError) as err:
        page(tmp_path, claims=[settings().claims[0], bad])
    assert err.value.argument == "claims[1].ours"
    with pytest.raises(ArgumentError) as err:
        page(
            tmp_path,
            comparisons=[Comparison(title="T", chapter=2, source="tables/t.csv", keys=["m"], pairs=["s=nope"])],
        )
    assert err.value.argument == "comparisons[0].pairs" and "nope" in err.value.message
    with pytest.raises(DataError, match="missing"):
        page(tmp_path, tables=["2:tables/absent.md"])
    with pytest.raises(ArgumentError) as err:
        page(tmp_path, tables=["tables/t.md"])
    assert err.value.argument == "tables"


def test_comparison_from_a_metrics_query():
    comp = Comparison(title="T", chapter=2, source="m:rows", keys=["k"], pairs=["ours=theirs"])
    rows = json.loads('[{"k": "a", "ours": 0.5, "theirs": "0.75"}]')
    assert "| a | 0.5 | 0.75 | -0.25 |" in comparison_table(comp, rows)


def test_demote_leaves_code_alone():
    assert demote("# A\n```\n# not a heading\n```\n## B", 2) == "### A\n```\n# not a heading\n```\n#### B"
