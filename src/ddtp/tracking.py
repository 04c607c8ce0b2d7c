"""MLflow tracking: one run per stage execution, child runs for the points of a sweep.

By default runs go to an embedded SQLite database at the project root (``mlflow.db``; MLflow 3
refuses the old ``./mlruns`` file store) with artifacts in a gitignored folder that is set
explicitly (``mlartifacts/``).  ``MLFLOW_TRACKING_URI`` overrides both (e.g. a team server with
a PostgreSQL backend).  Each run carries the composed config as params, the stage's metrics,
its figures and tables as artifacts, and tags for the git commit and the stage name.

A stage records its run in memory (:class:`RunRecord`) and hands it over when it is done:

- ``tracking.deferred`` (the default for a single run): the record, with copies of its artifact
  files, goes to a spool folder and a detached process (``python -m ddtp.tracking flush``) writes
  it to MLflow while DVC moves on to the next stage.  Importing MLflow and opening its store
  takes 2-3 s, against a few seconds of work for most stages; written later, it overlaps the
  next stage on the other core.  The run's start and end are the stage's own (its Duration in
  the UI is the stage's).  Writers take turns on a file lock (SQLite takes one writer at a time).
  :func:`flush` writes whatever is spooled and waits (``make repro`` and the tests call it).
- sweeps (Hydra multirun) and ``tracking.deferred: false`` write at once, under the same lock.

Each chapter has its experiment (``tracking.experiments``: name -> its stages), created as a
model-training experiment.  Under ``dvc repro`` a stage's data inputs, its deps in ``dvc.yaml``
other than code and params, are logged as MLflow datasets (``Dataset`` inputs with DVC's md5 as
the digest, a Parquet file's schema and row count), resolved by the writer from ``$DVC_STAGE``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import os
import shutil
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config

PARENT_RUN_FILE = "mlflow_parent_run_id"
DVC_STAGE_TAG = "dvc_stage"  # the stage's address in dvc.yaml (``experiments@gen2``), from $DVC_STAGE
# the experiment's kind as MLflow 3 records it (its UI sets the same tag when a user picks one): a
# model-training experiment.  The page the 3.18 UI opens is its own switch, not this tag: a link with
# ``?workflowType=machine_learning`` (README, ``make ui``) opens the runs table, a plain one the GenAI
# overview until the user picks "Model training" once (the browser remembers it)
EXPERIMENT_KIND = ("mlflow.experimentKind", "custom_model_development")
SPOOL_DIR = ".mlflow-spool"  # at the project root, gitignored
_LOCK = "writer.lock"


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
            cwd=root,
            capture_output=True,
            text=True,
        ).stdout.strip()
        return sha + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def experiment_for(cfg: Config, stage: str) -> str:
    """The experiment a stage's runs go to: its chapter's (``tracking.experiments``), else the default."""
    for name, stages in cfg.tracking.experiments.items():
        if stage in stages:
            return name
    return cfg.tracking.experiment


def tracking_uri(cfg: Config, root: Path) -> str:
    """``MLFLOW_TRACKING_URI`` if set, else the project's SQLite database."""
    env = os.environ.get("MLFLOW_TRACKING_URI")
    if env:
        return env
    return f"sqlite:///{(Path(root) / cfg.tracking.db_file).resolve()}"


def _now_ms() -> int:
    return int(time.time() * 1000)


@dataclass
class RunRecord:
    """One MLflow run as a stage logged it: written to MLflow by :func:`write_record`."""

    name: str
    tags: dict[str, str] = field(default_factory=dict)
    params: dict[str, str] = field(default_factory=dict)
    metrics: list[tuple[str, float, int, int]] = field(default_factory=list)  # key, value, step, time (ms)
    artifacts: list[tuple[str, str | None]] = field(default_factory=list)  # file, artifact folder
    children: list[RunRecord] = field(default_factory=list)
    # PyTorch models to log with MLflow's flavour and register: file (torch.save of the module),
    # registered model name, alias, version tags
    models: list[dict[str, Any]] = field(default_factory=list)
    start_ms: int = field(default_factory=_now_ms)
    end_ms: int | None = None
    status: str = "FINISHED"

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> RunRecord:
        return cls(
            name=d["name"],
            tags=dict(d["tags"]),
            params=dict(d["params"]),
            metrics=[tuple(m) for m in d["metrics"]],
            artifacts=[tuple(a) for a in d["artifacts"]],  # type: ignore[misc]
            children=[cls.from_json(c) for c in d["children"]],
            models=list(d.get("models", [])),
            start_ms=d["start_ms"],
            end_ms=d["end_ms"],
            status=d["status"],
        )


class RunLogger:
    """What a stage logs into its run (recorded; written when the stage's run ends); a no-op
    when tracking is disabled."""

    def __init__(self, record: RunRecord | None, files: Path | None = None) -> None:
        self.record = record
        self.active = record is not None
        self._files = files  # where artifact copies go (deferred runs), else None

    def metrics(self, values: Mapping[str, float], step: int | None = None) -> None:
        if self.record is None:
            return
        t = _now_ms()
        self.record.metrics.extend((k, float(v), int(step or 0), t) for k, v in values.items() if v is not None)

    def artifact(self, path: str | os.PathLike[str], folder: str | None = None) -> None:
        if self.record is None:
            return
        src = Path(path)
        if self._files is not None:  # a copy: the file may be rewritten before the run is written
            dst = self._files / uuid.uuid4().hex / src.name
            dst.parent.mkdir(parents=True)
            shutil.copy2(src, dst)
            src = dst
        self.record.artifacts.append((str(src.resolve()), folder))

    def model(
        self, module: Any, registered: str, alias: str | None = None, tags: Mapping[str, str] | None = None
    ) -> None:
        """Log a ``torch.nn.Module`` with MLflow's PyTorch flavour (artifact ``model``) and register it
        as a new version of ``registered``, with ``alias`` pointing at it and ``tags`` on it."""
        if self.record is None:
            return
        import tempfile

        import torch

        folder = self._files if self._files is not None else Path(tempfile.mkdtemp(prefix="ddtp-model-"))
        dst = folder / uuid.uuid4().hex / "model.pt"
        dst.parent.mkdir(parents=True)
        torch.save(module, dst)
        self.record.models.append(
            {"file": str(dst.resolve()), "registered": registered, "alias": alias, "tags": dict(tags or {})}
        )

    def tags(self, values: Mapping[str, str]) -> None:
        if self.record is not None:
            self.record.tags.update({k: str(v) for k, v in values.items()})

    @contextlib.contextmanager
    def child(self, name: str, params: Mapping[str, Any] | None = None) -> Iterator[RunLogger]:
        """A nested run under this one (one point of a campaign: its metric history shows as a curve)."""
        if self.record is None:
            yield RunLogger(None)
            return
        tags = {
            "campaign_point": name,
            **{k: v for k, v in self.record.tags.items() if k in ("stage", "git_commit", "profile")},
        }
        sub = RunRecord(name=name, tags=tags, params={k: str(v)[:500] for k, v in (params or {}).items()})
        self.record.children.append(sub)
        try:
            yield RunLogger(sub, self._files)
        except BaseException:
            sub.status = "FAILED"
            raise
        finally:
            sub.end_ms = _now_ms()


@contextlib.contextmanager
def stage_run(cfg: Config, ctx: StageContext, extra_tags: Mapping[str, str] | None = None) -> Iterator[RunLogger]:
    """The stage's MLflow run (a child run inside a sweep), with the config as params.

    The run starts when the stage started (``ctx.started_s``) and ends when this block does."""
    if not cfg.tracking.enabled:
        yield RunLogger(None)
        return
    tags = {"stage": ctx.stage, "git_commit": git_commit(ctx.root), "profile": cfg.profile_name, **(extra_tags or {})}
    if os.environ.get("DVC_STAGE") and cfg.tracking.datasets:
        tags[DVC_STAGE_TAG] = os.environ["DVC_STAGE"]
    record = RunRecord(
        name=ctx.stage,
        tags=tags,
        params={k: str(v)[:500] for k, v in flatten(cfg).items()},
        start_ms=int(ctx.started_s * 1000) if ctx.started_s else _now_ms(),
    )
    deferred = cfg.tracking.deferred and ctx.sweep_dir is None
    spool = Path(ctx.root) / SPOOL_DIR
    files = spool / "files" if deferred else None
    try:
        yield RunLogger(record, files)
    except BaseException:
        record.status = "FAILED"
        raise
    finally:
        record.end_ms = _now_ms()
        target = {
            "uri": tracking_uri(cfg, ctx.root),
            "experiment": experiment_for(cfg, ctx.stage),
            "root": str(Path(ctx.root).resolve()),
            "artifact_location": None
            if os.environ.get("MLFLOW_TRACKING_URI")
            else (Path(ctx.root) / cfg.tracking.artifact_dir).resolve().as_uri(),
        }
        if deferred:
            _spool(spool, record, target)
        else:
            with _writer_lock(spool):
                parent = _sweep_parent(ctx, target)
                write_record(record, target, parent)


def numeric_leaves(metrics: Mapping[str, Any]) -> dict[str, float]:
    """The int and float leaves of a nested metrics dict, under ``_``-joined keys (lists and
    booleans left out): what :func:`publish` logs when it is not told which values to log."""
    out: dict[str, float] = {}
    for key, v in flatten(metrics).items():
        if isinstance(v, int | float) and not isinstance(v, bool):
            out[key.replace(".", "_")] = float(v)
    return out


def publish(
    cfg: Config,
    ctx: StageContext,
    metrics: Mapping[str, Any] | None = None,
    *,
    name: str | None = None,
    artifacts: Mapping[str | None, Any] | None = None,
    logged: Mapping[str, float] | None = None,
    tags: Mapping[str, str] | None = None,
) -> Path | None:
    """What ends most stages: ``metrics`` written to ``<paths.metrics_dir>/<name>.json`` (``name``
    defaults to the stage's), then the stage's run with ``logged`` (default: the metrics' numeric
    leaves) as its metrics, each file of ``artifacts`` (MLflow folder, or None for the root ->
    a path or a list of paths) and the metrics file as artifacts, and ``tags``.

    Returns the metrics file (None when no metrics were given)."""
    from ddtp.io import write_json

    metrics_file = None
    if metrics is not None:
        metrics_file = ctx.out(cfg.paths.metrics_dir) / f"{name or ctx.stage}.json"
        write_json(metrics_file, metrics)
    with stage_run(cfg, ctx, tags) as log:
        values = logged if logged is not None else numeric_leaves(metrics or {})
        log.metrics(values)
        for folder, paths in (artifacts or {}).items():
            for path in [paths] if isinstance(paths, str | os.PathLike) else paths:
                log.artifact(path, folder)
        if metrics_file is not None:
            log.artifact(metrics_file)
    return metrics_file


# ------------------------------------------------------------------------------ writing ----
def _spool(spool: Path, record: RunRecord, target: dict[str, Any]) -> None:
    """Queue the record and start a detached writer."""
    from ddtp.io import write_text

    spool.mkdir(parents=True, exist_ok=True)
    name = f"{time.time_ns():020d}-{record.name.replace('/', '_')}.json"
    write_text(spool / name, json.dumps({"target": target, "run": record.to_json()}))
    log = open(spool / "writer.log", "a")
    subprocess.Popen(
        [sys.executable, "-m", "ddtp.tracking", "flush", str(spool.parent)],
        stdin=subprocess.DEVNULL,
        stdout=log,
        stderr=log,
        start_new_session=True,
        close_fds=True,
        env={**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true"},
    )


@contextlib.contextmanager
def _writer_lock(spool: Path) -> Iterator[None]:
    spool.mkdir(parents=True, exist_ok=True)
    with open(spool / _LOCK, "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        yield


def flush(root: str | os.PathLike[str]) -> int:
    """Write every spooled run to MLflow (oldest first) and return how many; waits for a writer
    that is at it.  A run that fails to write stays in the spool (the error goes to its log)."""
    spool = Path(root) / SPOOL_DIR
    if not spool.is_dir():
        return 0
    written = 0
    with _writer_lock(spool):
        for path in sorted(spool.glob("*.json")):
            item = json.loads(path.read_text())
            write_record(RunRecord.from_json(item["run"]), item["target"])
            for file, _ in _all_artifacts(RunRecord.from_json(item["run"])):
                shutil.rmtree(Path(file).parent, ignore_errors=True)
            path.unlink()
            written += 1
    return written


def _all_artifacts(record: RunRecord) -> Iterator[tuple[str, str | None]]:
    yield from record.artifacts
    for c in record.children:
        yield from _all_artifacts(c)


def write_record(record: RunRecord, target: Mapping[str, Any], parent_run_id: str | None = None) -> str:
    """Write a run and its children to MLflow; returns the run id."""
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    from mlflow.entities import Metric, Param
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=target["uri"])
    exp = client.get_experiment_by_name(target["experiment"])
    if exp is None:
        exp_id = client.create_experiment(
            target["experiment"], artifact_location=target["artifact_location"], tags=dict([EXPERIMENT_KIND])
        )
    else:
        exp_id = exp.experiment_id
        if EXPERIMENT_KIND[0] not in exp.tags:  # made before the tag was set: tagged now, once
            client.set_experiment_tag(exp_id, *EXPERIMENT_KIND)

    def write(rec: RunRecord, parent: str | None) -> str:
        tags = dict(rec.tags)
        if parent:
            tags["mlflow.parentRunId"] = parent
        run = client.create_run(exp_id, start_time=rec.start_ms, tags=tags, run_name=rec.name)
        rid = run.info.run_id
        params = [Param(k, v) for k, v in rec.params.items()]
        metrics = [Metric(k, v, t, s) for k, v, s, t in rec.metrics]
        for lo in range(0, len(params), 100):  # MLflow's limits per batch: 100 params, 1000 metrics
            client.log_batch(rid, params=params[lo : lo + 100])
        for lo in range(0, len(metrics), 1000):
            client.log_batch(rid, metrics=metrics[lo : lo + 1000])
        for file, folder in rec.artifacts:
            client.log_artifact(rid, file, artifact_path=folder)
        for model in rec.models:
            _log_torch_model(client, rid, model)
        if rec.tags.get(DVC_STAGE_TAG) and target.get("root"):
            datasets = dvc_inputs(Path(target["root"]), rec.tags[DVC_STAGE_TAG])
            if datasets:
                client.log_inputs(rid, datasets=datasets)
        for child in rec.children:
            write(child, rid)
        client.set_terminated(rid, status=rec.status, end_time=rec.end_ms)
        return rid

    return write(record, parent_run_id)


def _log_torch_model(client: Any, run_id: str, model: Mapping[str, Any]) -> None:
    """One :meth:`RunLogger.model` entry: saved with the PyTorch flavour as the run's artifact ``model``,
    registered as a new version (source ``runs:/<run>/model``), aliased and tagged.  Through the client
    only: MLflow's fluent API would set the process's tracking URI (and ``$MLFLOW_TRACKING_URI``)."""
    import tempfile

    import mlflow.pytorch
    import torch
    from mlflow.exceptions import MlflowException

    module = torch.load(model["file"], weights_only=False)  # our own file, written by RunLogger.model
    name = model["registered"]
    with tempfile.TemporaryDirectory() as tmp:
        mlflow.pytorch.save_model(
            module,
            f"{tmp}/model",
            serialization_format="pickle",  # the module calls numpy in forward: not a traceable graph
            # and ddtp itself, installed from this checkout (the module's class is ddtp.registry's)
            pip_requirements=[f"torch=={torch.__version__.split('+')[0]}"],
        )
        client.log_artifacts(run_id, f"{tmp}/model", "model")
    try:
        client.create_registered_model(name)
    except MlflowException as exc:
        if exc.error_code != "RESOURCE_ALREADY_EXISTS":  # registered by an earlier run: go on
            raise
    version = client.create_model_version(name, f"runs:/{run_id}/model", run_id=run_id).version
    for key, value in model["tags"].items():
        client.set_model_version_tag(name, str(version), key, value)
    if model.get("alias"):
        client.set_registered_model_alias(name, model["alias"], str(version))
    shutil.rmtree(Path(model["file"]).parent, ignore_errors=True)


def dvc_inputs(root: Path, address: str) -> list[Any]:
    """The data inputs of DVC stage ``address`` as MLflow ``DatasetInput``s: every dep that is not
    code (``src/``, ``stages/``) or params, digested by DVC (md5, as in ``dvc.lock``), with a Parquet
    file's schema and row count; [] when the stage cannot be resolved (its error is printed)."""
    from dvc.dependency.param import ParamsDependency
    from dvc.repo import Repo
    from mlflow.entities import Dataset, DatasetInput, InputTag

    try:
        with Repo(str(root)) as repo:
            (stage,) = repo.stage.collect(f"{Path(root) / 'dvc.yaml'}:{address}")  # not relative to the cwd
            deps = [d for d in stage.deps if not isinstance(d, ParamsDependency)]
            found = []
            for dep in deps:
                rel = str(dep.def_path)
                if rel.startswith(("src/", "stages/")) or not dep.exists:
                    continue
                found.append((rel, Path(dep.fs_path), dep.get_hash().value))
    except Exception as exc:  # noqa: BLE001 - the run is written without its datasets, never lost
        print(f"ddtp.tracking: no datasets for {address}: {exc}", file=sys.stderr)
        return []
    out = []
    for rel, path, digest in found:
        schema = profile = None
        if path.suffix == ".parquet":
            import pyarrow.parquet as pq

            meta = pq.read_metadata(path)
            cols = [{"name": f.name, "type": str(f.type)} for f in meta.schema.to_arrow_schema()]
            schema, profile = json.dumps({"columns": cols}), json.dumps({"num_rows": meta.num_rows})
        ds = Dataset(rel, str(digest)[:36], "local", json.dumps({"uri": rel}), schema, profile)
        out.append(DatasetInput(ds, [InputTag("mlflow.data.context", "input")]))
    return out


def _sweep_parent(ctx: StageContext, target: Mapping[str, Any]) -> str | None:
    """The parent run of a sweep, created once by the first job that gets here."""
    if ctx.sweep_dir is None:
        return None
    ctx.sweep_dir.mkdir(parents=True, exist_ok=True)
    marker = ctx.sweep_dir / PARENT_RUN_FILE
    with open(ctx.sweep_dir / ".mlflow_parent.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if marker.is_file():
            return marker.read_text().strip()
        parent = RunRecord(
            name=f"{ctx.stage}-sweep",
            tags={"stage": ctx.stage, "sweep_dir": str(ctx.sweep_dir), "git_commit": git_commit(ctx.root)},
        )
        parent.end_ms = parent.start_ms
        rid = write_record(parent, target)
        marker.write_text(rid)
        return rid


def main(argv: list[str] | None = None) -> int:
    """``python -m ddtp.tracking flush [ROOT]``: write the spooled runs (what a stage starts)."""
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] != "flush":
        print("usage: python -m ddtp.tracking flush [project root]", file=sys.stderr)
        return 2
    n = flush(args[1] if len(args) > 1 else ".")
    print(f"ddtp.tracking: {n} run(s) written")
    return 0


if __name__ == "__main__":
    sys.exit(main())
