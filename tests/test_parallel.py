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
