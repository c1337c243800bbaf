"""The chart of ``python -m evolution.compare``: one panel per metric of the comparison.

Every panel has the worlds along x and one bar per controller in each world's group
(the question a reader asks is "who does best here?"), the mean over the noise seeds
with an error bar of one standard deviation where the seeds differ. One legend for the
whole figure sits below the panels, off every bar. A bar that has no value (no seed
reached the goal, so there is no step of reaching it; a world without checkpoints) is
an x on the zero line, not a bar of 0.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .compare_tables import METRICS, Cell

#: Per metric: the panel's title and its y-axis label (units, and what the bar is).
PANELS = {
    "goal": ("goal reached", "share of seeds"),
    "goal_step": ("step of reaching the goal", "control step\n(seeds that reached it)"),
    "checkpoints": ("checkpoints passed", "share of the world's"),
    "collisions": ("collision steps", "steps per episode"),
    "distance_cm": ("distance driven", "cm per episode"),
    "fitness": ("fitness, eq. (18)", "per episode"),
}
SHARES = {"goal", "checkpoints"}  # drawn as percentages, 0 to 100 %
#: The range a metric's values lie in: a whisker stops at its ends (a share above 100 %,
#: a negative count of steps mean nothing). Fitness can be negative.
RANGE = {"goal": (0.0, 1.0), "checkpoints": (0.0, 1.0), "goal_step": (0.0, math.inf),
         "collisions": (0.0, math.inf), "distance_cm": (0.0, math.inf),
         "fitness": (-math.inf, math.inf)}
NO_WHISKER = {"goal"}  # a share of 0/1 outcomes: its sd says nothing the share does not
#: Why a metric can have no value, for the legend's entry of the x.
NO_VALUE = {"goal_step": "no seed reached the goal", "checkpoints": "the world has no checkpoints"}
#: When a mean reaches LOG_FROM collision steps the axis turns logarithmic above
#: LINEAR: one controller stuck on a wall for 1500 steps must not flatten the 10-50 of
#: the rest into the zero line.
COLLISION_LINEAR, COLLISION_LOG_FROM = 10, 100
#: Characters of a name shown under a group and in the legend; a longer one loses its
#: middle, so names that differ at the start or at the end (a seed) stay apart.
MAX_TICK, MAX_LEGEND = 40, 40
TURNED_TICK = 28  # ... and under a group too narrow for it, where the names are turned
CHAR_IN = 0.075  # inches a character takes at 8.5 pt, about
MAX_WIDTH_IN = 300  # matplotlib refuses a picture over 2**16 pixels a side (120 dpi)


def _rows(cells: list[Cell]) -> tuple[list[str], list[str], list[dict[str, Cell]]]:
    """World names in order, controller names in order, and one {controller: cell} per
    world. `compare` lists cells world by world, so a world starts where a controller
    comes again: two worlds that share a name stay two groups."""
    rows: list[dict[str, Cell]] = []
    for c in cells:
        if not rows or c.controller in rows[-1]:
            rows.append({})
        rows[-1][c.controller] = c
    names = list(dict.fromkeys(c.controller for c in cells))
    return [next(iter(r.values())).world for r in rows], names, rows


def _short(text: str, most: int) -> str:
    if len(text) <= most:
        return text
    head = (most - 1) // 2
    return text[:head] + "…" + text[len(text) - (most - 1 - head):]


def _colours(n: int) -> list:
    """n distinct colours: the qualitative tab10 or tab20, a sampled colour map beyond."""
    import matplotlib

    if n <= 20:
        cmap = matplotlib.colormaps["tab10" if n <= 10 else "tab20"]
        return [cmap(i) for i in range(n)]
    return list(matplotlib.colormaps["turbo"](np.linspace(0.05, 0.95, n)))


def values(cell: Cell | None, metric: str) -> tuple[float, float]:
    """The bar of one cell: (mean, sd) over its seeds, checkpoints as a share of the
    world's; NaN where there is none (the cell is missing, no seed has a value, the
    world has no checkpoints)."""
    if cell is None:
        return math.nan, math.nan
    mean, sd = cell.mean_sd(metric)
    if metric == "checkpoints":
        n = cell.n_checkpoints
        return (mean / n, sd / n) if n > 0 else (math.nan, math.nan)
    return mean, sd


def _layout(n_worlds: int, n_names: int) -> tuple[int, float, float]:
    """(columns of panels, panel width, panel height) in inches: a few bars fit two
    panels a row; many get one full-width panel each, ~0.13 in a bar."""
    bars = n_worlds * n_names
    if bars <= 24:
        return 2, max(4.5, 0.22 * bars + 0.3 * n_worlds + 1.2), 2.6
    return 1, min(MAX_WIDTH_IN, max(8.0, 0.13 * bars + 0.3 * n_worlds + 1.2)), 2.4


def _draw_bars(ax, metric: str, rows: list[dict[str, Cell]], names: list[str],
               colours: list) -> bool:
    """One bar per controller in each world's group, an x where there is no value;
    returns whether there is one."""
    width = 0.84 / len(names)
    x = np.arange(len(rows), dtype=float)
    missing = False
    for k, name in enumerate(names):
        mean, sd = np.array([values(r.get(name), metric) for r in rows], dtype=float).T
        pos = x + (k - (len(names) - 1) / 2) * width
        have = np.isfinite(mean)
        ax.bar(pos[have], mean[have], width, color=colours[k], label=name, linewidth=0)
        spread = have & np.isfinite(sd) & (sd > 0)  # no whisker where every seed agrees
        if spread.any() and metric not in NO_WHISKER:
            lo, hi = RANGE[metric]
            m, d = mean[spread], sd[spread]
            ax.errorbar(pos[spread], m, yerr=[np.minimum(d, m - lo), np.minimum(d, hi - m)],
                        fmt="none", ecolor="0.25", elinewidth=0.7,
                        capsize=min(2.5, 60 * width / len(rows)))
        if not have.all():
            missing = True
            ax.plot(pos[~have], np.zeros((~have).sum()), "x", color=colours[k], ms=4, mew=1,
                    clip_on=False, zorder=3)
    return missing


def _ticks(worlds: list[str], width_in: float) -> tuple[list[str], bool]:
    """The world names under the groups, and whether they are turned (30 degrees) because
    level they would run into each other."""
    per_group_in = (width_in - 1.2) / max(1, len(worlds))
    turned = max(len(_short(w, MAX_TICK)) for w in worlds) * CHAR_IN > per_group_in * 0.9
    return [_short(w, TURNED_TICK if turned else MAX_TICK) for w in worlds], turned


def _style(ax, metric: str, labels: list[str], turned: bool, top: float) -> None:
    """Title, axis, world names, the lines between world groups; ``top`` is the panel's
    highest mean."""
    from matplotlib.ticker import PercentFormatter

    title, ylabel = PANELS[metric]
    ax.set_title(title, fontsize=10, loc="left", fontweight="bold")
    ax.set_ylabel(ylabel, fontsize=8.5)
    ax.set_xlim(-0.5, len(labels) - 0.5)
    ax.set_xticks(np.arange(len(labels)), labels, fontsize=8.5,
                  rotation=30 if turned else 0, ha="right" if turned else "center",
                  rotation_mode="anchor")
    ax.tick_params(axis="x", length=0)
    ax.tick_params(axis="y", labelsize=8)
    for b in np.arange(len(labels) - 1) + 0.5:
        ax.axvline(b, color="0.85", lw=0.8, zorder=0)
    ax.grid(axis="y", alpha=0.3)
    ax.set_axisbelow(True)
    if metric in SHARES:
        ax.set_ylim(0, 1.08)
        ax.yaxis.set_major_formatter(PercentFormatter(1.0, decimals=0))
    elif metric == "collisions" and top >= COLLISION_LOG_FROM:
        from matplotlib.ticker import FuncFormatter

        ax.set_yscale("symlog", linthresh=COLLISION_LINEAR, linscale=0.6)
        ax.set_ylim(bottom=0)
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.set_ylabel(f"{ylabel}\n(log above {COLLISION_LINEAR})", fontsize=8.5)
    elif metric == "fitness":
        ax.axhline(0, color="0.3", lw=0.8)
    else:
        ax.set_ylim(bottom=0)


def comparison_figure(cells: list[Cell]):
    """The chart as a matplotlib Figure: a panel per metric in `METRICS` order."""
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    worlds, names, rows = _rows(cells)
    ncols, width_in, height_in = _layout(len(worlds), len(names))
    labels, turned = _ticks(worlds, width_in)
    if turned:  # the turned names take height from the panel: give it back
        height_in += 0.5 * CHAR_IN * max(len(s) for s in labels)
    nrows = math.ceil(len(METRICS) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(width_in * ncols, height_in * nrows + 0.8),
                             layout="constrained", squeeze=False)
    colours = _colours(len(names))
    missing = []
    for ax, metric in zip(axes.flat, METRICS, strict=False):
        if _draw_bars(ax, metric, rows, names, colours):
            missing.append(NO_VALUE.get(metric, "not run"))
        means = [values(r.get(n), metric)[0] for r in rows for n in names]
        _style(ax, metric, labels, turned, max(filter(math.isfinite, means), default=0.0))
    for ax in axes.flat[len(METRICS):]:
        ax.set_visible(False)
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in colours]
    entries = [_short(n, MAX_LEGEND) for n in names]
    if missing:
        handles.append(Line2D([], [], marker="x", ls="none", color="0.3", ms=5, mew=1))
        entries.append(f"no value ({'; '.join(dict.fromkeys(missing))})")
    _legend(fig, handles, entries, _legend_title(cells))
    return fig


def _legend(fig, handles: list, labels: list[str], title: str) -> None:
    """One legend for the figure, below the panels (off every bar): in one row if it
    fits the figure's width (measured, not guessed), else in rows of equal length."""
    renderer = fig.canvas.get_renderer()
    style = {"loc": "outside lower center", "frameon": False, "fontsize": 9, "title": title,
             "title_fontsize": 9, "columnspacing": 1.2, "handlelength": 1.5}
    fits = 1
    for ncol in range(len(labels), 1, -1):
        legend = fig.legend(handles, labels, ncol=ncol, **style)
        wide = legend.get_window_extent(renderer).width
        legend.remove()
        if wide <= fig.bbox.width:
            fits = ncol
            break
    rows = math.ceil(len(labels) / fits)
    fig.legend(handles, labels, ncol=math.ceil(len(labels) / rows), **style)


def _legend_title(cells: list[Cell]) -> str:
    seeds = {len(c.values["goal"]) for c in cells}
    over = f"{seeds.pop()} noise seeds" if len(seeds) == 1 else "the noise seeds"
    return f"bars: mean over {over}; whiskers: ± 1 sd (where the seeds differ)"


def plot_comparison(cells: list[Cell], path: str | Path) -> None:
    """Write the chart of ``cells`` (`compare`'s, world by world) to ``path`` atomically.

    Raises:
        OSError: the file cannot be written (a full disk, a missing folder).
    """
    from khepsim.plot import save_figure

    save_figure(comparison_figure(cells), path)
