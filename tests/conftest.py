"""Shared fixtures and helpers: the composed smoke-profile config, a quiet MLflow, and the small
systems several test modules use (a known 4-state LTI, stage 1 on a circle, stage 2's toy network)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import torch

from ddtp.geometry.shapes import circle
from ddtp.model.ann import AxisANN, ModelSpec, Scaling
from ddtp.optim import Stage1Problem, Stage1Settings
from ddtp.optim.stage2 import AxisProblem, Stage2Settings
from ddtp.sysid import LTIModel

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
os.environ.setdefault("MLFLOW_SUPPRESS_PRINTING_URL_TO_STDOUT", "true")


GENERATED = ("data/processed/", "data/raw/experiments/", "models/", "multirun/", "mlflow.db", "mlartifacts/")


def copy_checkout(dst: Path) -> Path:
    """The checkout's files as git sees them (tracked and untracked, not ignored), without what the
    pipeline generates: a project to run stages in without touching this one (its compiled caches
    shared with it: :func:`share_caches`)."""
    import shutil
    import subprocess

    files = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    for rel in files:
        src = ROOT / rel
        if src.is_file() and not rel.startswith(GENERATED):
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)
    share_caches(ROOT, dst)
    return dst


def share_caches(src_root: Path, dst_root: Path) -> int:
    """Make each ``__pycache__`` of ``dst_root/src`` a link to the same folder of ``src_root/src`` (made if
    missing): the compiled numba functions (``cache=True``: ``*.nbi``, ``*.nbc``) and Python's bytecode are
    then one cache for the checkout and every copy of it, so what one of them compiles the others load
    (numba compiles the stage twin's loop in 25 s here, the drone's functions in 30 s: a minute of every
    project that compiled them anew).  Both take an entry only while its source file's mtime and size are
    the ones it was compiled from, which :func:`copy_checkout` keeps (``copy2``); an edited file compiles
    afresh, and both write their entries by atomic renames, so processes of several copies may share it.
    Returns the number of links made."""
    n = 0
    for pkg in sorted({f.parent for f in (dst_root / "src").rglob("*.py")}):
        link = pkg / "__pycache__"
        if link.exists() or link.is_symlink():
            continue
        target = src_root / pkg.relative_to(dst_root) / "__pycache__"
        if not target.parent.is_dir():
            continue
        target.mkdir(exist_ok=True)
        link.symlink_to(target.resolve(), target_is_directory=True)
        n += 1
    return n


def smoke_config(*overrides: str):
    from ddtp.config import load

    return load(ROOT, ["profile=smoke", *overrides])


@pytest.fixture(scope="session")
def cfg():
    return smoke_config()


def ramp(start, end, seconds: float, rate: float = 400.0):
    """A smooth rest-to-rest move (3t^2 - 2t^3) from ``start`` to ``end`` (m) in ``seconds``, sampled at ``rate``."""
    t = np.linspace(0, 1, int(seconds * rate))
    s = 3 * t**2 - 2 * t**3
    return np.asarray(start) + s[:, None] * (np.asarray(end) - np.asarray(start))


def thesis_headlines(chapter: int) -> dict:
    """The thesis's transcribed numbers of one chapter (``paths.thesis_results``, conf/paths.yaml)."""
    import yaml

    from ddtp.reports import load_thesis_results

    path = yaml.safe_load((ROOT / "conf" / "paths.yaml").read_text())["paths"]["thesis_results"]
    return load_thesis_results(ROOT / path)[f"chapter_{chapter}_headlines"]


def pytest_collection_modifyitems(items):
    """The tests on the smoke DAG (the ``project`` fixture, minutes of `dvc repro`) first: under
    ``pytest -n`` (the Makefile's ``make test``) one worker then runs the DAG while the others take
    the unit tests, instead of the DAG starting after them."""
    items.sort(key=lambda item: "project" not in getattr(item, "fixturenames", ()))


def known_system() -> LTIModel:
    """Two decoupled second-order axes (9 and 6 Hz, damping 0.7), unit DC gain: 4 states."""
    blocks = []
    for f in (9.0, 6.0):
        w = 2 * np.pi * f
        blocks.append(np.array([[0.0, 1.0], [-w * w, -2 * 0.7 * w]]))
    a = np.zeros((4, 4))
    a[:2, :2], a[2:, 2:] = blocks
    b = np.zeros((4, 2))
    b[1, 0] = (2 * np.pi * 9) ** 2
    b[3, 1] = (2 * np.pi * 6) ** 2
    c = np.zeros((2, 4))
    c[0, 0] = c[1, 2] = 1.0
    return LTIModel(a, b, c, np.zeros((2, 2)), {})


WORKSPACE = (0.0, 0.3, 0.0, 0.25)


def stage1_problem(a_max=1.0, tol=20e-6, n=40, penalty=None):
    c = circle(0.005, n=400).transformed(offset=(0.1, 0.1))
    # (2.8h) as a hard constraint: the formulation exactly as the thesis writes it
    return Stage1Problem(
        c,
        known_system(),
        n,
        a_max,
        1.5,
        tol,
        WORKSPACE,
        initial_duration_s=1.0,
        settle_s=0.25,
        smoothness_weight=0.0,
        settings=Stage1Settings(tolerance_penalty=penalty),
    )


# stage 2 as the thesis writes it, solved tightly: the exact Jacobian and OSQP to 1e-3 um / 1e-4
# (the library's defaults smooth the Jacobian and stop OSQP earlier, the pipeline's speed choices)
EXACT_SQP = Stage2Settings(jacobian_smoothing_um=0.0, osqp_eps_abs=1.0e-3, osqp_eps_rel=1.0e-4)

TOY_H = 16


def toy_model(seed: int = 0, nonlinear: float = 0.3) -> AxisANN:
    """A lagging stage: a FIR low-pass (exponential weights, time constant 3 samples, unit DC gain)
    carried exactly through the LeakyReLU layers by +/- unit pairs, plus a small random nonlinear
    part (up to ~20 um on the test's inputs).  Deterministic."""
    spec = ModelSpec(
        name="toy", axis="x", history=TOY_H, hidden=[16, 8], negative_slope=0.01, rate_hz=400.0, generation=1
    )
    model = AxisANN(spec, Scaling(input_scale_m=[1e-3] * TOY_H, output_mean_m=0.0, output_scale_m=1e-4))
    gen = torch.Generator().manual_seed(seed)
    age = np.arange(TOY_H)[::-1]  # 0 for the latest input r_{i-1}
    c = np.exp(-age / 3.0)
    c /= c.sum()
    # features are mm (scale 1e-3 m), the output is in 0.1 mm: gamma - r_{i-1} = sum c_j (w_j - w_last)
    a = torch.tensor(10.0 * c, dtype=torch.float32)
    s = 1.0 + spec.negative_slope  # leaky(z) - leaky(-z) = s z
    l0, l1, l2 = model.net.net[0], model.net.net[2], model.net.net[4]
    with torch.no_grad():
        l0.weight.copy_(0.3 * torch.randn(16, TOY_H, generator=gen))
        l0.bias.copy_(0.1 * torch.randn(16, generator=gen))
        l0.weight[0], l0.weight[1] = a, -a
        l0.bias[:2] = 0.0
        l1.weight.copy_(0.3 * torch.randn(8, 16, generator=gen))
        l1.bias.copy_(0.1 * torch.randn(8, generator=gen))
        l1.weight[:2, :] = 0.0
        l1.weight[2:, :2] = 0.0
        l1.weight[0, :2] = torch.tensor([1 / s, -1 / s])
        l1.weight[1, :2] = torch.tensor([-1 / s, 1 / s])
        l1.bias[:2] = 0.0
        l2.weight.copy_(nonlinear * torch.randn(1, 8, generator=gen))
        l2.weight[0, :2] = torch.tensor([1 / s, -1 / s])
        l2.bias.zero_()
    return model


def toy_problem(seed: int = 0, nonlinear: float = 0.3) -> AxisProblem:
    """M = 40 samples plus a 5-sample tail; a 300 um pulse the lagging model cannot follow within
    20 um; input velocity and acceleration limits and the output velocity limit bind."""
    m, tail = 40, 5
    t = np.zeros(m)
    t[8:24] = 300.0
    s = Stage2Settings()
    return AxisProblem(
        model=toy_model(seed, nonlinear),
        target_um=np.concatenate([t, np.full(tail, t[-1])]),
        r_init_um=t.copy(),
        tol_um=20.0,
        lo_um=-30.0,
        hi_um=400.0,
        v_out_um=80.0,
        a_out_um=40.0,
        v_in_um=150.0,
        a_in_um=60.0,
        tail=tail,
        rho_tol=s.tolerance_penalty,
        rho_lim=s.limit_penalty,
    )


@pytest.fixture(scope="session")
def chromium():
    """Headless Chromium (:class:`ddtp.browse.Chromium`); the test is skipped on a machine without it."""
    from ddtp.browse import Chromium

    try:
        return Chromium()
    except FileNotFoundError as exc:
        pytest.skip(str(exc))


class WarmPython:
    """``python <script.py> [args]`` forked from a warm interpreter (:class:`ddtp.stage_server.StageServer`,
    one thread per child): what the stages of ``make repro`` run as, without the ~4 s of imports a cold
    start pays (the bad-input cases, the stages' refusals).  :meth:`run` answers as :func:`subprocess.run`
    with ``capture_output=True, text=True, timeout=...`` does: a child still running after ``timeout`` s
    is killed and :class:`subprocess.TimeoutExpired` raised.  ``env``: the server's variables beside this
    process's (``PYTHONPATH``: a copy's own library; None removes one).  What the preloaded modules print
    while the server starts is the server's, not a child's: the cold cases check that a cold start
    prints no more."""

    def __init__(self, scratch: Path, env=None) -> None:
        from ddtp.stage_server import StageServer

        self.scratch = scratch
        self.server = StageServer(1, scratch / "server", env)
        self._n = 0

    def run(self, argv, cwd: Path, env=None, timeout: float = 300.0):
        import signal
        import subprocess
        import threading

        self._n += 1
        err = self.scratch / f"stderr-{self._n}.log"
        timers, expired = [], threading.Event()

        def kill(pid: int) -> None:
            expired.set()
            try:
                os.killpg(pid, signal.SIGKILL)
            except ProcessLookupError:  # it ended meanwhile
                pass

        def on_start(pid: int) -> None:
            timers.append(threading.Timer(timeout, kill, (pid,)))
            timers[0].start()

        res = self.server.run(list(argv), sorted(os.sched_getaffinity(0)), cwd, dict(env or {}), on_start, stderr=err)
        for t in timers:
            t.cancel()
        assert res is not None, "the warm interpreter could not start the script"
        rc, out, _ = res
        stderr = err.read_text(errors="replace") if err.exists() else ""
        err.unlink(missing_ok=True)
        if expired.is_set():
            raise subprocess.TimeoutExpired(["python", *argv], timeout, out, stderr)
        return subprocess.CompletedProcess(["python", *argv], rc, out, stderr)

    def close(self) -> None:
        self.server.close()


@pytest.fixture(scope="session")
def warm_python(tmp_path_factory):
    """A :class:`WarmPython` for the whole session (one per pytest worker)."""
    warm = WarmPython(tmp_path_factory.mktemp("warm_python"))
    yield warm
    warm.close()
