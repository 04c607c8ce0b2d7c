"""ddtp.report.table_2_1: Table 2.1's rows, ours beside the thesis's, and the sigma ratios."""

from __future__ import annotations

from conftest import ROOT
from ddtp.report import table_2_1
from ddtp.reports import load_thesis_results, markdown_table


def stats(mu, sigma):
    return {"mu_um": list(mu), "sigma_um": list(sigma)}


OURS = {
    "linear": {"train": stats((1, 2), (40, 60)), "validation": stats((3, 4), (30, 50)), "amax1": stats((5, 6), (7, 8))},
    "nonlinear": {"train": stats((0, 0), (2, 2)), "validation": stats((0, 0), (3, 5))},
}


def test_rows_put_ours_beside_the_thesis_and_leave_missing_parts_empty(cfg):
    thesis = load_thesis_results(ROOT / cfg.paths.thesis_results)
    rows = table_2_1.rows(OURS, thesis)
    assert [(r["model"], r["axis"]) for r in rows] == [
        ("linear", "x"),
        ("linear", "y"),
        ("nonlinear", "x"),
        ("nonlinear", "y"),
    ]
    lin_y = rows[1]
    assert (lin_y["train_sigma"], lin_y["val_mu"], lin_y["amax1_sigma"], lin_y["amax3_mu"]) == (60, 4, 8, None)
    ref = next(r for r in thesis["table_2_1"]["rows"] if (r["model"], r["axis"]) == ("linear", "y"))
    assert lin_y["thesis_train_val_sigma"] == ref["train_val_sigma"] and lin_y["thesis_amax3_mu"] == ref["amax3_mu"]
    assert set(table_2_1.COLUMNS) == set(lin_y)  # every column has its cell
    head = markdown_table(rows, table_2_1.COLUMNS).splitlines()[0]
    assert head.count("thesis μ") == 3 and "a_max 3: μ" in head


def test_sigma_ratios(cfg):
    assert table_2_1.sigma_ratio(OURS) == [10.0, 10.0]
    thesis = {
        "table_2_1": {
            "rows": [
                {"model": m, "axis": a, "train_val_sigma": s}
                for m, a, s in [
                    ("linear", "x", 48.0),
                    ("linear", "y", 156.0),
                    ("nonlinear", "x", 3.2),
                    ("nonlinear", "y", 6.0),
                ]
            ]
        }
    }
    assert table_2_1.thesis_ratio(thesis) == [48.0 / 3.2, 26.0]


def test_run_metrics_name_every_part_scored_and_the_ratio():
    m = table_2_1.run_metrics(OURS, [10.0, 12.0])
    assert m["linear_amax1_sigma_um_y"] == 8 and m["nonlinear_validation_sigma_um_y"] == 5
    assert m["linear_train_mu_um_x"] == 1 and (m["sigma_ratio_x"], m["sigma_ratio_y"]) == (10.0, 12.0)
    assert len(m) == (3 + 2) * 2 * 2 + 2  # parts x (mu, sigma) x axes, and the two ratios
