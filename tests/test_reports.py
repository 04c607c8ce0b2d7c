"""ddtp.reports: table cells as numbers and as MLflow metrics."""

from __future__ import annotations

import math

import jinja2
import pytest

from ddtp.reports import cell_number, environment, metric_key, span, table_metrics


@pytest.mark.parametrize(
    "cell, expect",
    [(0.91, 0.91), ("0.910", 0.91), ("+0.27 ± 0.28", 0.27), ("1e-3 s", 1e-3), ("-.5", -0.5), (3, 3.0), ("1/5", 0.2)],
)
def test_cell_number(cell, expect):
    assert cell_number(cell) == pytest.approx(expect)


@pytest.mark.parametrize("cell", ["–", "", None, True, math.nan, math.inf, "yes", "max_iterations", "3/0"])
def test_cell_without_a_number(cell):
    assert cell_number(cell) is None


def test_metric_keys_are_ones_mlflow_takes():
    assert metric_key("table_2_2", "letter_r", "a_max_1", "L∞ %") == "table_2_2/letter_r/a_max_1/L_inf_pct"
    assert metric_key("volume", "square wave", "σ^V/μ^V") == "volume/square_wave/sigma_V_mu_V"
    assert metric_key("t", "") == "t/_"


def test_table_metrics_takes_every_numeric_cell():
    rows = [
        {"shape": "letter_r", "a_max": "1", "T s": "0.608", "L2 %": 92.5, "converged": "yes"},
        {"shape": "letter_r", "a_max": "3", "T s": "0.573", "L2 %": None, "converged": "no"},
    ]
    assert table_metrics("table_2_2", rows, ["shape", "a_max"]) == {
        "table_2_2/letter_r/a_max_1/T_s": 0.608,
        "table_2_2/letter_r/a_max_1/L2_pct": 92.5,
        "table_2_2/letter_r/a_max_3/T_s": 0.573,
    }


def test_span():
    assert span([0.5, 1.25, 0.75]) == "0.50–1.25"
    assert span([2.0, 2.001], ".1f") == "2.0"


def test_a_template_renders_tables_and_refuses_an_unknown_name(tmp_path):
    (tmp_path / "t.md.j2").write_text(
        "# {{ title }}\n{% for r in rows %}\n- {{ r.shape }}: {{ r.T | fmt(2) }}\n{% endfor %}\n{{ rows | table(['shape', 'T'], 3) }}"
    )
    template = environment(tmp_path).get_template("t.md.j2")
    rows = [{"shape": "letter_r", "T": 0.6154}, {"shape": "airfoil", "T": None}]
    assert template.render(title="T", rows=rows) == (
        "# T\n- letter_r: 0.62\n- airfoil: –\n| shape | T |\n|---|---|\n| letter_r | 0.615 |\n| airfoil | – |\n"
    )
    with pytest.raises(jinja2.UndefinedError):
        template.render(rows=rows)
