"""Names the stages share: output file tags, run labels, shape groups (one definition each).

Kept apart from the stage modules so that a stage reading another's outputs needs only these
names, not the other stage's imports (torch, CasADi).
"""

from __future__ import annotations

# the stage's two axes, in the order every array's axis index follows
AXES = ("x", "y")

# the test shapes of Sec. 2.5 in the thesis's two groups (Fig. 2.11, the headline numbers)
CH2_GROUPS = {"letters": ("letter_u", "letter_r", "letter_c", "letter_h"), "airfoil": ("airfoil",)}


def a_max_tag(a_max: float) -> str:
    """``a_max_<a>``: the ch2_results outputs at one a_max (dvc.yaml's ``a_max_${item}``)."""
    return f"a_max_{a_max:g}"


def ilc_run_label(gradient: str, init: str, c: float) -> str:
    """One OB-ILC run of a campaign: gradient model / initialisation / step-size rate."""
    return f"{gradient}/{init}/c{c:g}"


def checkpoint_name(model: str, generation: int) -> str:
    """``<model>_gen<k>``: an ANN pair's folder under ``paths.ann_dir`` and its training metrics'
    name (``train_<model>_gen<k>.json``)."""
    return f"{model}_gen{generation}"
