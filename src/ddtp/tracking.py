"""MLflow tracking: one run per stage execution, child runs for the points of a sweep.

By default runs go to an embedded SQLite database at the project root (``mlflow.db``; MLflow 3
refuses the old ``./mlruns`` file store) with artifacts in a gitignored folder that is set
explicitly (``mlartifacts/``).  ``MLFLOW_TRACKING_URI`` overrides both (e.g. a team server with
a PostgreSQL backend).  Each run carries the composed config as params, the stage's metrics,
its figures and tables as artifacts, and tags for the git commit and the stage name.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import subprocess
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config

PARENT_RUN_FILE = "mlflow_parent_run_id"


def flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """Flatten nested dataclasses/dicts into dotted keys (lists become strings)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        obj = dataclasses.asdict(obj)
    out: dict[str, Any] = {}
    if isinstance(obj, Mapping):
        for k, v in obj.items():
            out.update(flatten(v, f"{prefix}{k}."))
        return out
    out[prefix[:-1]] = obj
    return out


def git_commit(root: Path) -> str:
    """The commit of the working tree, with ``-dirty`` if tracked files changed."""
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            # the pipeline's own committed outputs (dvc.lock, reports/) change during a repro
            ["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":!dvc.lock", ":!reports"],
            cwd=root, capture_output=True, text=True
        ).stdout.strip()
        return sha + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def tracking_uri(cfg: Config, root: Path) -> str:
    """``MLFLOW_TRACKING_URI`` if set, else the project's SQLite database."""
    env = os.environ.get("MLFLOW_TRACKING_URI")
    if env:
        return env
    return f"sqlite:///{(Path(root) / cfg.tracking.db_file).resolve()}"


class RunLogger:
    """What a stage logs into its run; a no-op when tracking is disabled."""

    def __init__(self, active: bool) -> None:
        self.active = active
        self.run_id: str | None = None
        self.base_tags: dict[str, str] = {}
        self.experiment_id: str | None = None

    def metrics(self, values: Mapping[str, float], step: int | None = None) -> None:
        if not self.active:
            return
        import mlflow

        clean = {k: float(v) for k, v in values.items() if v is not None}
        mlflow.log_metrics(clean, step=step)

    def artifact(self, path: str | os.PathLike[str], folder: str | None = None) -> None:
        if not self.active:
            return
        import mlflow

        mlflow.log_artifact(str(path), artifact_path=folder)

    def tags(self, values: Mapping[str, str]) -> None:
        if not self.active:
            return
        import mlflow

        mlflow.set_tags(dict(values))

    @contextlib.contextmanager
    def child(self, name: str, params: Mapping[str, Any] | None = None) -> Iterator[RunLogger]:
        """A nested run under this one (one point of a campaign: its metric history shows as a curve)."""
        if not self.active:
            yield RunLogger(active=False)
            return
        import mlflow

        tags = {"mlflow.parentRunId": self.run_id or "", "campaign_point": name,
                **{k: v for k, v in self.base_tags.items() if k in ("stage", "git_commit", "profile")}}
        with mlflow.start_run(experiment_id=self.experiment_id, run_name=name, nested=True, tags=tags) as run:
            if params:
                mlflow.log_params({k: str(v)[:500] for k, v in params.items()})
            sub = RunLogger(active=True)
            sub.run_id = run.info.run_id
            sub.base_tags = dict(tags)
            sub.experiment_id = self.experiment_id
            yield sub


def _experiment_id(cfg: Config, root: Path, user_uri: str | None) -> str:
    import mlflow

    name = cfg.tracking.experiment
    exp = mlflow.get_experiment_by_name(name)
    if exp is not None:
        return str(exp.experiment_id)
    # on the project's own SQLite store the artifact folder is set explicitly (MLflow would
    # default to ./mlruns relative to the cwd); a user's server decides its own
    location = None if user_uri else (Path(root) / cfg.tracking.artifact_dir).resolve().as_uri()
    return str(mlflow.create_experiment(name, artifact_location=location))


@contextlib.contextmanager
def stage_run(cfg: Config, ctx: StageContext, extra_tags: Mapping[str, str] | None = None) -> Iterator[RunLogger]:
    """Open the stage's MLflow run (a child run inside a sweep) and log the config as params."""
    if not cfg.tracking.enabled:
        yield RunLogger(active=False)
        return
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    import mlflow

    user_uri = os.environ.get("MLFLOW_TRACKING_URI")  # read first: set_tracking_uri exports it
    mlflow.set_tracking_uri(tracking_uri(cfg, ctx.root))
    exp_id = _experiment_id(cfg, ctx.root, user_uri)
    tags = {"stage": ctx.stage, "git_commit": git_commit(ctx.root), "profile": cfg.profile_name}
    tags.update(extra_tags or {})
    parent = _sweep_parent(cfg, ctx, exp_id)
    if parent:
        tags["mlflow.parentRunId"] = parent
    with mlflow.start_run(experiment_id=exp_id, run_name=ctx.stage, tags=tags) as run:
        params = {k: str(v)[:500] for k, v in flatten(cfg).items()}
        items = list(params.items())
        for lo in range(0, len(items), 100):
            mlflow.log_params(dict(items[lo : lo + 100]))
        logger = RunLogger(active=True)
        logger.run_id = run.info.run_id
        logger.base_tags = dict(tags)
        logger.experiment_id = exp_id
        yield logger


def _sweep_parent(cfg: Config, ctx: StageContext, exp_id: str) -> str | None:
    """The parent run of a sweep, created once by the first job that gets here."""
    if ctx.sweep_dir is None:
        return None
    import fcntl

    import mlflow
    from mlflow.tracking import MlflowClient

    ctx.sweep_dir.mkdir(parents=True, exist_ok=True)
    marker = ctx.sweep_dir / PARENT_RUN_FILE
    with open(ctx.sweep_dir / ".mlflow_parent.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if marker.is_file():
            return marker.read_text().strip()
        client = MlflowClient(tracking_uri=mlflow.get_tracking_uri())
        run = client.create_run(
            exp_id,
            run_name=f"{ctx.stage}-sweep",
            tags={"stage": ctx.stage, "sweep_dir": str(ctx.sweep_dir), "git_commit": git_commit(ctx.root)},
        )
        client.set_terminated(run.info.run_id)
        marker.write_text(run.info.run_id)
        return str(run.info.run_id)
