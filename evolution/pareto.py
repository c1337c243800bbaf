"""The Pareto front of a multi-objective run, for people: a plot and a Markdown page.

Members are the dicts of pareto.json (`archive.member_dict`): "objectives" (name ->
value), "evaluation" (the terms of eq. (18), the smoothness means wheel_change and spin
in speed units per step, and the fitness), "rules" (text lines).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from controllers.fitness import Evaluation

from . import ga
from .limits import OBJECTIVES

_COUNTS = ("checkpoints", "collisions", "rules", "fuzzy_sets")  # whole numbers
_UNITS = {"distance": "distance (cm)", "fuzzy_sets": "fuzzy sets",
          "collisions": "collision steps",
          "wheel_change": "wheel change (speed units/step)",
          "spin": "spin |v1 - v0| (speed units/step)"}


def label(objective: str) -> str:
    """An axis label: the term, its unit and its sense, e.g. "rules (min)"."""
    sense = "max" if OBJECTIVES[objective] > 0 else "min"
    return f"{_UNITS.get(objective, objective)} ({sense})"


def _dodge(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """x moved a little where several markers share (x, y), so that each stays visible
    (counts such as rules and checkpoints coincide often)."""
    x = x.astype(float).copy()
    unique = np.unique(x)
    step = float(np.min(np.diff(unique))) if len(unique) > 1 else 1.0
    seen: dict[tuple[float, float], list[int]] = {}
    for i, key in enumerate(zip(x.tolist(), y.tolist(), strict=True)):
        seen.setdefault(key, []).append(i)
    for rows in seen.values():
        if len(rows) > 1:
            x[rows] += np.linspace(-0.3, 0.3, len(rows)) * step
    return x


def _panel(ax, front: np.ndarray, population: np.ndarray, i: int, j: int,
           colour: int | None, objectives: tuple[str, ...]):
    """One scatter of objective j against i: the population in grey, then one marker per
    distinct (x, y, colour) of the front, labelled with its first member's number and how
    many more members share it."""
    ax.scatter(population[:, i], population[:, j], s=10, color="0.75",
               label="final population")
    cols = [i, j] + ([colour] if colour is not None else [])
    points, first, count = np.unique(front[:, cols], axis=0, return_index=True,
                                     return_counts=True)
    x = _dodge(points[:, 0], points[:, 1])
    style = dict(s=40, edgecolor="k", lw=0.5, label="Pareto front", zorder=3)
    art = (ax.scatter(x, points[:, 1], color="tab:red", **style) if colour is None else
           ax.scatter(x, points[:, 1], c=points[:, 2], cmap="viridis", **style))
    if len(points) <= 60:
        for xk, yk, k, n in zip(x, points[:, 1], first, count, strict=True):
            ax.annotate(f"{k}" + (f" +{n - 1}" if n > 1 else ""), (xk, yk), xytext=(3, 3),
                        textcoords="offset points", fontsize=7)
    from matplotlib.ticker import MaxNLocator

    for axis, k in ((ax.xaxis, i), (ax.yaxis, j)):
        if objectives[k] in _COUNTS:
            axis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel(label(objectives[i]))
    ax.set_ylabel(label(objectives[j]))
    ax.grid(alpha=0.3)
    return art


def plot_front(members: list[dict], population: list[Evaluation],
               objectives: tuple[str, ...], path: Path, title: str | None = None) -> None:
    """The front: the first two objectives against each other, a third as colour; with
    four or more, small multiples of every pair (coloured by the first objective not in
    the pair). Front members are numbered as in pareto.json; grey: the final population.

    Args:
        members: pareto.json's members; population: the final population's
            evaluations; objectives: the run's (2 or more).
    """
    import matplotlib.pyplot as plt

    from khepsim.plot import save_figure

    front = np.array([[m["objectives"][o] for o in objectives] for m in members], float)
    pop = np.array([ga.objective_values(e, objectives) for e in population], float)
    pop = pop.reshape(-1, len(objectives))
    n = len(objectives)
    if n <= 3:
        pairs = [(0, 1, 2 if n == 3 else None)]
    else:
        pairs = [(i, j, next(c for c in range(n) if c not in (i, j)))
                 for i in range(n) for j in range(i + 1, n)]
    cols = min(3, len(pairs))
    rows = -(-len(pairs) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.5 if n <= 3 else 4.2 * cols, 4.6 * rows),
                             squeeze=False)
    for ax, (i, j, c) in zip(axes.flat, pairs, strict=False):
        art = _panel(ax, front, pop, i, j, c, objectives)
        if c is not None:
            fig.colorbar(art, ax=ax, label=label(objectives[c]))
    for ax in list(axes.flat)[len(pairs):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8, loc="best")
    fig.suptitle(title or f"Pareto front: {len(members)} non-dominated controllers "
                          f"(k +n: member k of pareto.json and n more with its values)",
                 fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def front_markdown(members: list[dict], objectives: tuple[str, ...], evaluated: int) -> str:
    """pareto.md: every member's objectives and terms in a table, then its rules."""
    senses = ", ".join(label(o) for o in objectives)
    lines = ["# Pareto front", "",
             f"{len(members)} non-dominated controllers of {evaluated} evaluations; "
             f"objectives: {senses}. Load member K with `--controller pareto.json#K` "
             f"(`python -m evolution.compare`, `python -m controllers.analyze`, "
             f"`python -m khepsim.run`).", "",
             "| member | checkpoints | collision steps | distance (cm) | rules | fuzzy sets "
             "| wheel change (/step) | spin (/step) | fitness, eq. (18) | goal step "
             "| generation |", "|" + "---|" * 11]
    for m in members:
        e = m["evaluation"]
        goal = "-" if e["goal_step"] is None else e["goal_step"]
        lines.append(f"| {m['member']} | {e['checkpoints']} | {e['collisions']} | "
                     f"{e['distance_cm']:.0f} | {e['rules']} | {e['fuzzy_sets']} | "
                     f"{e.get('wheel_change', 0.0):.2f} | {e.get('spin', 0.0):.2f} | "
                     f"{e['fitness']:.1f} | {goal} | {m['generation']} |")
    for m in members:
        values = ", ".join(f"{o} {m['objectives'][o]:g}" for o in objectives)
        lines += ["", f"## Member {m['member']}: {values}", "", "```", *m["rules"], "```"]
    return "\n".join(lines) + "\n"
