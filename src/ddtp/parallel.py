"""Independent pieces of one stage on all cores: an ordered map over worker processes.

DVC runs the stages of ``dvc repro`` one after the other, so a stage with independent pieces
(shapes to optimise, ILC runs, axes to train) uses the machine's cores itself.  Each worker is a
fresh process (``spawn``: torch's and numba's thread pools do not survive a fork) limited to its
share of the cores, so two single-threaded workers on two cores do not fight over them, and a
piece computes the same numbers whichever worker runs it.  With one worker (or one piece) the
map runs in the calling process.

Threads, and why they are fixed: the matrix products of torch and of BLAS/LAPACK (numpy, scipy,
scikit-learn's GP, IPOPT's MUMPS) sum in an order that depends on their thread count, so the same
stage on 1 or 2 threads gives numbers apart in the last digits, and the difference grows through
an iterative solver or a training run (measured here: the 4-state model's poles apart by 4e-7
relative between the smoke DAG run with stages side by side, each on one core, and run one at a
time on two, and every later table with them).  :func:`set_threads` (``threads`` in
``conf/config.yaml``, set for every stage by :mod:`ddtp.cli`) fixes the count in the stage's process
and in every worker it starts: with 1 (the default) a stage gives the same numbers on a laptop and a
32-core box, however the work is split and whatever else runs beside it.  numba's loops over
independent trajectories (the twin) do not depend on it and keep the process's share of the cores.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
BLAS_VARIABLES = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")

T = TypeVar("T")
R = TypeVar("R")

_threads = 0  # torch/BLAS threads of this process and its workers (set_threads); 0: the cores' share


def cores() -> int:
    """Cores this process may run on (its affinity mask, else the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def worker_count(pieces: int, workers: int = 0) -> int:
    """Processes for ``pieces`` independent pieces: ``workers`` (0: one per core), at most one per piece."""
    want = cores() if workers <= 0 else workers
    return max(1, min(want, pieces))


def set_threads(threads: int) -> None:
    """Run torch and BLAS/LAPACK on ``threads`` threads in this process and in the workers of
    :func:`process_map` (0: each its share of the cores).  Libraries loaded later (IPOPT's) read the
    environment variables set here."""
    global _threads
    _threads = threads
    if threads <= 0:
        return
    os.environ.update({name: str(threads) for name in BLAS_VARIABLES})
    _limit_loaded(threads)


def _limit_loaded(threads: int, numba_threads: int = 0) -> None:
    """Resize the pools of the libraries already imported.  One imported later sizes its pool from the
    environment (torch its intra-op pool from ``MKL_NUM_THREADS``, numba from ``NUMBA_NUM_THREADS``), so
    a stage that never needs torch does not import it (1.5 s of every stage's start); torch caps that
    default at the cores, so a count above them is set now, on torch imported for it."""
    import numpy  # noqa: F401 - loads numpy's BLAS (every stage's), so that the limit reaches it
    from threadpoolctl import threadpool_limits

    threadpool_limits(threads, user_api="blas")
    if "torch" in sys.modules or threads > cores():
        import torch

        torch.set_num_threads(threads)
    if numba_threads > 0 and "numba" in sys.modules:
        numba = sys.modules["numba"]
        numba.set_num_threads(min(numba_threads, numba.config.NUMBA_NUM_THREADS))


def limit_threads(threads: int, numba_threads: int) -> None:
    """A worker's thread pools: torch and BLAS on ``threads``, numba on ``numba_threads`` (the
    environment :func:`process_map` starts it with says the same to the libraries it imports later)."""
    _limit_loaded(threads, numba_threads)


def process_map(fn: Callable[[T], R], items: Iterable[T], workers: int = 0) -> list[R]:
    """``[fn(x) for x in items]``, the pieces spread over worker processes, results in order.

    ``fn`` and the items must pickle (a module-level function, dataclasses, arrays, models).
    ``workers``: 0 for one per core.  Each worker gets :func:`set_threads`'s torch/BLAS threads (else
    cores // workers) and cores // workers numba threads.  An exception in
    a piece is raised here, as in the plain loop.
    """
    items = list(items)
    k = worker_count(len(items), workers)
    if k == 1:
        return [fn(x) for x in items]
    share = max(1, cores() // k)
    threads = _threads if _threads > 0 else share
    ctx = multiprocessing.get_context("spawn")
    # the BLAS and OpenMP pools of numpy, IPOPT's MUMPS and torch read these when they load: without
    # them an idle pool thread of each worker spins (sched_yield) on the core another worker needs
    env = {name: str(share) for name in THREAD_VARIABLES}
    env.update({name: str(threads) for name in BLAS_VARIABLES})
    saved = {name: os.environ.get(name) for name in env}
    os.environ.update(env)
    try:
        init = (threads, share)
        with ProcessPoolExecutor(max_workers=k, mp_context=ctx, initializer=limit_threads, initargs=init) as pool:
            return list(pool.map(fn, items))
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def call(args: tuple[Callable[..., Any], tuple[Any, ...]]) -> Any:
    """``fn(*a)`` for ``(fn, a)``: lets :func:`process_map` run a function of several arguments."""
    fn, a = args
    return fn(*a)
