"""The ILC stages' gradient models: conf/ilc's entries instantiated (hydra.utils.instantiate), their
errors named by config key."""

from __future__ import annotations

import dataclasses

import pytest

from conftest import known_system, smoke_config, toy_model
from ddtp.errors import ConfigError
from ddtp.ilc import ANNGradient, LiftedLinearGradient, SmoothedANNGradient
from ddtp.pipeline.ilc_common import gradient_model


@pytest.fixture
def root(tmp_path):
    known_system().save(tmp_path / "lti.json")
    for ax in ("x", "y"):
        m = toy_model()
        m.spec = dataclasses.replace(m.spec, axis=ax)
        m.save(tmp_path / "ann" / f"{ax}.pt")
    return tmp_path


def _cfg(*overrides):
    ann = ["nl1", "nl2", "nl1_smooth"]
    return smoke_config(
        "plant.input_rate_hz=400",
        "ilc.gradients.lm.path=lti.json",
        *[f"ilc.gradients.{g}.path=ann" for g in ann],
        *overrides,
    )


def test_each_entry_builds_its_model_at_the_machines_rate(root):
    cfg = _cfg()
    lm = gradient_model(cfg, root, "lm")
    assert isinstance(lm, LiftedLinearGradient) and lm.rtol == cfg.ilc.gradients["lm"]["rtol"] and lm.rate_hz == 400
    nl1 = gradient_model(cfg, root, "nl1")
    assert type(nl1) is ANNGradient and nl1.name == "NL1" and [m.spec.axis for m in nl1.models] == ["x", "y"]
    smooth = gradient_model(cfg, root, "nl1_smooth")
    assert isinstance(smooth, SmoothedANNGradient) and smooth.samples == cfg.ilc.gradients["nl1_smooth"]["samples"]


def test_a_bad_entry_names_its_key(root):
    with pytest.raises(ConfigError, match=r"ilc\.gradients\.nl1_smooth\.sigma_m.*sigma_m > 0"):
        gradient_model(_cfg("ilc.gradients.nl1_smooth.sigma_m=0"), root, "nl1_smooth")
    with pytest.raises(ConfigError, match=r"ilc\.gradients\.nl1'.*Nope"):
        gradient_model(_cfg("ilc.gradients.nl1._target_=ddtp.ilc.gradients.Nope"), root, "nl1")
    with pytest.raises(ConfigError, match=r"ilc\.gradients\.lm.*_target_"):
        smoke_config("~ilc.gradients.lm._target_")
