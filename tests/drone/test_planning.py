"""ddtp.drone.planning: the start of a flight against C_free."""

from __future__ import annotations

import numpy as np
import pytest

from ddtp.drone.localisation import FlightBox
from ddtp.drone.planning import FreeSpace, check_start
from ddtp.errors import ArgumentError


def test_a_start_outside_c_free_is_refused_naming_the_argument():
    xs = ys = np.arange(0.0, 11.0)
    q = np.full((11, 11), 50.0)
    q[:, 8:] = 5.0  # a poor fix near x = 10
    free = FreeSpace(
        xs, ys, q, np.zeros((11, 11, 6, 6)), 12.0, FlightBox((1, 10), (1, 10), (0, 9)), [(4, 5, 4, 5)], 7.0, 0.0
    )
    check_start(free, [2.0, 2.0])
    for start, why in (([0.5, 2.0], "outside the box"), ([4.5, 4.5], "no-fly"), ([9.0, 2.0], "q_pos under tau")):
        with pytest.raises(ArgumentError, match=r"m lies outside C_free") as exc:
            check_start(free, start)
        assert exc.value.argument == "start_xy", why
    with pytest.raises(ArgumentError, match=r"start \(0\.50, 2\.00\) m"):
        check_start(free, np.array([0.5, 2.0]))
