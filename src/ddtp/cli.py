"""Entry point shared by the stage scripts in ``stages/``.

Each stage script is a Hydra app (``python stages/<stage>.py key=value``, sweeps with ``-m``)
whose task only validates the config and calls one typed function ``run(cfg, ctx)`` from
:mod:`ddtp.pipeline`.  This module supplies what every stage needs around that call:

- the profile: when no ``profile=`` override is given, the one in ``params.yaml`` is used, so
  ``params.yaml`` is the single place where the pipeline's profile is chosen;
- bad input: config errors, missing or invalid files and refused inputs stop the stage with one
  ``error: ...`` line on stderr and exit code 2, before any output is written (a single run is
  composed and validated by Hydra's compose API, so even an unknown override gives one line; a
  single run does not start Hydra's app, sweeps and ``--cfg``/``--help`` do);
- threads: torch and BLAS run on ``threads`` threads (``conf/config.yaml``; :func:`ddtp.parallel.set_threads`:
  why the count is fixed);
- outputs: in a sweep each job writes under its own ``multirun/...`` folder and logs an MLflow
  child run under the sweep's parent run;
- the end: a stage that succeeded exits without the interpreter's teardown of the modules it loaded
  (:func:`ddtp.stage_server.exit_without_teardown`: about a second of CPU per stage started cold).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from ddtp.config import load, read_profile, validate
from ddtp.config.load import conf_dir, register_schema
from ddtp.config.schema import Config
from ddtp.errors import ArgumentError, ConfigError, DdtpError
from ddtp.parallel import set_threads
from ddtp.stage_server import exit_without_teardown


@dataclass(frozen=True)
class StageContext:
    """Where a stage reads and writes.

    Attributes
    ----------
    stage
        The stage name (as in ``dvc.yaml``); also the MLflow run name and tag.
    root
        The project root: inputs are read relative to it.
    out_root
        Outputs are written relative to it: ``root`` for a single run, the job's folder under
        ``multirun/`` in a sweep.
    sweep_dir
        The sweep folder in a multirun (holds the parent MLflow run id), else ``None``.
    """

    stage: str
    root: Path
    out_root: Path
    sweep_dir: Path | None = None
    started_s: float = 0.0  # time.time() when the stage started (its MLflow run starts then)

    def inp(self, relative: str) -> Path:
        return self.root / relative

    def out(self, relative: str) -> Path:
        return self.out_root / relative


StageFn = Callable[[Config, StageContext], Any]

_HYDRA_FLAGS = ("-m", "--multirun", "--cfg", "-c", "--help", "-h", "--hydra-help", "--info", "-i")


@contextmanager
def config_keys(**keys: str) -> Iterator[None]:
    """Map the library's :class:`~ddtp.errors.ArgumentError` for an argument set from config to a
    :class:`~ddtp.errors.ConfigError` naming the key: ``with config_keys(rect="drone.planners.square_wave.rect"):``."""
    try:
        yield
    except ArgumentError as exc:
        if exc.argument not in keys:
            raise
        raise ConfigError(keys[exc.argument], exc.message) from exc


@contextmanager
def config_group(group: str) -> Iterator[None]:
    """Map every :class:`~ddtp.errors.ArgumentError` of a library call given a whole config group
    (its settings object) to a :class:`~ddtp.errors.ConfigError` naming ``<group>.<argument>``."""
    try:
        yield
    except ArgumentError as exc:
        raise ConfigError(f"{group}.{exc.argument}", exc.message) from exc


def fail(exc: BaseException) -> None:
    """Print one error line and exit with the error's code."""
    print(f"error: {exc}", file=sys.stderr)
    sys.exit(getattr(exc, "exit_code", 2))


def stage_main(run: StageFn, stage: str, script_file: str) -> NoReturn:
    """Run ``run`` as the Hydra app of a stage script.

    Parameters
    ----------
    run
        The stage's typed function ``run(cfg, ctx)``.
    stage
        Stage name.
    script_file
        ``__file__`` of the stage script; the project root is its folder's parent.
    """
    import hydra
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from omegaconf import DictConfig

    started = time.time()
    root = Path(script_file).resolve().parents[1]
    args = sys.argv[1:]
    overrides = [a for a in args if not a.startswith("-")]
    if not any(o.lstrip("+~").startswith("profile=") for o in overrides):
        try:
            sys.argv.append(f"profile={read_profile(root)}")
        except DdtpError as exc:
            fail(exc)
        overrides = [a for a in sys.argv[1:] if not a.startswith("-")]
    if not any(a in _HYDRA_FLAGS for a in args):
        # a single run: the config composed once (Hydra's compose API) and validated before anything
        # runs; Hydra's app machinery (a second composition, its run folder, logging set-up) adds
        # only start-up time here, and is used for sweeps and the --cfg / --help flags
        try:
            cfg = load(root, overrides)
            set_threads(cfg.threads)
            run(cfg, StageContext(stage, root, root, started_s=started))
        except DdtpError as exc:
            fail(exc)
        exit_without_teardown(0)

    register_schema()

    @hydra.main(config_path=str(conf_dir(root)), config_name="config", version_base="1.3")
    def _task(cfg: DictConfig) -> None:
        hc = HydraConfig.get()
        if hc.mode == RunMode.MULTIRUN:
            ctx = StageContext(stage, root, Path(hc.runtime.output_dir), Path(hc.sweep.dir), started_s=time.time())
        else:
            ctx = StageContext(stage, root, root, started_s=started)
        try:
            typed = validate(cfg)
            set_threads(typed.threads)
            run(typed, ctx)
        except DdtpError as exc:
            fail(exc)

    _task()
    exit_without_teardown(0)
