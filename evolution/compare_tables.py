"""What ``python -m evolution.compare`` measures and the tables it writes: one `Cell` per
controller and world (a value per noise seed of each of `METRICS`), as Markdown and CSV.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass

import numpy as np

#: The measures of an episode, in the tables' and the chart's order.
METRICS = ("goal", "goal_step", "checkpoints", "collisions", "distance_cm", "fitness")


@dataclass
class Cell:
    """One controller in one world: a value per seed for each metric."""

    controller: str
    world: str
    n_checkpoints: int
    values: dict[str, np.ndarray]

    def mean_sd(self, metric: str) -> tuple[float, float]:
        """Mean and (population) sd of ``metric`` over the seeds that have a value (the
        step of reaching the goal only where it was reached); NaN where none has."""
        v = self.values[metric]
        v = v[~np.isnan(v)]
        return (float(v.mean()), float(v.std())) if len(v) else (float("nan"), float("nan"))


def _fmt(cell: Cell, metric: str) -> str:
    m, sd = cell.mean_sd(metric)
    if metric == "goal":
        return f"{m:.0%}"
    if np.isnan(m):
        return "-"
    return f"{m:.0f} ± {sd:.0f}" if metric != "checkpoints" else (
        f"{m:.1f} ± {sd:.1f} / {cell.n_checkpoints}")


def table_markdown(cells: list[Cell]) -> str:
    """One Markdown row per world and controller: every metric, mean ± sd."""
    head = ("| world | controller | goal reached | step of reaching it | checkpoints | "
            "collision steps | distance (cm) | fitness |")
    rows = [head, "|" + "---|" * 8]
    for c in cells:
        rows.append(f"| {c.world} | {c.controller} | "
                    + " | ".join(_fmt(c, m) for m in METRICS) + " |")
    return "\n".join(rows) + "\n"


def table_csv(cells: list[Cell]) -> str:
    """One CSV row per world and controller: each metric's mean and sd (6 digits)."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["world", "controller", "seeds"]
               + [f"{m}_{s}" for m in METRICS for s in ("mean", "sd")])
    for c in cells:
        w.writerow([c.world, c.controller, len(c.values["goal"])]
                   + [f"{x:.6g}" for m in METRICS for x in c.mean_sd(m)])
    return buf.getvalue()


def summary_markdown(cells: list[Cell]) -> str:
    """One row per controller over all its worlds and seeds: goal share, steps to the
    goal (of the episodes that reached it), collision steps and distance per episode."""
    head = ("| controller | worlds | episodes | goal reached | steps to goal | "
            "collision steps per episode | distance per episode (cm) |")
    rows = [head, "|" + "---|" * 7]
    for name in dict.fromkeys(c.controller for c in cells):
        mine = [c for c in cells if c.controller == name]

        def pooled(metric: str, mine=mine) -> np.ndarray:
            v = np.concatenate([c.values[metric] for c in mine])
            return v[~np.isnan(v)]

        steps = pooled("goal_step")
        rows.append(f"| {name} | {len(mine)} | {len(pooled('goal'))} | "
                    f"{pooled('goal').mean():.0%} | "
                    f"{f'{steps.mean():.0f}' if len(steps) else '-'} | "
                    f"{pooled('collisions').mean():.1f} | {pooled('distance_cm').mean():.0f} |")
    return "\n".join(rows) + "\n"
