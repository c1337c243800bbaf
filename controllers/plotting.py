"""Plots of rule bases: all membership functions on one page, like the paper's Fig. 14."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .rulebase import (
    INPUT_NAMES,
    INPUT_TERMS,
    INPUT_UNIVERSE,
    OUTPUT_NAMES,
    OUTPUT_TERMS,
    OUTPUT_UNIVERSE,
    RuleBase,
    membership,
)

_COLORS = ("tab:blue", "tab:green", "tab:orange", "tab:red")


def _draw(ax, terms: np.ndarray, names: tuple[str, ...], lo: float, hi: float, title: str,
          used: set[int]) -> None:
    x = np.unique(np.concatenate([np.linspace(lo, hi, 401), terms.ravel()]))
    for t, (abc, name) in enumerate(zip(terms, names, strict=True)):
        style = "-" if t in used else ":"
        ax.plot(x, membership(x, abc), style, color=_COLORS[t], lw=1.6 if t in used else 1.0)
        peak = float(abc[1])
        ax.text(peak, 1.04, name, ha="center", va="bottom", fontsize=7, color=_COLORS[t])
    ax.set_xlim(lo, hi)
    ax.set_ylim(0, 1.2)
    ax.set_yticks([0, 0.5, 1])
    ax.set_title(title, fontsize=9)
    ax.tick_params(labelsize=7)


def plot_membership(rulebase: RuleBase, path: str | Path) -> Path:
    """Write a PNG of the terms of d0..d7 (reading units) and v0, v1 (speed units).

    A 3 x 4 grid: d0..d3, d4..d7, then v0 and v1. Terms some rule uses are solid, the
    others dotted; an input no rule uses is titled "(unused)". Returns the path.
    """
    # Figure + Agg canvas: no pyplot, so no global backend state is touched
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 4)
    used_in = rulebase.used_inputs
    for i, name in enumerate(INPUT_NAMES):
        used = {t for r in rulebase.rules for j, t in r.conditions if j == i}
        title = name if i in used_in else f"{name} (unused)"
        _draw(axes.flat[i], rulebase.input_terms[i], INPUT_TERMS, *INPUT_UNIVERSE, title, used)
    for o, name in enumerate(OUTPUT_NAMES):
        used = set(rulebase.used_output_terms(o))
        wheel = "left" if o == 0 else "right"
        _draw(axes[2, o], rulebase.output_terms[o], OUTPUT_TERMS, *OUTPUT_UNIVERSE,
              f"{name} ({wheel} wheel)", used)
    grid = axes[2, 2].get_subplotspec().get_gridspec()
    for ax in axes[2, 2:]:
        ax.remove()
    text_ax = fig.add_subplot(grid[2, 2:])
    text_ax.axis("off")
    rules = text_ax.text(0.0, 1.0, str(rulebase), fontsize=6, va="top", family="monospace",
                         transform=text_ax.transAxes)
    rules.set_in_layout(False)  # long rules must not squeeze the plots
    fig.suptitle(f"Membership functions ({rulebase.n_rules} rules)", fontsize=11)
    out = Path(path)
    fig.savefig(out, format="png", dpi=110)
    return out
