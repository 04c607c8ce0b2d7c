"""ddtp.plotting.chapter3.ilc_campaign_figures: each campaign's figures drawn from its files' contents,
only where the campaign ran."""

from __future__ import annotations

import numpy as np

from conftest import thesis_headlines
from ddtp.ilc import findings as f
from ddtp.plotting.chapter3 import ilc_campaign_figures

THESIS = thesis_headlines(3)  # the thesis's numbers, as the stages read them


def _run(gradient, init, c):
    return {
        "gradient": gradient,
        "init": init,
        "c": c,
        "rms_um": [300.0, 50.0, 20.0],
        "rms_sd_um": [1.0, 0.5, 0.2],
        "per_seed": [{"rms_um": [300.0, 50.0, 20.0]}, {"rms_um": [301.0, 51.0, 21.0]}],
    }


def _campaign(*runs, arrays=None):
    summary = {"seeds": [0, 1], "runs": {f"{r['gradient'].lower()}/{r['init']}/c{r['c']:g}": r for r in runs}}
    return summary, arrays or {}


def _kw(data):
    return dict(
        init_labels=f.INIT_LABELS,
        twin_marks=f.twin_marks(THESIS),
        stepsize_after=f.stepsize_after({name: m for name, (m, _) in data.items()}),
        mark_iteration=f.AFTER,
    )


def test_the_figures_of_the_campaigns_that_ran(tmp_path):
    n = 40
    xi = np.column_stack([np.linspace(0, 0.01, n), np.zeros(n)])
    arrays = {"constant_speed/target": xi}
    for g in ("lm", "nl1"):
        arrays |= {
            f"{g}/constant_speed/c0.5/rms_um": np.array([[300.0, 50.0, 20.0], [301.0, 51.0, np.nan]]),
            f"{g}/constant_speed/c0.5/y_first": xi + 3e-4,
            f"{g}/constant_speed/c0.5/y_last": xi + 2e-5,
        }
    data = {
        "sim_models": _campaign(_run("LM", "constant_speed", 0.5), _run("NL1", "constant_speed", 0.5), arrays=arrays),
        "sim_stepsize": _campaign(*[_run("LM", "stage1", c) for c in (0.2, 0.5, 0.9)]),
        "twin_inits": _campaign(*[_run("LM", i, 0.5) for i in f.INIT_LABELS]),
    }
    written = ilc_campaign_figures(data, THESIS, 400.0, 0.5, {"main": 314, "short": 220}, tmp_path, **_kw(data))
    assert written == [
        "fig_3_3_sim_models.png",
        "fig_3_5_sim_error_lm.png",
        "fig_3_6_sim_error_nl1.png",
        "fig_3_7_sim_detail.png",
        "fig_3_8_sim_stepsize.png",
        "fig_3_9_sim_stepsize_c.png",
        "fig_3_11_twin_inits.png",
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(written)
    assert all((tmp_path / w).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for w in written)


def test_no_outputs_no_error_figures(tmp_path):
    """A campaign summary without the first seed's outputs (none kept) draws only the convergence."""
    data = {
        "sim_models": _campaign(_run("LM", "constant_speed", 0.5)),
        "twin_models": _campaign(_run("LM", "constant_speed", 0.5)),
    }
    written = ilc_campaign_figures(data, THESIS, 400.0, 0.5, {"main": 314, "short": 220}, tmp_path, **_kw(data))
    assert written == ["fig_3_3_sim_models.png", "fig_3_12_twin_models.png"]
