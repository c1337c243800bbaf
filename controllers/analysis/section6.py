"""The numbers of paper section VI, measured on one run (docs/section6.md).

Pure functions of a rule base, a run's arrays (readings, firing strengths, commands,
per-step state labels) or a state model, and the few that write them as Markdown text;
no files, no figures. Units: wheel commands in
speed units (8 mm/s, v0 = LEFT wheel, v1 = RIGHT), activations (firing strengths) in
[0, 1], steps of 100 ms, headings in degrees (counter-clockwise positive).

Public API:
    rule_alone_speeds(rb, rule, alphas)    the wheels when one rule fires alone at alpha
    rule_thresholds(rb, rule) -> RuleThresholds   where that rule's motion changes
    best_window, shares, visit_runs, bands, mean_speeds_near, switches, alternations,
        paper_bands, turned_deg, only_after    a run's labels and signals, measured
    turn_outcome(traces, direction) -> TurnOutcome   robots sent at one corner
    pct, table, band_shares_text, shares_text, runs_text   the page's Markdown text
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..engine import FuzzyController
from ..rulebase import RuleBase

__all__ = [
    "RuleThresholds", "TurnOutcome", "alternations", "band_shares_text", "bands",
    "best_window", "mean_speeds_near", "only_after", "paper_bands", "pct", "rule_alone_speeds",
    "rule_thresholds", "runs_text", "shares", "shares_text", "switches", "table",
    "turn_outcome", "turned_deg", "visit_runs",
]


def rule_alone_speeds(rb: RuleBase, rule: int, alphas: Sequence[float]) -> np.ndarray:
    """(v0, v1) per activation alpha when only ``rule`` (1-based) is in the rule base and
    every one of its conditions holds to degree alpha (so the rule fires at alpha).

    Each condition's input is put on a flank of its triangular term where the membership
    is alpha (the rising flank if the term has one, else the falling one).
    """
    alphas = np.asarray(alphas, dtype=float)
    r = rb.rules[rule - 1]
    single = RuleBase(rb.input_terms, rb.output_terms, (r,))
    x = np.zeros((len(alphas), rb.input_terms.shape[0]))
    for i, t in r.conditions:
        lo, mid, hi = rb.input_terms[i, t]
        x[:, i] = lo + alphas * (mid - lo) if mid > lo else hi - alphas * (hi - mid)
    v, w = FuzzyController(single).evaluate(x)
    if not np.allclose(w[:, 0], alphas, atol=1e-9):
        raise ValueError(f"rule {rule} did not fire at the activations asked for")
    return v


@dataclass(frozen=True)
class RuleThresholds:
    """Where a rule firing alone changes the robot's motion (activation units).

    equal: the smallest alpha with v0 >= v1 (below it the right wheel is faster: a left
    turn); right: the smallest alpha with v0 - v1 >= turn (the analyser's Turn Right);
    left: the largest alpha with v1 - v0 >= turn (Turn Left). None where it never happens.
    """

    equal: float | None
    right: float | None
    left: float | None


def rule_thresholds(rb: RuleBase, rule: int, turn: float = 0.5,
                    step: float = 0.0005) -> RuleThresholds:
    """`RuleThresholds` of ``rule`` alone on alpha = step, 2 step, ..., 1."""
    alphas = np.arange(1, round(1 / step) + 1) * step
    v = rule_alone_speeds(rb, rule, alphas)
    diff = v[:, 0] - v[:, 1]

    def first(mask):
        return float(alphas[np.argmax(mask)]) if mask.any() else None

    left = -diff >= turn
    return RuleThresholds(first(diff >= 0), first(diff >= turn),
                          float(alphas[np.flatnonzero(left)[-1]]) if left.any() else None)


def best_window(mask: Sequence[bool], length: int) -> int:
    """Start of the ``length``-step window holding the most True steps (the earliest of
    equals); 0 if the series is shorter than the window."""
    m = np.asarray(mask, dtype=int)
    if len(m) <= length:
        return 0
    sums = np.convolve(m, np.ones(length, dtype=int), mode="valid")
    return int(np.argmax(sums))


def shares(labels: Sequence[str], a: int, b: int) -> dict[str, float]:
    """Share of steps a..b (inclusive) per label, largest first."""
    part = list(labels[a:b + 1])
    out: dict[str, float] = {}
    for lab in part:
        out[lab] = out.get(lab, 0) + 1
    return {k: v / len(part) for k, v in sorted(out.items(), key=lambda kv: -kv[1])}


def visit_runs(labels: Sequence[str], a: int, b: int, min_steps: int = 1
               ) -> list[tuple[str, int, int]]:
    """The visits (label, first step, last step) inside steps a..b; visits shorter than
    ``min_steps`` are merged into the one before (so the sequence reads as in Fig. 21)."""
    runs: list[list] = []
    for t in range(a, b + 1):
        if runs and runs[-1][0] == labels[t]:
            runs[-1][2] = t
        else:
            runs.append([labels[t], t, t])
    merged: list[list] = []
    for r in runs:
        if merged and (r[2] - r[1] + 1 < min_steps or merged[-1][0] == r[0]):
            merged[-1][2] = r[2]
        else:
            merged.append(r)
    return [tuple(r) for r in merged]


def bands(activation: np.ndarray, motions: Sequence[str], mask: np.ndarray
          ) -> dict[str, tuple[int, float, float]]:
    """Per motion, over the steps where ``mask`` holds: (steps, lowest, highest
    activation)."""
    act = np.asarray(activation, dtype=float)
    out = {}
    for m in dict.fromkeys(np.asarray(motions)[mask]):
        sel = mask & (np.asarray(motions) == m)
        out[str(m)] = (int(sel.sum()), float(act[sel].min()), float(act[sel].max()))
    return out


def mean_speeds_near(activation: np.ndarray, commands: np.ndarray, mask: np.ndarray,
                     alpha: float, tol: float = 0.025) -> tuple[int, float, float] | None:
    """(steps, mean v0, mean v1) over the masked steps with activation within ``tol`` of
    ``alpha``; None if there are none."""
    sel = np.asarray(mask) & (np.abs(np.asarray(activation) - alpha) <= tol)
    if not sel.any():
        return None
    c = np.asarray(commands)[sel]
    return int(sel.sum()), float(c[:, 0].mean()), float(c[:, 1].mean())


def switches(labels: Sequence[str], a: str, b: str) -> int:
    """Direct changes from label a to b or b to a between consecutive steps."""
    lab = np.asarray(labels)
    x, y = lab[:-1], lab[1:]
    return int((((x == a) & (y == b)) | ((x == b) & (y == a))).sum())


def alternations(labels: Sequence[str], a: str, b: str) -> int:
    """Changes between labels a and b, skipping the steps with any other label: Fig. 18's
    toggling, which may pass through steps of moving forward."""
    seq = np.asarray(labels)
    seq = seq[(seq == a) | (seq == b)]
    return int((seq[1:] != seq[:-1]).sum())


def paper_bands(activation: np.ndarray, left_max: float = 0.23, right_min: float = 0.35
                ) -> np.ndarray:
    """Section VI-A's reading of rule 2's activation as motion: "turn left" at or below
    ``left_max``, "turn right" above ``right_min``, "forward" between; (T,) strings."""
    act = np.asarray(activation, dtype=float)
    return np.where(act <= left_max, "turn left", np.where(act > right_min, "turn right",
                                                              "forward"))


def turned_deg(pose: np.ndarray) -> float:
    """Net heading change over a path, degrees (unwrapped; > 0 is a left turn)."""
    h = np.unwrap(np.radians(np.asarray(pose)[:, 2]))
    return float(np.degrees(h[-1] - h[0])) if len(h) else 0.0


def only_after(labels: Sequence[str], a: int, b: int, label: str) -> int | None:
    """The first step s in a..b from which every step up to b has ``label``; None if the
    window does not end in it."""
    s = None
    for t in range(b, a - 1, -1):
        if labels[t] != label:
            break
        s = t
    return s


@dataclass(frozen=True)
class TurnOutcome:
    """Robots sent at one corner: share that turned at least ``min_deg`` its way, net
    turn (deg, mean and standard deviation), distance (cm) and collision steps (means)."""

    robots: int
    share_round: float
    turned_mean: float
    turned_std: float
    distance_cm: float
    collision_steps: float


def turn_outcome(traces, direction: float, min_deg: float = 60.0) -> TurnOutcome:
    """`TurnOutcome` of recorded traces at a corner turning ``direction`` (> 0 left)."""
    turned = np.array([turned_deg(t.pose) for t in traces])
    return TurnOutcome(len(traces), float((turned * np.sign(direction) >= min_deg).mean()),
                       float(turned.mean()), float(turned.std()),
                       float(np.mean([t.distance_cm for t in traces])),
                       float(np.mean([t.collision_steps for t in traces])))


# --- text: how the page writes the numbers -------------------------------------------

def pct(x: float) -> str:
    """A share as a percentage with one decimal: 0.1234 -> "12.3%"."""
    return f"{100 * x:.1f}%"


def table(rows: list[tuple[str, str, str]]) -> list[str]:
    """Markdown lines of a "| | paper | ours |" table, one row per (what, paper, ours)."""
    out = ["| | paper | ours |", "|---|---|---|"]
    return out + [f"| {a} | {b} | {c} |" for a, b, c in rows]


def band_shares_text(bands: np.ndarray) -> str:
    """The share of each of `paper_bands`' motions, as "turn left x%, forward y%, ..."."""
    b = np.asarray(bands)
    return ", ".join(f"{m} {pct(float((b == m).mean()))}"
                     for m in ("turn left", "forward", "turn right"))


def shares_text(d: dict[str, float], top: int = 4) -> str:
    """The first ``top`` of `shares`' labels as "A 60.0%, C 30.0%"."""
    return ", ".join(f"{k} {pct(v)}" for k, v in list(d.items())[:top])


def runs_text(runs, limit: int = 10) -> str:
    """`visit_runs`' visits as "A 0-5 → C 6-9", the first ``limit`` of them."""
    parts = [f"{lab} {a}-{b}" for lab, a, b in runs[:limit]]
    return " → ".join(parts) + (" → ..." if len(runs) > limit else "")
