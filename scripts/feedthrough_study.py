"""D of (2.3) estimated or fixed to zero, measured: the linear model's validation sigma and stage 1
(2.8) on it, on the twin, for the letter r and the airfoil at a_max 1 and 3.

    python scripts/feedthrough_study.py          # writes reports/tables/feedthrough.md (about 10 min)

The default profile's data and settings (conf/, params.yaml's profile); each stage-1 input and the
constant-speed input of the same duration run on the twin (seed 0).  Outside the DAG: a study of a
setting (sysid.feedthrough), whose default it informs.
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from ddtp.config import load, read_profile  # noqa: E402
from ddtp.errors import PlantLimitError  # noqa: E402
from ddtp.experiments.dataset import TrajectorySet  # noqa: E402
from ddtp.geometry.contour import deviation_norms  # noqa: E402
from ddtp.geometry.references import constant_speed  # noqa: E402
from ddtp.geometry.store import load_contours  # noqa: E402
from ddtp.io import write_text  # noqa: E402
from ddtp.model.accuracy import linear_errors  # noqa: E402
from ddtp.optim.two_stage import hold, optimise  # noqa: E402
from ddtp.plant import StageTwin  # noqa: E402
from ddtp.reports import markdown_table  # noqa: E402
from ddtp.sysid import N4SID, LTIModel  # noqa: E402

SHAPES = ("letter_r", "airfoil")  # a letter and the airfoil, at Table 2.2's a_max (optim.results.table_a_max)


def main() -> None:
    cfg = load(ROOT, [f"profile={read_profile(ROOT)}"])
    warnings.simplefilter("ignore")
    logs = TrajectorySet.read(ROOT / cfg.paths.logs_dir / f"{cfg.sysid.dataset}.parquet", require_outputs=True)
    logs = logs.select(source="random")
    train = logs.select(split="train").first_samples(cfg.sysid.max_points)
    val = logs.select(split="validation")
    dt = 1.0 / cfg.plant.log_rate_hz
    contours = load_contours(ROOT / cfg.paths.geometry)
    twin = StageTwin(cfg.plant)
    rows = []
    for feedthrough in (True, False):
        est = N4SID(cfg.sysid.order, cfg.sysid.block_rows, cfg.sysid.focus, dt, feedthrough).fit(train.offset_free())
        lti = LTIModel.from_discrete(est.model_)
        sigma = linear_errors(lti, val, dt).std(axis=0) * 1e6
        for name in SHAPES:
            c = contours[name]
            for a in list(cfg.optim.results.table_a_max):
                cfg.optim.a_max_m_s2 = a
                t0 = time.perf_counter()
                res = optimise(c, lti, None, cfg.optim, cfg.plant)
                solve_s = time.perf_counter() - t0
                base = hold(constant_speed(c, res.duration_s, cfg.plant.input_rate_hz), res.settle)
                try:
                    out = twin.run([res.r_m, base], np.random.default_rng(0))
                    base_l2 = deviation_norms(c, out[1]).as_um()["L2_um"]
                except PlantLimitError:  # the constant-speed input at that T is beyond the stage's limit
                    out, base_l2 = twin.run([res.r_m], np.random.default_rng(0)), float("nan")
                rows.append(
                    {
                        "D": "estimated" if feedthrough else "0",
                        "val σ x, y [µm]": f"{sigma[0]:.1f}, {sigma[1]:.1f}",
                        "shape": name,
                        "a_max [m/s²]": a,
                        "stage 1": res.stage1.status.value,
                        "T [s]": res.duration_s,
                        "solve [s]": solve_s,
                        "twin L2 stage 1 [µm]": deviation_norms(c, out[0]).as_um()["L2_um"],
                        "twin L2 constant speed [µm]": base_l2,
                    }
                )
                print(rows[-1], flush=True)
    text = (
        "# D of (2.3): estimated or zero\n\n"
        "Written by `python scripts/feedthrough_study.py`: the linear model identified on the same data with D\n"
        "estimated and with D = 0, its validation σ, and stage 1 (2.8) on it (no stage 2), run on the twin beside\n"
        "the constant-speed input of the same T (– where the stage refuses that input).\n\n"
        + markdown_table(rows, list(rows[0].keys()), digits=3)
    )
    write_text(ROOT / cfg.paths.tables_dir / "feedthrough.md", text)
    print(text)


if __name__ == "__main__":
    main()
