"""ddtp.ilc.gradients.from_spec: a gradient model from its spec (a loader of the module, the saved
model's path, the loader's arguments), at the trajectory's rate; a bad spec names its field. Also that
every entry of conf/ilc's gradients builds (the config is the spec)."""

from __future__ import annotations

import dataclasses

import pytest

from conftest import known_system, smoke_config, toy_model
from ddtp.errors import ArgumentError, ModelFileError
from ddtp.ilc import ANNGradient, LiftedLinearGradient, SmoothedANNGradient
from ddtp.ilc.gradients import from_spec, from_specs

LM = {"_target_": "ddtp.ilc.gradients.LiftedLinearGradient.load", "path": "lti.json", "rtol": 1e-3, "name": "LM"}
SMOOTH = {
    "_target_": "ddtp.ilc.gradients.SmoothedANNGradient.load",
    "path": "ann",
    "sigma_m": 2e-5,
    "samples": 3,
    "seed": 1,
}


@pytest.fixture
def root(tmp_path):
    known_system().save(tmp_path / "lti.json")
    for ax in ("x", "y"):
        m = toy_model()
        m.spec = dataclasses.replace(m.spec, axis=ax)
        m.save(tmp_path / "ann" / f"{ax}.pt")
    return tmp_path


def test_a_spec_builds_its_model_at_the_rate_with_its_arguments(root):
    lm = from_spec(LM, 400.0, root)
    assert isinstance(lm, LiftedLinearGradient) and (lm.rtol, lm.rate_hz, lm.name) == (1e-3, 400.0, "LM")
    smooth = from_spec(SMOOTH, 400, root)
    assert isinstance(smooth, SmoothedANNGradient) and (smooth.samples, smooth.seed, smooth.sigma_m) == (3, 1, 2e-5)
    assert [m.spec.axis for m in smooth.models] == ["x", "y"] and smooth.history == toy_model().spec.history
    nl = from_spec({"_target_": "ddtp.ilc.gradients.ANNGradient.load", "path": str(root / "ann")}, 400.0, "/elsewhere")
    assert type(nl) is ANNGradient and nl.name == "TOY"  # an absolute path ignores the root


def test_a_bad_spec_names_its_field(root):
    with pytest.raises(ArgumentError, match=r"'sigma_m'.*sigma_m > 0"):
        from_spec({**SMOOTH, "sigma_m": 0.0}, 400.0, root)
    with pytest.raises(ArgumentError, match=r"'_target_'.*Nope"):
        from_spec({**LM, "_target_": "ddtp.ilc.gradients.Nope"}, 400.0, root)
    with pytest.raises(ArgumentError, match=r"'_target_'.*bogus"):
        from_spec({**LM, "bogus": 1}, 400.0, root)
    for field in ("_target_", "path"):
        with pytest.raises(ArgumentError, match=rf"'{field}'"):
            from_spec({k: v for k, v in LM.items() if k != field}, 400.0, root)
    with pytest.raises(ModelFileError):  # the networks run at 400 Hz, not at the trajectory's rate
        from_spec(SMOOTH, 1000.0, root)


def test_each_config_entry_is_a_spec(root):
    cfg = smoke_config(
        *[f"ilc.gradients.{g}.path={'lti.json' if g == 'lm' else 'ann'}" for g in ("lm", "nl1", "nl2", "nl1_smooth")]
    )
    built = {g: from_spec(spec, 400.0, root) for g, spec in cfg.ilc.gradients.items()}
    assert isinstance(built["lm"], LiftedLinearGradient) and built["lm"].rtol == cfg.ilc.gradients["lm"]["rtol"]
    assert type(built["nl1"]) is ANNGradient and built["nl1"].name == "NL1"
    assert built["nl1_smooth"].samples == cfg.ilc.gradients["nl1_smooth"]["samples"]


def test_the_models_of_a_campaign_by_name_and_a_bad_one_named_with_its_field(root):
    specs = {"lm": LM, "smooth": SMOOTH, "other": {"_target_": "ddtp.ilc.gradients.Nope", "path": "x"}}
    built = from_specs(specs, ["smooth", "lm"], 400.0, root)
    assert list(built) == ["smooth", "lm"] and isinstance(built["lm"], LiftedLinearGradient)
    with pytest.raises(ArgumentError, match=r"'smooth\.sigma_m'.*sigma_m > 0"):
        from_specs({"smooth": {**SMOOTH, "sigma_m": 0.0}}, ["smooth"], 400.0, root)
    with pytest.raises(ArgumentError, match=r"'nl9'.*\['lm', 'other', 'smooth'\]"):
        from_specs(specs, ["lm", "nl9"], 400.0, root)
    with pytest.raises(ArgumentError, match=r"'other\._target_'"):
        from_specs(specs, ["other"], 400.0, root)
