"""The input hold of stage 1 (2.5) against the identified model's, measured on the committed linear model.

    python scripts/hold_study.py          # prints a markdown table (about 1 min)

For letters r, h and the airfoil at a_max 1 and 3 (the default profile's settings), stage 1 (2.8) is
solved; its input, sampled at the input rate, drives (a) the identified discrete model (the hold the
identification assumed: each sample held) and (b) (2.5) with the input linear between the samples, as
stage 1's RK4 integrates it.  The table gives the rms and largest distance between their outputs at the
same times, (b) as it is and read LTIModel.hold_delay_s (half the identification period) later: the delay
:func:`ddtp.optim.stage1.surrogate_target` applies to the time law.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from ddtp.config import load, read_profile  # noqa: E402
from ddtp.geometry.store import load_contours  # noqa: E402
from ddtp.optim.stage1 import rk4_simulate, solve_stage1  # noqa: E402
from ddtp.optim.two_stage import stage1_problem  # noqa: E402
from ddtp.sysid.lti import LTIModel  # noqa: E402


def main() -> None:
    warnings.simplefilter("ignore")
    profile = read_profile(ROOT)
    print(
        "| shape | a_max m/s² | T s | peak speed m/s | linear input, rms µm | max µm | read delta later, rms µm | max µm |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for a_max in (1.0, 3.0):
        cfg = load(ROOT, [f"profile={profile}", f"optim.a_max_m_s2={a_max}"])
        lti = LTIModel.load(ROOT / cfg.paths.linear_model)
        contours = load_contours(ROOT / cfg.paths.geometry)
        rate, delay = float(cfg.plant.input_rate_hz), lti.hold_delay_s
        for name in ("letter_r", "letter_h", "airfoil"):
            res = solve_stage1(stage1_problem(contours[name], lti, cfg.optim, cfg.plant))
            t = np.arange(int(np.ceil(res.duration_s * rate)) + 1) / rate
            r = np.column_stack([np.interp(t, res.t_s, res.r_m[:, j]) for j in range(2)]) - res.r_m[0]
            held = lti.discretize(1.0 / rate).simulate(r)
            _, linear = rk4_simulate(lti, r, np.full(len(t) - 1, 1.0 / rate), np.zeros(lti.order), 8)
            later = np.column_stack([np.interp(t - delay, t, linear[:, j], left=0.0) for j in range(2)])
            d0, d1 = (np.linalg.norm(g - held, axis=1) * 1e6 for g in (linear, later))
            speed = np.max(np.linalg.norm(np.diff(r, axis=0), axis=1)) * rate
            print(
                f"| {name} | {a_max:g} | {res.duration_s:.3f} | {speed:.3f} | {np.sqrt(np.mean(d0**2)):.1f} | {d0.max():.1f} "
                f"| {np.sqrt(np.mean(d1**2)):.1f} | {d1.max():.1f} |"
            )
    print(f"\n(the model identified at {lti.info.get('sample_rate_hz')} Hz: delay {delay * 1e3:g} ms)")


if __name__ == "__main__":
    main()
