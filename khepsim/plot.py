"""Trajectory pictures: the world, the path coloured by time, the robot and its IR rays."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from .robot import Khepera  # noqa: E402
from .sensors import RayCaster  # noqa: E402
from .sim import Trace  # noqa: E402
from .world import World  # noqa: E402
from .worldplot import draw_world  # noqa: E402


def draw_robot(ax, world: World, pose: np.ndarray, robot: Khepera | None = None,
               rays: bool = True, color: str = "tab:blue") -> None:
    """Draw the body outline at pose (3,) (mm, deg) and, optionally, its IR rays to the walls."""
    robot = robot or Khepera()
    x, y, h = pose
    ax.add_patch(plt.Circle((x, y), robot.radius_mm, fill=False, color=color, lw=1.2))
    th = np.radians(h)
    ax.plot([x, x + robot.radius_mm * np.cos(th)], [y, y + robot.radius_mm * np.sin(th)],
            color=color, lw=1.2)
    if not rays:
        return
    origins, angles = robot.ray_geometry()
    dist = RayCaster(world, robot).ray_distances(np.asarray(pose, dtype=float)[None])[0]
    c, s = np.cos(th), np.sin(th)
    ox = x + c * origins[:, 0] - s * origins[:, 1]
    oy = y + s * origins[:, 0] + c * origins[:, 1]
    ex, ey = ox + dist * np.cos(th + angles), oy + dist * np.sin(th + angles)
    hit = dist < robot.sensor_model.range_mm
    segs = np.stack([np.c_[ox, oy], np.c_[ex, ey]], axis=1)
    ax.add_collection(LineCollection(segs[~hit], colors="0.7", lw=0.5))
    ax.add_collection(LineCollection(segs[hit], colors="tab:red", lw=0.8))


def plot_trace(world: World, trace: Trace, path: str | Path | None = None, *,
               moments: int = 4, title: str | None = None, robot: Khepera | None = None):
    """Picture of one episode; writes a PNG to ``path`` (atomically) if given.

    Shows walls, gates, goal and start, the centre's path coloured by time step,
    and the robot with its sensor rays at ``moments`` evenly spaced steps.
    Returns the matplotlib Figure.
    """
    fig, ax = plt.subplots(figsize=(7, 7))
    draw_world(ax, world)
    xy = trace.pose[:, :2]
    if len(xy) > 1:
        segs = np.stack([xy[:-1], xy[1:]], axis=1)
        lc = LineCollection(segs, cmap="viridis", lw=1.8)
        lc.set_array(np.arange(len(segs)))
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, shrink=0.7, label="control step (100 ms)")
    if len(xy) and moments:
        for t in np.linspace(0, len(xy) - 1, moments).astype(int):
            draw_robot(ax, world, trace.pose[t], robot)
            ax.annotate(str(t), trace.pose[t, :2], fontsize=7, color="tab:blue",
                        xytext=(4, 4), textcoords="offset points")
    goal = f"goal at step {trace.goal_step}" if trace.reached_goal else "goal not reached"
    ax.set_title(title or (
        f"{world.name}: {len(xy)} steps, {goal}\n{trace.checkpoints}/{world.n_checkpoints} "
        f"checkpoints, {trace.collision_steps} collision steps, {trace.distance_cm:.0f} cm"
    ), fontsize=10)
    ax.autoscale_view()
    if path is not None:
        save_figure(fig, path)
    return fig


def save_figure(fig, path: str | Path, dpi: int = 120) -> None:
    """Write a figure to ``path`` atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent or ".", suffix=path.suffix)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
        plt.close(fig)
