"""Draw a World on a matplotlib Axes (millimetres).

Only the static world: walls, gates, goal and start pose. Trajectories are drawn by
``khepsim.plot`` on top of :func:`draw_world`.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from matplotlib import font_manager
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.ft2font import FT2Font
from matplotlib.patches import Circle, FancyArrow
from matplotlib.ticker import MultipleLocator

from khepsim.robot import KHEPERA_RADIUS_MM, Khepera
from khepsim.world import World

MAX_GRID_LINES = 200  # per axis; a finer grid is coarsened (matplotlib stops at 1000 ticks)
MAX_INDEX_LABELS = 1000  # wall index labels; beyond that they would only hide the walls


@lru_cache(maxsize=8)
def _glyphs(family: str) -> frozenset[int]:
    """Code points the font matplotlib picks for ``family`` can draw."""
    font = FT2Font(font_manager.findfont(font_manager.FontProperties(family=[family])))
    return frozenset(font.get_charmap())


def safe_text(text: str, max_chars: int = 80, family: str = "sans-serif") -> str:
    """``text`` as the default font can draw it: characters it has no glyph for (emoji,
    control characters, lone surrogates) become '?', and long text is cut to ``max_chars``.

    Without this matplotlib warns once per missing glyph and fails outright on a lone
    surrogate. Draw the result with ``parse_math=False``: a '$' in a name is not TeX.
    """
    if len(text) > max_chars:
        text = text[: max_chars - 3] + "..."
    have = _glyphs(family)
    return "".join(ch if ch == " " or (ch.isprintable() and ord(ch) in have) else "?"
                   for ch in text)


def grid_spacing(extent_mm: float, grid_mm: float) -> float:
    """``grid_mm``, or the smallest 1-2-5 x 10^k spacing above it that gives at most
    MAX_GRID_LINES lines over ``extent_mm``."""
    if extent_mm / grid_mm <= MAX_GRID_LINES:
        return grid_mm
    need = extent_mm / MAX_GRID_LINES
    decade = 10.0 ** math.floor(math.log10(need))
    return next(m * decade for m in (1.0, 2.0, 5.0, 10.0) if m * decade >= need)


def draw_world(ax: Axes, world: World, *, indices: bool = False,
               grid_mm: float | None = None, robot: Khepera | None = None) -> list[str]:
    """Draw ``world`` on ``ax``.

    Walls are black lines, gates dashed and numbered 1..G in crossing order, the goal a
    green circle, the start pose the robot's body (``robot.radius_mm``; by default the
    Khepera's, `khepsim.robot.KHEPERA_RADIUS_MM`) with a heading arrow.
    The axes get equal aspect and labels in mm.

    Args:
        ax: the matplotlib Axes to draw on.
        world: the world to draw.
        indices: write each wall segment's file entry index (``world.wall_ids``) at its
            midpoint, so a problem like ``$.walls[3]`` can be found in the picture.
        grid_mm: if given (> 0), draw grid lines every ``grid_mm`` millimetres, or at a
            coarser spacing where that would make more than MAX_GRID_LINES lines.
        robot: the robot whose body is drawn at the start (default: a Khepera).

    Returns:
        Notes on what was drawn differently from the request (a coarser grid, index
        labels left out), for the caller to pass on; empty when none.
    """
    notes: list[str] = []
    walls = world.walls
    if len(walls):
        ax.add_collection(LineCollection(walls, colors="black", linewidths=1.5, zorder=2))
    for k, (a, b) in enumerate(world.gates, start=1):
        ax.plot([a[0], b[0]], [a[1], b[1]], linestyle="--", color="tab:blue", linewidth=1.0,
                zorder=3)
        mid = (a + b) / 2.0
        ax.annotate(str(k), mid, color="tab:blue", fontsize=8, ha="center", va="center",
                    zorder=5, bbox={"boxstyle": "circle,pad=0.15", "fc": "white",
                                    "ec": "tab:blue", "lw": 0.6})
    g = world.goal
    ax.add_patch(Circle((g.x_mm, g.y_mm), g.radius_mm, facecolor="tab:green", alpha=0.35,
                        edgecolor="green", linewidth=1.2, zorder=3))
    s = world.start
    radius = KHEPERA_RADIUS_MM if robot is None else robot.radius_mm
    ax.add_patch(Circle((s.x_mm, s.y_mm), radius, facecolor="tab:orange", alpha=0.5,
                        edgecolor="darkorange", linewidth=1.0, zorder=4))
    h = math.radians(s.heading_deg)
    length = radius * 1.6
    ax.add_patch(FancyArrow(s.x_mm, s.y_mm, length * math.cos(h), length * math.sin(h),
                            width=3.0, head_width=12.0, head_length=10.0,
                            length_includes_head=True, color="black", zorder=5))
    runs = int(np.count_nonzero(np.diff(world.wall_ids))) + 1 if len(walls) else 0
    if indices and runs > MAX_INDEX_LABELS:
        notes.append(f"{runs} walls: their index labels are left out (at most "
                     f"{MAX_INDEX_LABELS} are drawn)")
    elif indices:
        # one label per run of segments from the same entry keeps arcs and boxes readable
        ids = world.wall_ids
        k = 0
        while k < len(walls):
            end = k
            while end + 1 < len(walls) and ids[end + 1] == ids[k]:
                end += 1
            mid = walls[(k + end) // 2].mean(axis=0)
            ax.annotate(str(int(ids[k])), mid, fontsize=6, color="dimgray", ha="center",
                        va="center", zorder=6)
            k = end + 1
    pts = [walls.reshape(-1, 2)] if len(walls) else []
    pts += [world.gates.reshape(-1, 2), np.array([[s.x_mm, s.y_mm], [g.x_mm, g.y_mm]])]
    allp = np.concatenate(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = max(20.0, 0.03 * float(max(hi - lo)))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if grid_mm:
        if not (math.isfinite(grid_mm) and grid_mm > 0):
            raise ValueError(f"grid_mm: expected a finite number > 0, got {grid_mm!r}")
        extent = float(max(hi - lo)) + 2.0 * pad
        spacing = grid_spacing(extent, grid_mm)
        if spacing != grid_mm:
            notes.append(f"a {grid_mm:g} mm grid would draw {extent / grid_mm:.0f} lines "
                         f"across {extent:g} mm; drawing one every {spacing:g} mm instead")
        # labels on every k-th line so they never crowd
        k = max(1, math.ceil(float(max(hi - lo)) / spacing / 12.0))
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_minor_locator(MultipleLocator(spacing))
            axis.set_major_locator(MultipleLocator(spacing * k))
        ax.grid(True, which="both", color="0.88", linewidth=0.5, zorder=0)
        ax.set_axisbelow(True)
    return notes
