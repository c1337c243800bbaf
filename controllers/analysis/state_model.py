"""The behaviour state model of paper section VI (Fig. 15, 18, 21, 23), for any controller.

Per control step the robot is in a *state*: the set of rules whose firing strength is
above a threshold (the paper: > 0) together with a *motion primitive* read off the wheel
commands (forward, turn left, turn right, backward, spin, stop). Consecutive steps in the
same state form a *visit*; visits give time shares, dwell times and a transition graph.
Rules are numbered from 1 as in the paper's Table II ("rules 2+7" = rules[1] and rules[6]).

States may be named by the user with a small JSON file (see :class:`StateNames`), e.g.
``{"2": "Corridor Passing", "2+7": "Wall Following", "5+*": "Collision Avoidance"}``.
A state's label is its identity: steps with the same label are the same state, so giving
two rule sets the same name merges them.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from khepsim.atomic import write_text_atomic

from .statenames import MOTIONS, NamesLike, StateNames, as_state_names

DETAILS = ("full", "rules")


@dataclass(frozen=True)
class MotionThresholds:
    """How wheel commands (v0 LEFT, v1 RIGHT, Khepera speed units, 1 unit = 8 mm/s) map
    to a motion primitive. v0 > v1 turns RIGHT (clockwise), v1 > v0 turns LEFT.

    still: both |v0| and |v1| <= still (speed units) -> "stop".
    turn: |v0 - v1| >= turn (speed units) -> the robot turns; below it, it drives straight
        ("forward" or "backward"). 1 unit of difference turns 0.87 deg per 100 ms step.
    spin_ratio: a turn with |v0 + v1| <= spin_ratio * |v0 - v1| is "spin" (in place): with
        the default 1 the wheels run in opposite directions (or one stands), i.e. the
        centre of rotation lies between the wheels. Dimensionless.
    Otherwise a turn with v0 + v1 < 0 is "backward", else "turn left" / "turn right".
    """

    still: float = 0.25
    turn: float = 0.5
    spin_ratio: float = 1.0

    def __post_init__(self) -> None:
        if not (self.still >= 0 and self.turn > 0 and self.spin_ratio >= 0):
            raise ValueError(f"motion thresholds need still >= 0, turn > 0, spin_ratio >= 0, "
                             f"got {self}")


def classify_motion(commands: np.ndarray, thresholds: MotionThresholds | None = None
                    ) -> list[str]:
    """Motion primitive per step (one of MOTIONS) for commands (T, 2) = (v0, v1)."""
    th = thresholds or MotionThresholds()
    c = np.asarray(commands, dtype=float).reshape(-1, 2)
    v0, v1 = c[:, 0], c[:, 1]
    total, diff = v0 + v1, v0 - v1
    turning = np.abs(diff) >= th.turn
    out = np.where(diff > 0, 2, 1)  # turn right / turn left
    out = np.where(turning, out, 0)  # forward
    out = np.where(total < 0, 3, out)  # backward, straight or turning
    out = np.where(turning & (np.abs(total) <= th.spin_ratio * np.abs(diff)), 4, out)
    out = np.where(np.maximum(np.abs(v0), np.abs(v1)) <= th.still, 5, out)
    return [MOTIONS[k] for k in out]


def firing_sets(firing: np.ndarray, threshold: float = 0.0) -> list[frozenset[int]]:
    """Per step, the 1-based numbers of the rules with firing strength > threshold.

    firing: (T, R) firing strengths in [0, 1].
    """
    w = np.asarray(firing, dtype=float)
    if w.ndim != 2:
        raise ValueError(f"firing strengths must have shape (T, R), got {w.shape}")
    on = w > threshold
    return [frozenset((np.flatnonzero(row) + 1).tolist()) for row in on]


def rules_text(rules: frozenset[int] | Sequence[int]) -> str:
    """'2+7' for rules {2, 7}; 'none' for no rule."""
    return "+".join(str(r) for r in sorted(rules)) or "none"



def state_label(rules: frozenset[int], motion: str, names: StateNames | None = None,
                detail: str = "full") -> str:
    """A step's label: 'rules 2+7 / turn right', or the user's name ('Wall Following /
    turn right'; just the name if its key gave a motion). detail='rules' leaves the
    motion out ('rules 2+7', 'Wall Following')."""
    if detail not in DETAILS:
        raise ValueError(f"detail must be one of {DETAILS}, got {detail!r}")
    entry = names.lookup(rules, motion) if names is not None else None
    if entry is not None and entry.motion is not None:
        return entry.name
    base = entry.name if entry is not None else (
        f"rules {rules_text(rules)}" if rules else "no rule")
    return base if detail == "rules" else f"{base} / {motion}"


def step_labels(firing: np.ndarray, commands: np.ndarray, names: NamesLike = None,
                threshold: float = 0.0, motion: MotionThresholds | None = None,
                detail: str = "full") -> list[str]:
    """Per step, a short label of the robot's state (see `state_label`).

    firing (T, R), commands (T, 2) (v0 left, v1 right, speed units); returns T strings.
    """
    sets, motions = _sets_and_motions(firing, commands, threshold, motion)
    return _labels(sets, motions, _checked_names(names, np.shape(firing)[1]), detail)


def trace_labels(controller, trace, names: NamesLike = None, threshold: float = 0.0,
                 detail: str = "full") -> list[str]:
    """Per-step labels of a run (khepsim.Trace) of a FuzzyController (for animations)."""
    return step_labels(controller.firing_strength(trace.readings), trace.commands, names,
                       threshold, detail=detail)


def _checked_names(names: NamesLike, n_rules: int) -> StateNames | None:
    nm = as_state_names(names)
    if nm is not None:
        nm.check(n_rules)
    return nm


def _labels(sets, motions, names: StateNames | None, detail: str) -> list[str]:
    cache: dict[tuple[frozenset[int], str], str] = {}  # few distinct states, many steps
    for key in zip(sets, motions, strict=True):
        if key not in cache:
            cache[key] = state_label(*key, names, detail)
    return [cache[key] for key in zip(sets, motions, strict=True)]


def _sets_and_motions(firing, commands, threshold, motion):
    sets = firing_sets(firing, threshold)
    c = np.asarray(commands, dtype=float)
    if c.ndim != 2 or c.shape != (len(sets), 2):
        raise ValueError(f"commands must have shape ({len(sets)}, 2), got {c.shape}")
    return sets, classify_motion(c, motion)


@dataclass(frozen=True)
class Visit:
    """A maximal run of steps start..end (inclusive) in one state."""

    state: str
    start: int
    end: int

    @property
    def length(self) -> int:
        return self.end - self.start + 1


@dataclass(frozen=True)
class StateStats:
    """One state: steps in it, share of all steps, visits and their mean/max length (steps).

    members: the (rule numbers, motion, steps) combinations that carry this label.
    """

    label: str
    steps: int
    share: float
    visits: int
    mean_dwell: float
    max_dwell: int
    first_step: int
    members: tuple[tuple[tuple[int, ...], str, int], ...] = ()


@dataclass(frozen=True)
class Transition:
    """count visits of source followed directly by a visit of target; probability =
    count / all transitions out of source."""

    source: str
    target: str
    count: int
    probability: float


@dataclass(frozen=True)
class StateModel:
    """States, visits and transitions of one run (see the module docstring).

    labels: (T,) per-step state label. states: by share, largest first. visits: in time
    order. transitions: by count, largest first. rules_used: 1-based numbers of the rules
    that fired above the threshold at some step; rule_share[k] = share of steps rule k+1
    fired.
    """

    labels: tuple[str, ...]
    states: tuple[StateStats, ...]
    visits: tuple[Visit, ...]
    transitions: tuple[Transition, ...]
    n_rules: int = 0
    rules_used: tuple[int, ...] = ()
    rule_share: tuple[float, ...] = ()
    threshold: float = 0.0
    detail: str = "full"
    motion: MotionThresholds = field(default_factory=MotionThresholds)

    @classmethod
    def from_trace(cls, firing: np.ndarray, commands: np.ndarray, names: NamesLike = None,
                   threshold: float = 0.0, motion: MotionThresholds | None = None,
                   detail: str = "full") -> StateModel:
        """Build the model from firing strengths (T, R) and commands (T, 2)."""
        firing = np.asarray(firing, dtype=float)
        sets, motions = _sets_and_motions(firing, commands, threshold, motion)
        labels = _labels(sets, motions, _checked_names(names, firing.shape[1]), detail)
        members = [(tuple(sorted(s)), m) for s, m in zip(sets, motions, strict=True)]
        on = firing > threshold
        used = tuple(int(k) + 1 for k in np.flatnonzero(on.any(axis=0)))
        share = tuple(float(x) for x in on.mean(axis=0)) if len(on) else (0.0,) * on.shape[1]
        return cls.from_labels(labels, members, n_rules=firing.shape[1], rules_used=used,
                               rule_share=share, threshold=threshold, detail=detail,
                               motion=motion or MotionThresholds())

    @classmethod
    def from_labels(cls, labels: Sequence[str],
                    members: Sequence[tuple[tuple[int, ...], str]] | None = None,
                    **extra) -> StateModel:
        """Build the model from any per-step labels (members: per-step (rules, motion))."""
        labels = tuple(labels)
        visits: list[Visit] = []
        for t, lab in enumerate(labels):
            if visits and visits[-1].state == lab:
                visits[-1] = Visit(lab, visits[-1].start, t)
            else:
                visits.append(Visit(lab, t, t))
        n = len(labels)
        per_state: dict[str, list[Visit]] = {}
        for v in visits:
            per_state.setdefault(v.state, []).append(v)
        combos: dict[str, Counter] = {lab: Counter() for lab in per_state}
        if members is not None:
            for lab, mem in zip(labels, members, strict=True):
                combos[lab][mem] += 1
        states = []
        for lab, vs in per_state.items():
            steps = sum(v.length for v in vs)
            mem = tuple((r, m, c) for (r, m), c in
                        sorted(combos[lab].items(), key=lambda kv: (-kv[1], kv[0])))
            states.append(StateStats(lab, steps, steps / n, len(vs), steps / len(vs),
                                     max(v.length for v in vs), vs[0].start, mem))
        states.sort(key=lambda s: (-s.steps, s.first_step))
        pairs = Counter((a.state, b.state) for a, b in zip(visits, visits[1:], strict=False))
        out_total = Counter()
        for (a, _), c in pairs.items():
            out_total[a] += c
        order = {s.label: k for k, s in enumerate(states)}
        transitions = sorted(
            (Transition(a, b, c, c / out_total[a]) for (a, b), c in pairs.items()),
            key=lambda tr: (-tr.count, order[tr.source], order[tr.target]))
        return cls(labels, tuple(states), tuple(visits), tuple(transitions), **extra)

    def state(self, label: str) -> StateStats:
        """The state with this label (KeyError if it never occurs)."""
        for s in self.states:
            if s.label == label:
                return s
        raise KeyError(label)

    def transition(self, source: str, target: str) -> Transition | None:
        """The transition source -> target, or None if it never happens."""
        return next((t for t in self.transitions
                     if t.source == source and t.target == target), None)

    @property
    def n_steps(self) -> int:
        return len(self.labels)

    def to_dict(self) -> dict:
        """Plain data (JSON-ready): settings, rules used, states, transitions, visits."""
        index = {s.label: k for k, s in enumerate(self.states)}
        return {
            "n_steps": self.n_steps,
            "threshold": self.threshold,
            "detail": self.detail,
            "motion_thresholds": asdict(self.motion),
            "n_rules": self.n_rules,
            "rules_used": list(self.rules_used),
            "rule_share": {str(k + 1): v for k, v in enumerate(self.rule_share)},
            "states": [
                {"label": s.label, "steps": s.steps, "share": s.share, "visits": s.visits,
                 "mean_dwell_steps": s.mean_dwell, "max_dwell_steps": s.max_dwell,
                 "first_step": s.first_step,
                 "members": [{"rules": list(r), "motion": m, "steps": c}
                             for r, m, c in s.members]}
                for s in self.states],
            "transitions": [asdict(t) for t in self.transitions],
            "visits": [[index[v.state], v.start, v.end] for v in self.visits],
        }

    def to_json(self, path: str | Path | None = None) -> str:
        """JSON text of `to_dict`; also written to path if given."""
        text = json.dumps(self.to_dict(), indent=1)
        if path is not None:
            write_text_atomic(path, text + "\n")
        return text

    def to_dot(self, path: str | Path | None = None, min_share: float = 0.0) -> str:
        """Graphviz DOT text of the state-transition graph (states with share >= min_share).

        Node width grows with time share, edge pen width with transition count; edge
        labels give count and probability.
        """
        shown = [s for s in self.states if s.share >= min_share]
        ids = {s.label: f"s{k}" for k, s in enumerate(shown)}
        colours = state_colours([s.label for s in self.states])
        lines = ["digraph states {", "  rankdir=LR;",
                 '  node [shape=ellipse, style=filled, fontname="Helvetica"];',
                 '  edge [fontname="Helvetica", fontsize=10];']
        for s in shown:
            text = f"{s.label}\\n{100 * s.share:.1f}% of steps, {s.visits} visits, " \
                   f"mean {s.mean_dwell:.1f} steps"
            lines.append(f'  {ids[s.label]} [label="{_dot_escape(text)}", '
                         f'fillcolor="{colours[s.label]}", width={0.8 + 3 * s.share:.2f}];')
        cmax = max((t.count for t in self.transitions), default=1)
        for t in self.transitions:
            if t.source in ids and t.target in ids:
                lines.append(f"  {ids[t.source]} -> {ids[t.target]} "
                             f'[label="{t.count} ({t.probability:.2f})", '
                             f"penwidth={0.5 + 4.5 * t.count / cmax:.2f}];")
        lines.append("}")
        text = "\n".join(lines) + "\n"
        if path is not None:
            write_text_atomic(path, text)
        return text


def _dot_escape(text: str) -> str:
    # keep the \n line breaks we put in ourselves; escape quotes from user names
    return text.replace('"', '\\"')


_PALETTE = ("#4e79a7", "#f28e2b", "#59a14f", "#e15759", "#76b7b2", "#edc948", "#b07aa1",
            "#ff9da7", "#9c755f", "#bab0ac", "#86bcb6", "#d4a6c8", "#8cd17d", "#f1ce63")


def state_colours(labels: Sequence[str]) -> dict[str, str]:
    """A colour (hex) per label, in the given order (pass model.states' labels so that the
    diagram and every figure of a run agree); cycles after 14 states."""
    return {lab: _PALETTE[k % len(_PALETTE)] for k, lab in enumerate(dict.fromkeys(labels))}
