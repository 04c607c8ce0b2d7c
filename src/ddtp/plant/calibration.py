"""The twin against the thesis's machine: the calibration targets and their checks (beyond the thesis).

The thesis's numbers of the machine's behaviour (``data/raw/reference/thesis_results.yaml``) against
what the twin does, each a :class:`Check` that holds or not:

- letter r traced at constant speed in 0.783 s (Fig. 3.11, trial 0): the time-indexed rms of
  ||gamma(t_i) - Xi(t_i)|| (Chapter 3's e_i) within ``time_rms_tolerance`` of the thesis's 305.6 um;
- the letters traced at constant speed (Sec. 2.5, Fig. 2.11): the total T at which their pooled L2
  (2.11b) falls to the thesis's 26 um within ``letters_time_tolerance`` of its 8.1 s;
- the Y axis errs more than the X axis; repeated runs of one input differ by ``repeatability_um``
  (Table 1.1: about 2 um); an axis at rest moves by at most ``coupling_max_um`` rms while the other
  traces the letter (per-axis models, Sec. 2.3);
- stage 1 (2.8) on letter r: T(a_max 3) / T(a_max 1) at most ``time_ratio_max`` (Table 2.2: 0.59);
- the models (``model_accuracy``): linear sigma / ANN sigma on the same validation data at least
  ``lti_over_ann_min`` per axis (Table 2.1: 15 and 26), the ANN's sigma at most ``ann_sigma_max_um``.

:func:`ddtp.plant.measurements.measure` and :func:`~ddtp.plant.measurements.stage1_times` make the twin's
values that :func:`twin_checks` checks.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ddtp.errors import CalibrationMiss


@dataclass(frozen=True)
class Check:
    """One calibration target: what it asks, what the twin gave, whether it holds."""

    name: str
    target: str
    measured: str
    holds: bool

    def row(self) -> dict[str, str]:
        return {
            "check": self.name,
            "target": self.target,
            "measured": self.measured,
            "holds": "yes" if self.holds else "**no**",
        }


def _within(value: float | None, reference: float, tolerance: float) -> bool:
    return value is not None and abs(value / reference - 1.0) <= tolerance


def twin_checks(values: Mapping[str, Any], cal: Any, thesis: Mapping[str, Any]) -> list[Check]:
    """The twin's own targets (the first four items of the module docstring) from the values of
    :func:`ddtp.plant.measurements.measure` and, under ``stage1``,
    :func:`~ddtp.plant.measurements.stage1_times`; ``cal`` the ``plant.calibration`` settings, ``thesis`` the
    thesis's results."""
    rms_ref = float(thesis["chapter_3_headlines"]["experimental_letter_r_0783s"]["non_optimized"][0])
    lt = thesis["chapter_2_headlines"]["letters_tradeoff"]
    t_ref, dev_ref = float(lt["nonoptimized_time_s"]), float(lt["deviation_um"])
    nominal, letters, rep, coup, s1 = (
        values[k] for k in ("nominal", "letters", "repeatability_um", "coupling_um", "stage1")
    )
    lo, hi = cal.repeatability_um
    t_dev = letters["T_at_deviation_s"]
    tol_r, tol_t = cal.time_rms_tolerance, cal.letters_time_tolerance
    a1, a3 = (f"{a:g}" for a in cal.a_max_pair)
    return [
        Check(
            f"{cal.letter} at constant speed in {nominal['duration_s']:g} s: time-indexed rms",
            f"{rms_ref:g} µm ± {100 * tol_r:g} % (Fig. 3.11)",
            f"{nominal['time_rms_um']:.1f} µm",
            _within(nominal["time_rms_um"], rms_ref, tol_r),
        ),
        Check(
            f"letters at constant speed: T at which the pooled L2 is {dev_ref:g} µm",
            f"{t_ref:g} s ± {100 * tol_t:g} % (Sec. 2.5)",
            "beyond the T grid" if t_dev is None else f"{t_dev:.2f} s",
            _within(t_dev, t_ref, tol_t),
        ),
        Check(
            "Y errs more than X",
            "σ_y > σ_x (Y carries X)",
            f"{nominal['tracking_sigma_y_um']:.1f} > {nominal['tracking_sigma_x_um']:.1f} µm",
            nominal["tracking_sigma_y_um"] > nominal["tracking_sigma_x_um"],
        ),
        Check(
            f"repeatability ({cal.repeat_runs} runs of one input)",
            f"{lo:g}–{hi:g} µm per axis (Table 1.1: ≈ 2 µm)",
            f"x {rep['x']:.2f}, y {rep['y']:.2f} µm",
            all(lo <= rep[a] <= hi for a in "xy"),
        ),
        Check(
            "coupling: the axis at rest while the other traces the letter",
            f"≤ {cal.coupling_max_um:g} µm rms (per-axis models, Sec. 2.3)",
            f"x → y {coup['x_to_y']:.2f}, y → x {coup['y_to_x']:.2f} µm",
            max(coup["x_to_y"], coup["y_to_x"]) <= cal.coupling_max_um,
        ),
        Check(
            f"stage 1 on {cal.letter}: T(a_max {a3}) / T(a_max {a1})",
            f"≤ {cal.time_ratio_max:g} (Table 2.2: 0.473 / 0.807 = 0.59)",
            f"{s1['T_s'][1]:.3f} / {s1['T_s'][0]:.3f} = {s1['ratio']:.2f}"
            + ("" if s1["converged"] else " (not converged)"),
            bool(s1["converged"]) and s1["ratio"] <= cal.time_ratio_max,
        ),
    ]


def twin_metrics(values: Mapping[str, Any]) -> dict[str, float]:
    """The MLflow metrics of :func:`twin_checks`' ``values``: ``nominal_<m>``, the letters'
    ``letters_T_at_deviation_s`` (where the curve reaches it), ``repeatability_<axis>_um``,
    ``coupling_<pair>_um`` and ``stage1_time_ratio``."""
    out = {f"nominal_{m}": v for m, v in values["nominal"].items()}
    if values["letters"]["T_at_deviation_s"] is not None:
        out["letters_T_at_deviation_s"] = values["letters"]["T_at_deviation_s"]
    out |= {f"repeatability_{k}_um": v for k, v in values["repeatability_um"].items()}
    out |= {f"coupling_{k}_um": v for k, v in values["coupling_um"].items()}
    return out | {"stage1_time_ratio": values["stage1"]["ratio"]}


def model_checks(linear_sigma_um: Sequence[float], ann_sigma_um: Sequence[float], cal: Any) -> list[Check]:
    """The models' targets: linear sigma / ANN sigma >= ``lti_over_ann_min`` and ANN sigma <=
    ``ann_sigma_max_um`` on each axis (validation data, micrometres)."""
    ratio = [lin / ann for lin, ann in zip(linear_sigma_um, ann_sigma_um)]
    return [
        Check(
            f"linear σ / ANN σ on validation, {ax}",
            f"≥ {cal.lti_over_ann_min:g} (Table 2.1: 15 x, 26 y)",
            f"{linear_sigma_um[k]:.1f} / {ann_sigma_um[k]:.2f} = {ratio[k]:.1f}",
            ratio[k] >= cal.lti_over_ann_min,
        )
        for k, ax in enumerate("xy")
    ] + [
        Check(
            f"ANN σ on validation, {ax}",
            f"≤ {cal.ann_sigma_max_um:g} µm (Table 2.1: 3.2 x, 6.0 y)",
            f"{ann_sigma_um[k]:.2f} µm",
            ann_sigma_um[k] <= cal.ann_sigma_max_um,
        )
        for k, ax in enumerate("xy")
    ]


def enforce(stage: str, checks: Sequence[Check], fail_on_miss: bool) -> None:
    """Raise :class:`CalibrationMiss` if a check fails and ``fail_on_miss``; otherwise print the misses."""
    missed = [c for c in checks if not c.holds]
    if not missed:
        return
    if fail_on_miss:
        raise CalibrationMiss(stage, missed)
    print(
        f"{stage}: calibration targets missed (plant.calibration.fail_on_miss is off): "
        + "; ".join(c.name for c in missed)
    )
