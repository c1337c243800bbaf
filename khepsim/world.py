"""The World: walls, start pose, checkpoint gates and goal, all in millimetres.

A World is plain data (numpy arrays and floats). It knows nothing of Box2D; the
physics module builds a Box2D world from it. Files are read by
`khepsim.worldfile.load_world`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .options import plural


@dataclass(frozen=True)
class Pose:
    """A robot pose: centre position in mm and heading in degrees (0 = +x, CCW positive)."""

    x_mm: float
    y_mm: float
    heading_deg: float


@dataclass(frozen=True)
class Goal:
    """The goal circle; reaching it (after every gate) counts as the last checkpoint."""

    x_mm: float
    y_mm: float
    radius_mm: float


@dataclass(frozen=True, eq=False)
class World:
    """A maze.

    Attributes:
        name: human-readable name.
        walls: (W, 2, 2) float array; ``walls[i] = [[x0, y0], [x1, y1]]`` in mm. Every
            wall of the file (segment, polyline, box) flattened into segments.
        wall_ids: (W,) int array; index of the wall entry in the file each segment came from.
        start: the robot's start pose.
        gates: (G, 2, 2) float array of checkpoint gate segments in mm, in the order in
            which they must be crossed.
        goal: the goal circle.
        source: the file the world was read from, if any.
    """

    name: str
    walls: np.ndarray
    start: Pose
    gates: np.ndarray
    goal: Goal
    wall_ids: np.ndarray = field(default=None)  # type: ignore[assignment]
    source: Path | None = None
    description: str = ""

    def __post_init__(self) -> None:
        walls = np.asarray(self.walls, dtype=float).reshape(-1, 2, 2)
        gates = np.asarray(self.gates, dtype=float).reshape(-1, 2, 2)
        ids = np.arange(len(walls)) if self.wall_ids is None else np.asarray(self.wall_ids)
        object.__setattr__(self, "walls", walls)
        object.__setattr__(self, "gates", gates)
        object.__setattr__(self, "wall_ids", ids.astype(int))

    @property
    def n_checkpoints(self) -> int:
        """Checkpoints available: every gate plus the goal."""
        return len(self.gates) + 1

    def checkpoints_text(self, reached: int | None = None) -> str:
        """The checkpoints as every summary words them, the goal counted as the last one
        (docs/model.md): "14/16 checkpoints (15 gates + the goal)" for ``reached`` 14,
        "16 checkpoints (15 gates + the goal)" without it, "0/1 checkpoint (the goal)"
        for a world without gates."""
        total = self.n_checkpoints
        count = plural(total, "checkpoint")
        if reached is not None:
            count = f"{reached}/{count}"
        parts = f"{plural(len(self.gates), 'gate')} + the goal" if len(self.gates) else "the goal"
        return f"{count} ({parts})"

    def bounds_mm(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the walls."""
        pts = self.walls.reshape(-1, 2)
        return (float(pts[:, 0].min()), float(pts[:, 1].min()),
                float(pts[:, 0].max()), float(pts[:, 1].max()))
