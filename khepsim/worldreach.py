"""Whether the robot can get from the start to every gate and to the goal.

A world can pass every check of `khepsim.worldcheck` and still have its goal (or a gate)
sealed off by walls, or behind a gap narrower than the robot. `reach_problems` finds
that with a flood fill: on a raster of square cells, a cell is open when the robot's
centre fits there (its body clear of every wall), and the cells 4-connected to the
start's are the ones it can reach. That is a warning, not an error (a sealed box can be
what someone wants to watch); `khepsim.show` lists it and `khepsim.run` prints it.

The raster errs towards "reachable": a cell is closed only when its centre is nearer
to a wall cell than the body radius less the cell's half diagonal, so a gap the robot
fits through is never closed, and one narrower than the robot by less than about a
cell may pass. A cell is `cell_mm` across: the largest extent / 600, at least 2 mm and at
most half the body radius (finer than that, no wall drawn cell by cell can leak). The
584-wall contest maze takes about 0.1 s.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from khepsim.robot import KHEPERA_RADIUS_MM
from khepsim.world import World
from khepsim.worldschema import WorldProblem

_CELLS_ACROSS = 600  # cells along the larger extent: 2.5 mm for the training world
_MIN_CELL_MM = 2.0
_HALF_DIAGONAL = math.sqrt(0.5)  # a wall in a cell is this many cells from its centre


def cell_mm(world: World, radius_mm: float = KHEPERA_RADIUS_MM) -> float:
    """The raster's cell size (mm) for ``world`` and a body of ``radius_mm``."""
    x0, y0, x1, y1 = _extent(world)
    return float(min(max(max(x1 - x0, y1 - y0) / _CELLS_ACROSS, _MIN_CELL_MM),
                     radius_mm / 2))


def _extent(world: World) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) mm of the walls, start, gates and goal."""
    pts = np.concatenate([world.walls.reshape(-1, 2), world.gates.reshape(-1, 2),
                          [[world.start.x_mm, world.start.y_mm],
                           [world.goal.x_mm, world.goal.y_mm]]])
    return (float(pts[:, 0].min()), float(pts[:, 1].min()),
            float(pts[:, 0].max()), float(pts[:, 1].max()))


class _Raster:
    """Square cells of ``cell`` mm over the world with a margin around it (the robot may
    drive round the outside of walls that do not close the world)."""

    def __init__(self, world: World, cell: float, margin_mm: float) -> None:
        x0, y0, x1, y1 = _extent(world)
        self.cell = cell
        self.origin = np.array([x0 - margin_mm, y0 - margin_mm])
        self.shape = (int(math.ceil((x1 - x0 + 2 * margin_mm) / cell)) + 1,
                      int(math.ceil((y1 - y0 + 2 * margin_mm) / cell)) + 1)

    def index(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cell indices (i along x, j along y) of points (P, 2) mm, clipped to the raster."""
        ij = np.floor((points - self.origin) / self.cell).astype(int)
        return (np.clip(ij[:, 0], 0, self.shape[0] - 1), np.clip(ij[:, 1], 0, self.shape[1] - 1))

    def cells_on(self, segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Indices of the cells the segments (S, 2, 2) pass through, sampled every half
        cell, so that the cells of one segment are 8-connected."""
        a, b = segments[:, 0], segments[:, 1]
        counts = np.ceil(np.linalg.norm(b - a, axis=1) / (self.cell / 2)).astype(int) + 1
        seg = np.repeat(np.arange(len(segments)), counts)
        t = (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)) \
            / np.repeat(np.maximum(counts - 1, 1), counts)
        return self.index(a[seg] + t[:, None] * (b[seg] - a[seg]))

    def touches(self, cells: np.ndarray, i: np.ndarray, j: np.ndarray) -> bool:
        """Whether any of the cells (i, j) or a cell next to one is set in ``cells``
        (a gate drawn cell by cell may pass beside the cells a robot crosses it in)."""
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                ii = np.clip(i + di, 0, self.shape[0] - 1)
                jj = np.clip(j + dj, 0, self.shape[1] - 1)
                if cells[ii, jj].any():
                    return True
        return False

    def centres_within(self, x: float, y: float, r: float) -> np.ndarray:
        """Boolean raster of the cells whose centres lie within r mm of (x, y)."""
        i = np.arange(self.shape[0]) * self.cell + self.origin[0] + self.cell / 2
        j = np.arange(self.shape[1]) * self.cell + self.origin[1] + self.cell / 2
        return np.hypot(i[:, None] - x, j[None, :] - y) <= r


def _start_component(labels: np.ndarray, i: int, j: int) -> int:
    """The label of the start's cell, or of an open cell next to it (the start may lie
    in a cell whose centre is closed though the start itself is clear); 0 if none."""
    if labels[i, j]:
        return int(labels[i, j])
    near = labels[max(i - 2, 0): i + 3, max(j - 2, 0): j + 3]
    found = near[near > 0]
    return int(found[0]) if len(found) else 0


def reachable_cells(world: World, radius_mm: float = KHEPERA_RADIUS_MM
                    ) -> tuple[_Raster, np.ndarray] | None:
    """The raster and the cells (boolean, indexed [i along x, j along y]) the centre of a
    robot of ``radius_mm`` can reach from the start; None if the start is not clear."""
    raster = _Raster(world, cell_mm(world, radius_mm), 2 * radius_mm + 4 * _MIN_CELL_MM)
    walls = np.zeros(raster.shape, dtype=bool)
    walls[raster.cells_on(world.walls)] = True
    # distance (mm) from each cell centre to the nearest wall cell's centre
    dist = ndimage.distance_transform_edt(~walls) * raster.cell
    closed = walls | (dist < radius_mm - _HALF_DIAGONAL * raster.cell)
    labels, _ = ndimage.label(~closed)  # 4-connected: no leak between diagonal cells
    i, j = raster.index(np.array([[world.start.x_mm, world.start.y_mm]]))
    label = _start_component(labels, int(i[0]), int(j[0]))
    return (raster, labels == label) if label else None


def reach_problems(world: World, radius_mm: float = KHEPERA_RADIUS_MM, *,
                   file: str | None = None) -> list[WorldProblem]:
    """The gates and the goal a robot of ``radius_mm`` cannot reach from the start (its
    body clear of the walls), as problems at ``$.checkpoints[k]`` and ``$.goal``; ``file``
    names the world in them (default: its source, else its name). Empty if all are
    reachable, or if the start itself is not clear (that is the start check's to say).
    """
    found = reachable_cells(world, radius_mm)
    if found is None:
        return []
    raster, reach = found
    shown = file if file is not None else str(world.source or world.name)

    def problem(where: str, what: str) -> WorldProblem:
        return WorldProblem(shown, where, f"a {what} the robot ({2 * radius_mm:g} mm across) "
                            f"can reach from the start", "one sealed off by walls (or behind "
                            "a gap narrower than the robot)")

    out = [problem(f"$.checkpoints[{k}]", "gate") for k, gate in enumerate(world.gates)
           if not raster.touches(reach, *raster.cells_on(gate[None]))]
    g = world.goal
    near_goal = raster.centres_within(g.x_mm, g.y_mm, g.radius_mm + _HALF_DIAGONAL * raster.cell)
    if not (near_goal & reach).any():
        out.append(problem("$.goal", "goal"))
    return out
