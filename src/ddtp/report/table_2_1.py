"""Table 2.1's rows: the prediction error e = gamma - gamma_hat of the linear model (2.3) and the ANN
(2.4), mu and sigma per axis in micrometres, ours beside the thesis's.

Ours (:func:`rows`' ``ours``) as ``ddtp.model.accuracy.error_stats`` gives them, per model
(``linear``, ``nonlinear``) and part (``train``, ``validation``, and ``amax1``/``amax3`` where the
letters after optimisation at that a_max were scored); the thesis's from ``thesis_results.yaml``
(``table_2_1.rows``: ``train_val`` is the linear model on its training set and the ANN on its
validation set).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ddtp.names import AXES

MODELS = ("linear", "nonlinear")
A_MAX_COLUMNS = (1, 3)  # Table 2.2's a_max, m/s²: the letters-after-optimisation columns

# the row key -> its header (the thesis's values beside ours; headers repeat under each group)
COLUMNS = dict(model="model", axis="axis", train_mu="train μ", train_sigma="train σ", val_mu="validation μ")
COLUMNS |= dict(val_sigma="validation σ", thesis_train_val_mu="thesis μ", thesis_train_val_sigma="thesis σ")
for _a in A_MAX_COLUMNS:
    COLUMNS |= {f"amax{_a}_mu": f"a_max {_a}: μ", f"amax{_a}_sigma": "σ"}
    COLUMNS |= {f"thesis_amax{_a}_mu": "thesis μ", f"thesis_amax{_a}_sigma": "σ"}


def rows(
    ours: Mapping[str, Mapping[str, Mapping[str, list[float]]]], thesis: Mapping[str, Any]
) -> list[dict[str, Any]]:
    """One row per model and axis: ours (``None`` where an a_max part is missing) beside the thesis's."""
    out = []
    ref = {(r["model"], r["axis"]): r for r in thesis["table_2_1"]["rows"]}
    for model in MODELS:
        for k, ax in enumerate(AXES):
            t = ref[(model, ax)]
            out.append(
                {
                    "model": model,
                    "axis": ax,
                    "train_mu": ours[model]["train"]["mu_um"][k],
                    "train_sigma": ours[model]["train"]["sigma_um"][k],
                    "val_mu": ours[model]["validation"]["mu_um"][k],
                    "val_sigma": ours[model]["validation"]["sigma_um"][k],
                    "thesis_train_val_mu": t["train_val_mu"],
                    "thesis_train_val_sigma": t["train_val_sigma"],
                    **{
                        f"amax{a}_{q}": (ours[model][f"amax{a}"][f"{q}_um"][k] if f"amax{a}" in ours[model] else None)
                        for a in A_MAX_COLUMNS
                        for q in ("mu", "sigma")
                    },
                    "thesis_amax1_mu": t["amax1_mu"],
                    "thesis_amax1_sigma": t["amax1_sigma"],
                    "thesis_amax3_mu": t["amax3_mu"],
                    "thesis_amax3_sigma": t["amax3_sigma"],
                }
            )
    return out


def sigma_ratio(ours: Mapping[str, Mapping[str, Mapping[str, list[float]]]]) -> list[float]:
    """Our linear sigma over our ANN sigma on the same validation trajectories, per axis."""
    lin, ann = ours["linear"]["validation"]["sigma_um"], ours["nonlinear"]["validation"]["sigma_um"]
    return [lin[k] / ann[k] for k in range(len(AXES))]


def thesis_ratio(thesis: Mapping[str, Any]) -> list[float]:
    """The thesis's linear sigma (training set) over its ANN sigma (validation set), per axis."""
    ref = {(r["model"], r["axis"]): r["train_val_sigma"] for r in thesis["table_2_1"]["rows"]}
    return [ref[("linear", ax)] / ref[("nonlinear", ax)] for ax in AXES]


def run_metrics(ours: Mapping[str, Mapping[str, Mapping[str, list[float]]]], ratio: list[float]) -> dict[str, float]:
    """MLflow metrics of the table: ``<model>_<part>_<mu_um|sigma_um>_<axis>`` for every part
    scored and ``sigma_ratio_<axis>`` (:func:`sigma_ratio`)."""
    out = {
        f"{m}_{part}_{s}_{ax}": ours[m][part][s][k]
        for m in ours
        for part in ours[m]
        for s in ("mu_um", "sigma_um")
        for k, ax in enumerate(AXES)
    }
    return out | {f"sigma_ratio_{ax}": ratio[k] for k, ax in enumerate(AXES)}
