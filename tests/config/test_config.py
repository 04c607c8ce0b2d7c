"""Config validation and the stage CLI's one-line errors (bad input)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT, smoke_config
from ddtp.errors import ConfigError


def test_smoke_profile_composes(cfg):
    assert cfg.profile_name == "smoke"
    assert cfg.model.history == 200
    assert cfg.excitation.random.count < 50


@pytest.mark.parametrize(
    "override, key",
    [
        ("+plant.x.friction=1", "plant.x.friction"),  # unknown key
        ("plant.x.mass_kg=heavy", "plant.x.mass_kg"),  # wrong type
        ("plant.limits.a_abs_max_m_s2=-1", "plant.limits.a_abs_max_m_s2"),  # negative limit
        ("plant.x.force_max_n=0", "plant.x.force_max_n"),  # zero limit
        ("excitation.random.a_max_m_s2=[3.0,1.0]", "excitation.random.a_max_m_s2"),  # decreasing range
        ("sysid.focus=both", "sysid.focus"),  # not a choice
        ("plant.log_rate_hz=300", "plant.log_rate_hz"),  # not a multiple of the input rate
        ("plant.workspace.x_min_m=0.5", "plant.workspace.x_min_m"),  # min above max
        ("plant.limits.a_recommended_m_s2=50", "plant.limits.a_recommended_m_s2"),  # above the absolute limit
        # the library's settings types are the schema: their ranges are checked with the key's name
        ("drone.lidar.step_m=-0.1", "drone.lidar.step_m"),
        ("ilc.settings.eta0=1.5", "ilc.settings.eta0"),
        ("ilc.seeds=[]", "ilc.seeds"),  # no noise stream
        ("ilc.seeds=[0,0]", "ilc.seeds"),  # the same stream twice
        ("ilc.seeds=[-1]", "ilc.seeds"),
        ("optim.stage1.end_condition=later", "optim.stage1.end_condition"),
        ("optim.stage2.jacobian_samples=0", "optim.stage2.jacobian_samples"),
        ("+drone.map.colour=red", "drone.map.colour"),
    ],
)
def test_bad_config_values_are_refused_with_the_key(override, key):
    with pytest.raises(ConfigError) as err:
        smoke_config(override)
    assert key in str(err.value)


def test_a_value_the_yaml_leaves_to_the_library_default_is_one_place_and_overridable():

    from ddtp.drone.lidar import Lidar
    from ddtp.ilc.settings import ILCSettings
    from ddtp.optim.settings import Stage2Settings

    cfg = smoke_config()
    # conf/ sets none of these: the value is the library's default, the same object type the library takes
    assert isinstance(cfg.drone.lidar, Lidar) and cfg.drone.lidar.step_m == Lidar().step_m
    assert isinstance(cfg.optim.stage2, Stage2Settings) and cfg.optim.stage2 == Stage2Settings()
    # the ILC's rate and workspace are the plant's (interpolated in conf/ilc), the rest the defaults
    s = cfg.ilc.settings
    assert s.rate_hz == cfg.plant.input_rate_hz and list(s.workspace_m) == [
        cfg.plant.workspace.x_min_m,
        cfg.plant.workspace.x_max_m,
        cfg.plant.workspace.y_min_m,
        cfg.plant.workspace.y_max_m,
    ]
    assert s == ILCSettings(rate_hz=s.rate_hz, workspace_m=s.workspace_m)
    # and an override reaches it without a "+", as for a key the YAML writes
    assert smoke_config("drone.lidar.step_m=0.2").drone.lidar.step_m == 0.2
    assert smoke_config("ilc.settings.c=0.3").ilc.settings.c == 0.3


def run_stage(tmp_path, *args: str):
    # outputs redirected to tmp_path, so a regression cannot overwrite the project's files
    outs = [f"paths.geometry={tmp_path}/c.parquet", f"paths.figures_dir={tmp_path}", f"paths.metrics_dir={tmp_path}"]
    return subprocess.run(
        [sys.executable, str(ROOT / "stages" / "geometry.py"), *outs, *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize(
    "override, key",
    [
        ("plant.workspace.x_max_m=abc", "plant.workspace.x_max_m"),
        ("geometry.letters.font_size_m=0", "geometry.letters.font_size_m"),
        ("+geometry.colour=red", "geometry.colour"),
        ("geometry.nope=1", "geometry.nope"),
    ],
)
def test_stage_cli_prints_one_error_line_and_exits_nonzero(override, key, tmp_path):
    res = run_stage(tmp_path, "profile=smoke", "tracking.enabled=false", override)
    assert res.returncode == 2
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("error: ") and key in lines[0]
    assert res.stdout == ""
    assert list(tmp_path.iterdir()) == []


def test_profile_comes_from_params_yaml():
    from ddtp.config import read_profile

    assert read_profile(ROOT) in ("smoke", "default", "full")


def test_load_caches_the_validated_config_and_sees_every_change(tmp_path):
    """load() returns the cached Config for the same files and overrides, and composes again when
    a YAML file or the overrides change (the cache key covers both)."""
    import shutil

    from ddtp.config import load
    from ddtp.config.load import CACHE_DIR

    shutil.copytree(ROOT / "conf", tmp_path / "conf")
    (tmp_path / "params.yaml").write_text("profile: smoke\n")
    first = load(tmp_path)
    assert first.workers == 1  # the profile's value (it follows _self_)
    assert len(list((tmp_path / CACHE_DIR).glob("*.pkl"))) == 1
    assert load(tmp_path) == first  # from the cache
    assert load(tmp_path, ["workers=2"]).workers == 2
    plant = tmp_path / "conf/plant/stage_twin.yaml"
    plant.write_text(plant.read_text().replace("control_rate_hz: 10000", "control_rate_hz: 8000"))
    assert load(tmp_path).plant.control_rate_hz == 8000
    assert len(list((tmp_path / CACHE_DIR).glob("*.pkl"))) == 3


def test_the_cache_key_covers_the_library_defaults_the_schema_takes():
    """A library settings type's default is a value (drone.lidar.step_m is Lidar's): its source file is
    part of the cache key, so editing the default cannot leave a stale cached Config."""
    import ddtp.drone.lidar
    import ddtp.ilc.settings
    import ddtp.optim.settings
    from ddtp.config.load import cache_files

    files = {f.resolve() for f in cache_files(ROOT)}
    for module in (ddtp.drone.lidar, ddtp.ilc.settings, ddtp.optim.settings):
        assert Path(module.__file__).resolve() in files


def _schema_defaults(cls: type, prefix: str = "") -> dict[str, object]:
    """Every field of a (nested) schema dataclass that has a default, under its dotted key."""
    import dataclasses
    import typing

    from omegaconf import MISSING

    out: dict[str, object] = {}
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            out.update(_schema_defaults(hints[f.name], f"{prefix}{f.name}."))
        elif f.default is not dataclasses.MISSING and f.default is not MISSING:
            out[prefix + f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            out[prefix + f.name] = f.default_factory()
    return out


def _yaml_values(path):
    """A conf file's leaf values under their config keys (its ``# @package``, else its group's)."""
    import re

    import yaml

    text = path.read_text()
    rel = path.relative_to(ROOT / "conf")
    m = re.search(r"^# @package (\S+)", text, re.M)
    package = m.group(1) if m else ".".join(rel.parts[:-1])
    prefix = "" if package == "_global_" else f"{package}."

    def walk(d, pre):
        for k, v in d.items():
            if isinstance(v, dict) and v:
                yield from walk(v, f"{pre}{k}.")
            else:
                yield f"{pre}{k}", v

    return dict(walk(yaml.safe_load(text) or {}, prefix))


def test_no_conf_value_repeats_the_default_of_the_field_it_sets():
    """One value, one place: where a schema field has a default (a library settings type's), the
    YAML sets only what differs from it, so the two can never drift apart unseen."""
    from ddtp.config.schema import Config
    from ddtp.optim.settings import Stage2Settings

    defaults = _schema_defaults(Config)
    # the walk reaches the library settings nested in the schema
    assert defaults["optim.stage2.input_smoothness"] == Stage2Settings().input_smoothness
    repeated = [
        f"{p.relative_to(ROOT)}: {key} = {value!r}"
        for p in sorted((ROOT / "conf").rglob("*.yaml"))
        if "hydra" not in p.parts and p.name not in ("config.yaml", "paths.yaml")
        for key, value in _yaml_values(p).items()
        if key in defaults and defaults[key] == value
    ]
    assert not repeated, repeated
