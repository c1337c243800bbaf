"""Trajectory pictures: the world, the path coloured by time, the robot and its IR rays."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from .atomic import atomic_path  # noqa: E402
from .options import plural  # noqa: E402
from .robot import Khepera  # noqa: E402
from .sensors import RayCaster  # noqa: E402
from .sim import Trace  # noqa: E402
from .world import World  # noqa: E402
from .worldplot import draw_world, safe_text  # noqa: E402


def draw_robot(ax, world: World, pose: np.ndarray, robot: Khepera | None = None,
               rays: bool = True, color: str = "tab:blue", *,
               caster: RayCaster | None = None) -> None:
    """Draw the body outline at pose (3,) (mm, deg) and, optionally, its IR rays to the walls
    (cast with ``caster`` if given: building one costs ~0.2 s for a large maze)."""
    robot = robot or Khepera()
    x, y, h = pose
    ax.add_patch(plt.Circle((x, y), robot.radius_mm, fill=False, color=color, lw=1.2))
    th = np.radians(h)
    ax.plot([x, x + robot.radius_mm * np.cos(th)], [y, y + robot.radius_mm * np.sin(th)],
            color=color, lw=1.2)
    if not rays:
        return
    origins, angles = robot.ray_geometry()
    caster = caster or RayCaster(world, robot)
    dist = caster.ray_distances(np.asarray(pose, dtype=float)[None])[0]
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
    draw_world(ax, world, robot=robot)
    xy = trace.pose[:, :2]
    if len(xy) > 1:
        segs = np.stack([xy[:-1], xy[1:]], axis=1)
        lc = LineCollection(segs, cmap="viridis", lw=1.8)
        lc.set_array(np.arange(len(segs)))
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, shrink=0.7, label="control step (100 ms)")
    if len(xy) and moments:
        caster = RayCaster(world, robot or Khepera())  # one wall grid for all moments
        for t in np.linspace(0, len(xy) - 1, moments).astype(int):
            draw_robot(ax, world, trace.pose[t], robot, caster=caster)
            ax.annotate(str(t), trace.pose[t, :2], fontsize=7, color="tab:blue",
                        xytext=(4, 4), textcoords="offset points")
    goal = f"goal at step {trace.goal_step}" if trace.reached_goal else "goal not reached"
    if title:
        ax.set_title(title, fontsize=10)
    else:  # the world's name is file text: any character, and '$' is not TeX
        ax.set_title(
            f"{safe_text(world.name)}: {plural(len(xy), 'step')}, {goal}\n"
            f"{world.checkpoints_text(trace.checkpoints)}, "
            f"{plural(trace.collision_steps, 'collision step')}, {trace.distance_cm:.0f} cm",
            fontsize=10, parse_math=False)
    ax.autoscale_view()
    if path is not None:
        save_figure(fig, path)
    return fig


def save_figure(fig, path: str | Path, dpi: int = 120) -> None:
    """Write a figure to ``path`` atomically (temporary file in the same folder, then rename)."""
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, bbox_inches="tight")
    finally:
        plt.close(fig)


def plot_sensor_response(path: str | Path, robot: Khepera | None = None):
    """The IR response curve (reading against distance) and the sensor layout, as a PNG."""
    robot = robot or Khepera()
    m = robot.sensor_model
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4), gridspec_kw={"width_ratios": [3, 2]})
    d = np.linspace(0, 1.2 * m.range_mm, 300)
    ax.plot(d, m.response(d), color="tab:red", label="one ray, noise-free")
    band = m.response(d)
    ax.fill_between(d, np.clip(band * (1 - 2 * m.relative_sd) - 2 * m.absolute_sd, 0, 1023),
                    np.clip(band * (1 + 2 * m.relative_sd) + 2 * m.absolute_sd, 0, 1023),
                    color="tab:red", alpha=0.15, label="noise, +-2 sd")
    ax.set_xlabel("distance from the sensor to the wall along the ray (mm)")
    ax.set_ylabel("reading (0..1023)")
    ax.set_title(f"response: logistic, half at {m.half_mm:g} mm, 0 at {m.range_mm:g} mm")
    ax.legend()
    ax.grid(alpha=0.3)
    ax2.add_patch(plt.Circle((0, 0), robot.radius_mm, fill=False, color="k"))
    origins, angles = robot.ray_geometry()
    for (x, y), a in zip(origins, angles, strict=True):
        ax2.plot([x, x + m.range_mm * np.cos(a)], [y, y + m.range_mm * np.sin(a)],
                 color="tab:red", lw=0.6)
    for i, (x, y, _) in enumerate(robot.sensors):
        ax2.annotate(str(i), (x, y), ha="center", va="center", fontsize=9,
                     bbox={"boxstyle": "circle", "fc": "w"})
    ax2.arrow(0, 0, 15, 0, head_width=4, color="k")
    ax2.set_aspect("equal")
    ax2.set_title("sensors 0-7 and their rays (x forward, mm)")
    save_figure(fig, path)
    return fig
