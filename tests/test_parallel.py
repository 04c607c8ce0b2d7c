"""ddtp.parallel: an ordered map over worker processes, each on its share of the cores."""

from __future__ import annotations

import os

import pytest

from ddtp.parallel import cores, process_map, worker_count


def _square_and_threads(x: int) -> tuple[int, int, int]:
    import torch

    return x * x, torch.get_num_threads(), os.getpid()


def _fail(x: int) -> int:
    if x == 2:
        raise ValueError("piece 2 failed")
    return x


def test_results_in_order_and_workers_share_the_cores():
    out = process_map(_square_and_threads, range(5), workers=2)
    assert [o[0] for o in out] == [0, 1, 4, 9, 16]
    pids = {o[2] for o in out}
    assert os.getpid() not in pids and 1 <= len(pids) <= 2
    assert all(o[1] == max(1, cores() // 2) for o in out)


def test_one_piece_or_one_worker_runs_here():
    assert process_map(_square_and_threads, [3], workers=4)[0][2] == os.getpid()
    assert {o[2] for o in process_map(_square_and_threads, [1, 2], workers=1)} == {os.getpid()}
    assert worker_count(10, 0) == min(10, cores()) and worker_count(1, 0) == 1 and worker_count(5, 3) == 3


def test_an_exception_in_a_piece_is_raised_by_the_map():
    with pytest.raises(ValueError, match="piece 2 failed"):
        process_map(_fail, range(4), workers=2)


def _pools(_: int) -> tuple[int, set[int]]:
    import torch
    from threadpoolctl import threadpool_info

    return torch.get_num_threads(), {p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"}


def test_set_threads_fixes_torch_and_blas_here_and_in_every_worker(monkeypatch):
    """``threads`` (conf/config.yaml): the same torch and BLAS thread count in the stage's process and in
    each worker, whatever the worker count (the numbers depend on it: ddtp.parallel's docstring)."""
    from ddtp.parallel import BLAS_VARIABLES, set_threads

    for name in BLAS_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    from threadpoolctl import threadpool_limits

    torch_saved, blas_saved = _pools(0)
    try:
        set_threads(3)
        assert _pools(0) == (3, {3})
        assert process_map(_pools, range(2), workers=2) == [(3, {3}), (3, {3})]
    finally:
        set_threads(0)
        import torch

        torch.set_num_threads(torch_saved)
        threadpool_limits(max(blas_saved), user_api="blas")
    share = max(1, cores() // 2)
    assert [p[0] for p in process_map(_pools, range(2), workers=2)] == [share, share]  # 0: the cores' share
