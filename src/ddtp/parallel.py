"""Independent pieces of one stage on all cores: an ordered map over worker processes.

DVC runs the stages of ``dvc repro`` one after the other, so a stage with independent pieces
(shapes to optimise, ILC runs, axes to train) uses the machine's cores itself.  Each worker is a
fresh process (``spawn``: torch's and numba's thread pools do not survive a fork) limited to its
share of the cores, so two single-threaded workers on two cores do not fight over them, and a
piece computes the same numbers whichever worker runs it.  With one worker (or one piece) the
map runs in the calling process.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")

T = TypeVar("T")
R = TypeVar("R")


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


def limit_threads(threads: int) -> None:
    """Cap torch's and numba's thread pools in this process (a worker's share of the cores)."""
    import numba
    import torch

    torch.set_num_threads(threads)
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))


def process_map(fn: Callable[[T], R], items: Iterable[T], workers: int = 0) -> list[R]:
    """``[fn(x) for x in items]``, the pieces spread over worker processes, results in order.

    ``fn`` and the items must pickle (a module-level function, dataclasses, arrays, models).
    ``workers``: 0 for one per core.  Each worker gets cores // workers threads.  An exception in
    a piece is raised here, as in the plain loop.
    """
    items = list(items)
    k = worker_count(len(items), workers)
    if k == 1:
        return [fn(x) for x in items]
    threads = max(1, cores() // k)
    ctx = multiprocessing.get_context("spawn")
    # the BLAS and OpenMP pools of numpy, IPOPT's MUMPS and torch read these when they load: without
    # them an idle pool thread of each worker spins (sched_yield) on the core another worker needs
    env = {name: str(threads) for name in THREAD_VARIABLES}
    saved = {name: os.environ.get(name) for name in env}
    os.environ.update(env)
    try:
        with ProcessPoolExecutor(max_workers=k, mp_context=ctx, initializer=limit_threads, initargs=(threads,)) as pool:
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
