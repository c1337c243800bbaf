"""The paper's analysis figures (Fig. 15-24) for any controller and segment.

* `plot_segment_trajectory`: the maze zoomed on a segment, the path coloured by state and
  the robot with its IR rays at four moments (Fig. 16, 19, 22).
* `plot_segment_signals`: sensor readings, rule activations and wheel speeds against the
  step, with the state drawn underneath as a coloured band (Fig. 17, 20, 24).
* `plot_speed_vs_activation`: wheel speeds against one rule's activation (Fig. 17a, 20a).
* `draw_state_diagram`: the state-transition diagram (Fig. 15, 18, 21, 23).

Every function returns the Figure and, given a path, writes a PNG atomically.
Rules are numbered from 1 (Table II); v0 is the LEFT wheel, v1 the RIGHT.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from khepsim.plot import draw_robot, save_figure  # noqa: E402
from khepsim.worldplot import draw_world  # noqa: E402

from .segments import BehaviourSegment  # noqa: E402
from .state_model import StateModel, state_colours  # noqa: E402

KIND_TITLES = {"corridor": "Passing through a corridor", "turn around": "Turning around",
               "corner": "Cornering"}
#: sensors shown by default per segment kind (the paper's Fig. 17b and 20b)
KIND_SENSORS = {"corridor": (0, 4, 5), "turn around": (0, 2, 4, 5), "corner": (0, 4, 5)}


def _finish(fig, path: str | Path | None):
    if path is not None:
        save_figure(fig, path)
    return fig


def _steps(seg: BehaviourSegment, n: int) -> np.ndarray:
    return np.arange(max(seg.start, 0), min(seg.end, n - 1) + 1)


def relevant_rules(firing: np.ndarray, seg: BehaviourSegment, k: int = 3) -> list[int]:
    """Up to k 1-based rule numbers with the largest mean activation over the segment
    (only rules that fire in it), in rule order."""
    w = np.asarray(firing)[_steps(seg, len(firing))]
    mean = w.mean(axis=0) if len(w) else np.zeros(w.shape[1])
    top = [int(j) for j in np.argsort(-mean, kind="stable")[:k] if mean[j] > 0]
    return sorted(j + 1 for j in top)


def key_rule(firing: np.ndarray, commands: np.ndarray, seg: BehaviourSegment) -> int | None:
    """The rule (1-based) whose activation best explains the turning in the segment:
    largest |correlation| with v0 - v1 among rules firing in at least 10 % of its steps;
    the most active rule if no correlation is defined; None if no rule fires."""
    t = _steps(seg, len(firing))
    w, c = np.asarray(firing)[t], np.asarray(commands)[t]
    turn = c[:, 0] - c[:, 1]
    best, best_r = None, -1.0
    for j in range(w.shape[1]):
        if (w[:, j] > 0).mean() < 0.1 or np.std(w[:, j]) == 0 or np.std(turn) == 0:
            continue
        r = abs(float(np.corrcoef(w[:, j], turn)[0, 1]))
        if r > best_r:
            best, best_r = j + 1, r
    if best is None:
        rr = relevant_rules(firing, seg, 1)
        best = rr[0] if rr else None
    return best


def plot_segment_trajectory(world, trace, seg: BehaviourSegment, path: str | Path | None = None, *,
                            labels: Sequence[str] | None = None,
                            colours: dict[str, str] | None = None, moments: int = 4,
                            pad_mm: float = 70.0, robot=None):
    """One panel per moment, (a) (b) ... as in Fig. 16: the world zoomed on the segment's
    path (plus pad_mm), the path so far coloured by state (labels: per-step state labels
    of the whole run; by step if None), the rest of it faint, and the robot with its
    sensor rays at that step. Moments are evenly spaced from the first step to the last."""
    t = _steps(seg, len(trace.pose))
    xy = trace.pose[t, :2]
    marks = np.unique(np.linspace(t[0], t[-1], moments).astype(int))
    cols = 2 if len(marks) == 4 else len(marks)
    rows = -(-len(marks) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.2 * rows + 0.6), squeeze=False)
    segs = np.stack([xy[:-1], xy[1:]], axis=1) if len(xy) > 1 else np.zeros((0, 2, 2))
    if labels is not None:
        colours = colours or state_colours(labels)
        seg_colours = [colours[labels[k]] for k in t[:-1]]
    else:
        cmap = plt.get_cmap("viridis")
        seg_colours = [cmap(k / max(len(segs) - 1, 1)) for k in range(len(segs))]
    lo, hi = xy.min(axis=0) - pad_mm, xy.max(axis=0) + pad_mm
    half, mid = max(hi - lo) / 2, (lo + hi) / 2
    for k, ax in enumerate(axes.flat):
        if k >= len(marks):
            ax.axis("off")
            continue
        step = int(marks[k])
        n = step - t[0]
        draw_world(ax, world)
        ax.add_collection(LineCollection(segs, colors="0.8", lw=1.0, zorder=6))
        ax.add_collection(LineCollection(segs[:n], colors=seg_colours[:n], lw=2.5, zorder=7))
        draw_robot(ax, world, trace.pose[step], robot)
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        state = f": {labels[step]}" if labels is not None else ""
        ax.set_title(f"({chr(97 + k)}) step {step}{state}", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.xaxis.label.set_size(7)
        ax.yaxis.label.set_size(7)
        if k < len(marks) - cols:  # the panel below has its own title there
            ax.set_xlabel("")
    if labels is not None:
        shown = list(dict.fromkeys(labels[k] for k in t))
        fig.legend(handles=[Patch(color=colours[s], label=s) for s in shown], fontsize=7,
                   loc="lower center", ncol=min(3, len(shown)), frameon=False)
    fig.suptitle(f"{KIND_TITLES.get(seg.kind, seg.kind)}: steps {seg.start}-{seg.end}",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.06 if labels is not None else 0, 1, 1))
    return _finish(fig, path)


def _state_band(ax, model: StateModel, t: np.ndarray, colours: dict[str, str]) -> list[str]:
    shown = []
    for v in model.visits:
        a, b = max(v.start, t[0]), min(v.end, t[-1])
        if a <= b:
            ax.axvspan(a - 0.5, b + 0.5, color=colours[v.state], lw=0)
            shown.append(v.state)
    ax.set_yticks([])
    ax.set_ylabel("state", rotation=0, ha="right", va="center")
    return list(dict.fromkeys(shown))


def plot_segment_signals(trace, firing: np.ndarray, model: StateModel, seg: BehaviourSegment,
                         path: str | Path | None = None, *, sensors: Sequence[int] | None = None,
                         rules: Sequence[int] | None = None,
                         colours: dict[str, str] | None = None):
    """Readings of `sensors` (default: by segment kind), activations of `rules` (1-based;
    default: the most active in the segment) and wheel speeds v0, v1 against the step,
    with the state (model.labels) as a coloured band underneath."""
    t = _steps(seg, len(trace.pose))
    sensors = list(sensors if sensors is not None else KIND_SENSORS.get(seg.kind, (0, 2, 5)))
    rules = list(rules if rules is not None else relevant_rules(firing, seg))
    colours = colours or state_colours([s.label for s in model.states])
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True,
                             gridspec_kw={"height_ratios": [3, 3, 3, 0.7]})
    for s in sensors:
        axes[0].plot(t, trace.readings[t, s], lw=1, label=f"d{s}")
    axes[0].set_ylabel("reading")
    axes[0].set_ylim(-20, 1043)
    for r in rules:
        axes[1].plot(t, np.asarray(firing)[t, r - 1], lw=1, label=f"rule {r}")
    axes[1].set_ylabel("activation")
    axes[1].set_ylim(-0.03, 1.03)
    axes[2].plot(t, trace.commands[t, 0], lw=1, label="v0 (left)")
    axes[2].plot(t, trace.commands[t, 1], lw=1, label="v1 (right)")
    axes[2].axhline(0, color="0.7", lw=0.6)
    axes[2].set_ylabel("wheel speed")
    axes[2].set_ylim(-10.5, 10.5)
    for ax in axes[:3]:
        if ax.lines:
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        ax.grid(True, color="0.92", lw=0.5)
    shown = _state_band(axes[3], model, t, colours)
    axes[3].legend(handles=[Patch(color=colours[s], label=s) for s in shown], fontsize=7,
                   loc="upper left", bbox_to_anchor=(0.0, -0.9), ncol=2, frameon=False)
    axes[3].set_xlabel("control step (100 ms)")
    axes[0].set_title(f"{KIND_TITLES.get(seg.kind, seg.kind)}: steps {seg.start}-{seg.end}",
                      fontsize=10)
    return _finish(fig, path)


def plot_speed_vs_activation(trace, firing: np.ndarray, rule: int, seg: BehaviourSegment,
                             path: str | Path | None = None):
    """Wheel speeds v0, v1 (speed units) against rule `rule`'s (1-based) activation over
    the segment's steps, as the paper's Fig. 17a / 20a."""
    t = _steps(seg, len(trace.pose))
    w = np.asarray(firing)[t, rule - 1]
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    ax.scatter(w, trace.commands[t, 0], s=12, marker="o", label="v0 (left)", alpha=0.7)
    ax.scatter(w, trace.commands[t, 1], s=14, marker="x", label="v1 (right)", alpha=0.7)
    ax.set_xlabel(f"activation of rule {rule}")
    ax.set_ylabel("wheel speed (speed units)")
    ax.set_ylim(-10.5, 10.5)
    ax.grid(True, color="0.92", lw=0.5)
    ax.legend(fontsize=8)
    ax.set_title(f"{KIND_TITLES.get(seg.kind, seg.kind)}, steps {seg.start}-{seg.end}: "
                 f"speed against rule {rule}", fontsize=10)
    return _finish(fig, path)


def draw_state_diagram(model: StateModel, path: str | Path | None = None, *,
                       min_share: float = 0.0, max_states: int = 12,
                       title: str | None = None):
    """The state-transition graph: node area proportional to time share, edge width to
    transition count, the most frequent edges labelled 'count (probability)'.

    Only the max_states largest states with share >= min_share are drawn (the title says
    how many were left out); the JSON and DOT outputs keep them all.
    """
    import networkx as nx

    shown = [s for s in model.states if s.share >= min_share][:max_states]
    names = {s.label for s in shown}
    colours = state_colours([s.label for s in model.states])
    g = nx.DiGraph()
    for s in shown:
        g.add_node(s.label)
    edges = [tr for tr in model.transitions if tr.source in names and tr.target in names]
    for tr in edges:
        g.add_edge(tr.source, tr.target, count=tr.count)
    pos = nx.circular_layout([s.label for s in shown]) if len(shown) > 1 else {
        s.label: np.zeros(2) for s in shown}
    fig, ax = plt.subplots(figsize=(9, 8))
    smax = max((s.share for s in shown), default=1.0)
    sizes = [300 + 4500 * s.share / smax for s in shown]
    nx.draw_networkx_nodes(g, pos, nodelist=[s.label for s in shown], node_size=sizes,
                           node_color=[colours[s.label] for s in shown], alpha=0.9, ax=ax)
    cmax = max((tr.count for tr in edges), default=1)
    nx.draw_networkx_edges(g, pos, edgelist=[(tr.source, tr.target) for tr in edges],
                           width=[0.4 + 5.5 * tr.count / cmax for tr in edges],
                           nodelist=[s.label for s in shown], node_size=sizes,
                           arrowsize=12, connectionstyle="arc3,rad=0.15", edge_color="0.35",
                           alpha=0.7, ax=ax)
    for tr in edges[:12]:  # label the busiest edges at their curve's midpoint
        p, q = np.asarray(pos[tr.source]), np.asarray(pos[tr.target])
        d = q - p
        m = (p + q) / 2 + 0.5 * 0.15 * np.array([d[1], -d[0]])
        ax.annotate(f"{tr.count} ({tr.probability:.2f})", m, fontsize=7, ha="center",
                    va="center", bbox={"fc": "white", "ec": "none", "alpha": 0.7, "pad": 0.5})
    ax.set_xlim(-1.7, 1.7)
    ax.set_ylim(-1.5, 1.5)
    ax.set_aspect("equal")
    ax.apply_aspect()
    # node radius in data units: node_size is an area in points^2
    unit_pt = (ax.transData.transform((1, 0)) - ax.transData.transform((0, 0)))[0] * 72 / fig.dpi
    for s, size in zip(shown, sizes, strict=True):
        p = np.asarray(pos[s.label], dtype=float)
        u = p / np.linalg.norm(p) if np.linalg.norm(p) > 0 else np.array([0.0, -1.0])
        at = p + u * (np.sqrt(size) / 2 / unit_pt + 0.04)
        ha = "left" if u[0] > 0.35 else "right" if u[0] < -0.35 else "center"
        va = "bottom" if u[1] > 0.35 else "top" if u[1] < -0.35 else "center"
        text = "\n".join(line for part in s.label.split(" / ")
                         for line in textwrap.wrap(part, 24))
        ax.annotate(f"{text}\n{100 * s.share:.1f}%, mean {s.mean_dwell:.1f} steps", at,
                    ha=ha, va=va, fontsize=8)
    ax.axis("off")
    left_out = len(model.states) - len(shown)
    head = title or f"State transitions ({model.n_steps} steps)"
    if left_out:
        head += f"\n{left_out} smaller states not drawn (see the JSON)"
    ax.set_title(head, fontsize=10)
    return _finish(fig, path)
