"""Shared fixtures: small worlds built in code, independent of the file loader."""

from __future__ import annotations

import numpy as np
import pytest

from khepsim.robot import KHEPERA_RADIUS_MM
from khepsim.world import Goal, Pose, World


def box_walls(x0: float, y0: float, x1: float, y1: float) -> list:
    return [[[x0, y0], [x1, y0]], [[x1, y0], [x1, y1]], [[x1, y1], [x0, y1]], [[x0, y1], [x0, y0]]]


@pytest.fixture
def open_arena() -> World:
    """A 3 m square with the robot in the middle facing +x; no wall within 1 m."""
    return World("open", box_walls(-1500, -1500, 1500, 1500), Pose(0, 0, 0),
                 np.zeros((0, 2, 2)), Goal(1200, 1200, 50))


def facing_wall(distance_mm: float, heading_deg: float = 0.0) -> World:
    """A long wall at x = 0 ... with the robot's front `distance_mm` from it."""
    return World("wall", [[[300, -1000], [300, 1000]]],
                 Pose(300 - KHEPERA_RADIUS_MM - distance_mm, 0, heading_deg), np.zeros((0, 2, 2)),
                 Goal(-500, 0, 10))


@pytest.fixture(params=["numba", "numpy"])
def each_kernel(request):
    """Runs a test once with the compiled step kernel and once with the numpy path."""
    from khepsim import kernel

    before = kernel.name()
    kernel.use(request.param)
    if kernel.name() != request.param:
        pytest.skip("numba is not installed")
    yield request.param
    kernel.use(before)
