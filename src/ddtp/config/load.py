"""Compose and validate configurations.

:func:`validate` turns a composed Hydra ``DictConfig`` into a typed :class:`Config`: unknown
keys and wrong types fail with the key's full name; range checks declared in the schema's field
metadata follow.  :func:`compose` builds a config with Hydra's compose API (tests, notebooks).
:func:`load` does both, and keeps the validated result in ``.ddtp-cache/config/`` under a hash of
every file it was built from (``conf/``, ``params.yaml``, this package's sources and those of the
library's settings types, whose defaults are values) and the overrides: composing and validating
cost about 1.5 s of every stage's start.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import pickle
import re
import sys
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import omegaconf
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ddtp.config.schema import Config
from ddtp.errors import ConfigError


def _one_line(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def validate(cfg: DictConfig | dict[str, Any]) -> Config:
    """Check a composed config against the schema and return it as typed dataclasses.

    Raises
    ------
    ConfigError
        Naming the first offending key: unknown, missing, of the wrong type, or out of range.
    """
    raw = cfg if isinstance(cfg, DictConfig) else OmegaConf.create(cfg)
    raw = OmegaConf.masked_copy(raw, [k for k in raw.keys() if k != "hydra"]) if "hydra" in raw else raw
    # as plain data: a composed config is typed already (conf/config.yaml starts from the schema), and
    # a key added to it with "+" must fail here like any unknown key
    raw = OmegaConf.create(OmegaConf.to_container(raw, resolve=False))
    schema = OmegaConf.structured(Config)
    try:
        merged = OmegaConf.merge(schema, raw)
        missing = sorted(_missing_keys(merged))
        if missing:
            raise ConfigError(missing[0], "is required but has no value (set it in conf/ or a profile)")
        obj = OmegaConf.to_object(merged)
    except ConfigError:
        raise
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", None) or "?"
        raise ConfigError(str(key), _one_line(exc)) from exc
    assert isinstance(obj, Config)
    _check_ranges(obj, "")
    _check_consistency(obj)
    return obj


def _check_consistency(cfg: Config) -> None:
    """Cross-field rules that single-field ranges cannot express."""
    p = cfg.plant
    if p.control_rate_hz % p.input_rate_hz:
        raise ConfigError(
            "plant.input_rate_hz", f"must divide plant.control_rate_hz ({p.control_rate_hz}), got {p.input_rate_hz}"
        )
    if p.control_rate_hz % p.log_rate_hz or p.log_rate_hz % p.input_rate_hz:
        raise ConfigError(
            "plant.log_rate_hz",
            f"must be a multiple of plant.input_rate_hz ({p.input_rate_hz}) that divides "
            f"plant.control_rate_hz ({p.control_rate_hz}), got {p.log_rate_hz}",
        )
    w = p.workspace
    for axis, lo, hi in (("x", w.x_min_m, w.x_max_m), ("y", w.y_min_m, w.y_max_m)):
        if lo >= hi:
            raise ConfigError(
                f"plant.workspace.{axis}_min_m", f"must be below plant.workspace.{axis}_max_m ({hi}), got {lo}"
            )
    if p.limits.a_recommended_m_s2 > p.limits.a_abs_max_m_s2:
        raise ConfigError(
            "plant.limits.a_recommended_m_s2",
            f"must not exceed plant.limits.a_abs_max_m_s2 ({p.limits.a_abs_max_m_s2}), got {p.limits.a_recommended_m_s2}",
        )
    owner: dict[str, str] = {}
    for name, stages in cfg.tracking.experiments.items():
        for stage in stages:
            if stage in owner:
                raise ConfigError(
                    f"tracking.experiments.{name}", f"stage {stage!r} is listed under {owner[stage]!r} too"
                )
            owner[stage] = name
    a = cfg.optim.a_max_m_s2
    if not a > 0 or a > p.limits.a_abs_max_m_s2:
        raise ConfigError(
            "optim.a_max_m_s2",
            f"must be > 0 and at most the machine's absolute limit "
            f"plant.limits.a_abs_max_m_s2 ({p.limits.a_abs_max_m_s2} m/s^2), got {a}",
        )
    s2 = cfg.optim.stage2
    if s2.horizon_commit_samples is not None and (
        s2.horizon_samples is None or s2.horizon_commit_samples > s2.horizon_samples
    ):
        raise ConfigError(
            "optim.stage2.horizon_commit_samples",
            f"must be at most optim.stage2.horizon_samples ({s2.horizon_samples}): a window may not skip inputs, "
            f"got {s2.horizon_commit_samples}",
        )
    _check_ilc(cfg)
    if cfg.model.rate_hz != p.log_rate_hz:
        raise ConfigError(
            "model.rate_hz",
            f"must equal plant.log_rate_hz ({p.log_rate_hz}): the models learn from the logs, got {cfg.model.rate_hz}",
        )


ILC_INITS = ("constant_speed", "stage1")


def _check_ilc(cfg: Config) -> None:
    """The ILC campaigns name durations, inits and gradient models that exist."""
    c = cfg.ilc
    if c.campaign not in c.campaigns:
        raise ConfigError("ilc.campaign", f"must be one of {sorted(c.campaigns)}, got {c.campaign!r}")
    stage2 = tuple(f"stage2_{k}" for k in c.inits.stage2)
    for name, camp in c.campaigns.items():
        key = f"ilc.campaigns.{name}"
        if camp.duration not in c.durations_s:
            raise ConfigError(f"{key}.duration", f"must be one of {sorted(c.durations_s)}, got {camp.duration!r}")
        for init in camp.inits:
            if init not in ILC_INITS + stage2:
                raise ConfigError(f"{key}.inits", f"must name inits among {list(ILC_INITS + stage2)}, got {init!r}")
        for g in camp.gradients:
            if g not in c.gradients:
                raise ConfigError(
                    f"{key}.gradients", f"must name models among {sorted(c.gradients)} (ilc.gradients), got {g!r}"
                )
    if set(c.processes) != {"nl2", "twin"}:
        raise ConfigError("ilc.processes", f"must define exactly nl2 and twin, got {sorted(c.processes)}")
    nl2 = c.processes["nl2"]
    if not nl2.model or nl2.disturbance_um is None or nl2.disturbance_um < 0:
        raise ConfigError("ilc.processes.nl2", "needs model (the true network) and disturbance_um >= 0")
    for name, g in c.gradients.items():
        if not isinstance(g, dict) or "_target_" not in g or "path" not in g:
            raise ConfigError(f"ilc.gradients.{name}", "needs _target_ (a ddtp.ilc.gradients loader) and path")
    for name, t in c.durations_s.items():
        if not t > 0:
            raise ConfigError(f"ilc.durations_s.{name}", f"must be > 0, got {t}")
    if not c.seeds or len(set(c.seeds)) != len(c.seeds):
        raise ConfigError("ilc.seeds", f"must list one or more distinct noise streams, got {list(c.seeds)}")


def _missing_keys(cfg: DictConfig, prefix: str = "") -> list[str]:
    out: list[str] = []
    for key in cfg.keys():
        full = f"{prefix}{key}"
        if OmegaConf.is_missing(cfg, key):
            out.append(full)
            continue
        node = cfg._get_node(key)  # noqa: SLF001 - OmegaConf has no public node accessor
        if isinstance(node, DictConfig):
            out.extend(_missing_keys(node, full + "."))
    return out


def _check_ranges(obj: Any, prefix: str) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            _check_ranges(value, key + ".")
            continue
        if isinstance(value, list | tuple) and value and all(dataclasses.is_dataclass(v) for v in value):
            for i, item in enumerate(value):  # a list of settings (report.claims): each entry, by its index
                _check_ranges(item, f"{key}[{i}].")
            continue
        meta = f.metadata
        if not meta or value is None:
            continue
        items = list(value) if isinstance(value, list | tuple) else [value]
        for item in items:
            if "gt" in meta and not item > meta["gt"]:
                raise ConfigError(key, f"must be > {meta['gt']}, got {item}")
            if "ge" in meta and not item >= meta["ge"]:
                raise ConfigError(key, f"must be >= {meta['ge']}, got {item}")
            if "lt" in meta and not item < meta["lt"]:
                raise ConfigError(key, f"must be < {meta['lt']}, got {item}")
            if "le" in meta and not item <= meta["le"]:
                raise ConfigError(key, f"must be <= {meta['le']}, got {item}")
            if "choices" in meta and item not in meta["choices"]:
                raise ConfigError(key, f"must be one of {list(meta['choices'])}, got {item!r}")
            if meta.get("name") and not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", str(item)):
                raise ConfigError(key, f"must be a name of letters, digits and _ (it names files), got {item!r}")
        if meta.get("increasing"):
            if len(items) != 2 or items[0] > items[1]:
                raise ConfigError(key, f"must be a range [lo, hi] with lo <= hi, got {items}")


def conf_dir(root: Path) -> Path:
    """The ``conf/`` directory of a project root."""
    return Path(root).resolve() / "conf"


def read_profile(root: Path) -> str:
    """The profile chosen in ``params.yaml`` (the one place the pipeline's profile is set)."""
    params = Path(root) / "params.yaml"
    if not params.is_file():
        raise ConfigError("profile", f"no params.yaml at {params}; expected 'profile: <smoke|default|full>'")
    data = OmegaConf.load(params)
    if "profile" not in data:
        raise ConfigError("profile", f"{params} has no 'profile' key")
    return str(data.profile)


SCHEMA_NAME = "ddtp_schema"  # conf/config.yaml's first default: the schema every YAML merges into


def register_schema() -> None:
    """Store :class:`Config` in Hydra's ConfigStore as ``ddtp_schema``, the base of ``conf/config.yaml``:
    the composed config then holds every key of the schema, so a value the YAML leaves to a library
    default (``drone.lidar.step_m``) is overridden like any other (``drone.lidar.step_m=0.2``, no ``+``)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name=SCHEMA_NAME, node=Config)


def compose(root: Path, overrides: Sequence[str] = (), config_name: str = "config") -> DictConfig:
    """Compose ``conf/<config_name>.yaml`` with Hydra's compose API (no working-dir change).

    If no ``profile=`` override is given, the profile of ``params.yaml`` is used.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    register_schema()
    ov = list(overrides)
    if not any(o.lstrip("+~").startswith("profile=") for o in ov):
        ov.append(f"profile={read_profile(root)}")
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir(root)), version_base="1.3"):
        return hydra_compose(config_name=config_name, overrides=ov)


CACHE_DIR = ".ddtp-cache/config"  # under the project root; ignored by git and DVC


def schema_sources() -> list[Path]:
    """The source files of every dataclass the schema is built from: this package's and the library's
    settings types (``ddtp.optim.settings``, ``ddtp.drone.lidar``, ...), whose defaults are values."""
    seen: set[type] = set()
    todo: list[Any] = [Config]
    while todo:
        tp = todo.pop()
        if dataclasses.is_dataclass(tp) and isinstance(tp, type):
            if tp in seen:
                continue
            seen.add(tp)
            todo.extend(typing.get_type_hints(tp).values())
            todo.extend(b for b in tp.__mro__[1:] if dataclasses.is_dataclass(b))  # Stage1Config's base
        else:
            todo.extend(typing.get_args(tp))  # list[X], dict[str, X], X | None
    return sorted({Path(sys.modules[c.__module__].__file__).resolve() for c in seen})  # type: ignore[arg-type]


def cache_files(root: Path) -> list[Path]:
    """What :func:`load` reads: the YAML under ``conf/``, ``params.yaml``, this package's sources
    (schema and checks) and those of the library's settings types the schema uses."""
    root = Path(root).resolve()
    here = Path(__file__).resolve().parent
    own = sorted(here.glob("*.py"))
    return [
        *sorted(conf_dir(root).rglob("*.yaml")),
        root / "params.yaml",
        *own,
        *[f for f in schema_sources() if f not in own],
    ]


def cache_key(root: Path, overrides: Sequence[str] = ()) -> str:
    """Hash of every file in :func:`cache_files`, OmegaConf's version, and the overrides in order: a
    changed library default (``Lidar.step_m``) makes a new key like a changed YAML value."""
    h = hashlib.sha256(f"omegaconf {omegaconf.__version__}\0{list(overrides)!r}\0".encode())
    for f in cache_files(root):
        h.update(f"{f}\0".encode())
        h.update(f.read_bytes() if f.is_file() else b"(none)")
        h.update(b"\0")
    return h.hexdigest()


def load(root: Path, overrides: Sequence[str] = (), cache: bool = True) -> Config:
    """Compose and validate in one call; the result is cached (see the module's docstring), so a
    second call with the same files and overrides returns an equal Config without Hydra."""
    path = Path(root).resolve() / CACHE_DIR / f"{cache_key(root, overrides)}.pkl" if cache else None
    if path is not None and path.is_file():
        try:
            with path.open("rb") as fh:
                cached = pickle.load(fh)
            if isinstance(cached, Config):
                return cached
        except Exception:  # a truncated or stale file: compose again
            pass
    try:
        cfg = compose(root, overrides)
    except ConfigError:
        raise
    except Exception as exc:  # Hydra raises several types for bad overrides
        raise ConfigError(_override_key(exc), _one_line(exc)) from exc
    out = validate(cfg)
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            with tmp.open("wb") as fh:
                pickle.dump(out, fh, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)
        except OSError:  # a read-only checkout still runs, only without the cache
            pass
    return out


def _override_key(exc: Exception) -> str:
    key = getattr(exc, "full_key", None)
    if key:
        return str(key)
    msg = str(exc)
    if "'" in msg:
        return msg.split("'")[1]
    return "?"
