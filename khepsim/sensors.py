"""IR proximity sensing for many robots at once: numpy ray casts against static walls.

Box2D's own ray cast (`khepsim.physics.Box2DRayCaster`) is the reference;
this module computes the same distances in float64 for a whole population in a few
vectorised operations. A uniform grid over the maze lists, per cell, the walls any ray
of a robot centred in that cell can reach, so the cost per robot does not grow with
the number of walls in a large maze.
"""

from __future__ import annotations

import numpy as np

from .robot import Khepera
from .world import World


def _segment_hits_box(seg: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Which segments (W, 2, 2) intersect the axis-aligned box [lo, hi] (Liang-Barsky)."""
    p0, d = seg[:, 0], seg[:, 1] - seg[:, 0]
    t0 = np.zeros(len(seg))
    t1 = np.ones(len(seg))
    inside = np.ones(len(seg), dtype=bool)
    for axis in range(2):
        da, pa = d[:, axis], p0[:, axis]
        parallel = np.abs(da) < 1e-12
        inside &= ~parallel | ((pa >= lo[axis]) & (pa <= hi[axis]))
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo[axis] - pa) / da
            tb = (hi[axis] - pa) / da
        near = np.where(parallel, -np.inf, np.minimum(ta, tb))
        far = np.where(parallel, np.inf, np.maximum(ta, tb))
        t0 = np.maximum(t0, near)
        t1 = np.minimum(t1, far)
    return inside & (t0 <= t1)


class RayCaster:
    """Distances along every IR ray of N robots to the nearest wall, in mm.

    Args:
        world: the maze (its walls are static).
        robot: the body whose ray geometry is cast.
        cell_mm: edge of the culling grid's cells (25 mm was fastest on the training world).
    """

    def __init__(self, world: World, robot: Khepera, cell_mm: float = 25.0) -> None:
        self.range_mm = robot.sensor_model.range_mm
        self._origins, self._angles = robot.ray_geometry()  # (M, 2) mm, (M,) rad
        self.n_rays = len(self._angles)
        reach = float(np.max(np.hypot(*self._origins.T))) + self.range_mm
        walls = world.walls
        # A zero-length segment far away: padding that no ray can hit (denominator 0).
        pad = np.full((1, 2, 2), 1e15)
        self._segments = np.concatenate([walls, pad])
        lo = walls.reshape(-1, 2).min(axis=0) - reach
        hi = walls.reshape(-1, 2).max(axis=0) + reach
        self._lo, self._cell = lo, cell_mm
        self._shape = np.maximum(np.ceil((hi - lo) / cell_mm).astype(int), 1)
        lists = []
        for ix in range(self._shape[0]):
            for iy in range(self._shape[1]):
                c_lo = lo + cell_mm * np.array([ix, iy])
                hit = _segment_hits_box(walls, c_lo - reach, c_lo + cell_mm + reach)
                lists.append(np.flatnonzero(hit))
        k = max(1, max(len(x) for x in lists))
        table = np.full((len(lists), k), len(walls), dtype=np.intp)
        for i, idx in enumerate(lists):
            table[i, : len(idx)] = idx
        self._table = table
        self.max_candidates = k

    def ray_distances(self, poses: np.ndarray) -> np.ndarray:
        """Poses (N, 3) as (x mm, y mm, heading deg) -> distances (N, M) mm, capped at range."""
        poses = np.asarray(poses, dtype=float)
        x, y = poses[:, 0:1], poses[:, 1:2]
        th = np.radians(poses[:, 2:3])
        c, s = np.cos(th), np.sin(th)
        ox = x + c * self._origins[:, 0] - s * self._origins[:, 1]  # (N, M)
        oy = y + s * self._origins[:, 0] + c * self._origins[:, 1]
        ang = th + self._angles
        dx, dy = np.cos(ang), np.sin(ang)

        # Only the (robot, wall) pairs the grid lists: along a route a robot has a few
        # candidate walls, while the worst cell of a curved maze has several times more.
        cell = np.floor((poses[:, :2] - self._lo) / self._cell).astype(np.intp)
        cell = np.clip(cell, 0, self._shape - 1)
        rows = self._table[cell[:, 0] * self._shape[1] + cell[:, 1]]  # (N, K)
        listed = rows < len(self._segments) - 1
        robot, _ = np.nonzero(listed)  # (P,), grouped by robot
        out = np.full((len(poses), self.n_rays), self.range_mm)
        if len(robot) == 0:
            return out
        seg = self._segments[rows[listed]]  # (P, 2, 2)
        px, py = seg[:, 0, 0:1], seg[:, 0, 1:2]  # (P, 1)
        ex, ey = seg[:, 1, 0:1] - px, seg[:, 1, 1:2] - py
        wx, wy = px - ox[robot], py - oy[robot]  # (P, M)
        dxr, dyr = dx[robot], dy[robot]
        denom = dxr * ey - dyr * ex
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (wx * ey - wy * ex) / denom
            u = (wx * dyr - wy * dxr) / denom
        ok = (u >= 0) & (u <= 1) & (t >= 0) & (t <= self.range_mm)  # NaN (denom 0) fails
        t = np.where(ok, t, self.range_mm)
        first = np.flatnonzero(np.r_[True, robot[1:] != robot[:-1]])
        out[robot[first]] = np.minimum.reduceat(t, first, axis=0)
        return out
