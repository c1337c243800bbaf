"""Find the paper's segments (section VI A-C) in a run: corridor passing, turning around,
cornering.

Inputs are per-step poses (T, 3) (x mm, y mm, heading deg, CCW positive) and IR readings
(T, 8) in [0, 1023], as in ``khepsim.Trace``; sensors 0 left (+90 deg), 1 front-left,
2 and 3 front, 4 front-right, 5 right (-90 deg). One step is 100 ms.

* Corridor passing: walls on both sides. A side counts as walled while the moving mean
  of its sensor (over ``side_window`` steps) is at least ``side_min``; a mean rather than
  the instantaneous reading because a robot weaving between two walls 130 mm apart sees
  one of them at a time, and because the noise floor (about 4 in open space) stays
  below it. Runs separated by at most ``corridor_gap_steps`` are joined; segments are
  runs of at least ``corridor_min_steps`` steps in which the robot's centre travels at
  least ``corridor_min_mm`` (standing between two walls is not passing a corridor).
* Turns: the heading is unwrapped and smoothed over ``smooth_steps``; steps turning
  faster than ``turn_rate_min`` deg/step in one direction form runs, and runs of the
  same direction are merged across short pauses or small opposite wiggles (the weaving
  of a corridor). A turn of at least ``around_min_deg`` within ``around_max_steps`` with
  a wall in front near its start is *turning around*; a turn of ``corner_min_deg`` to
  ``corner_max_deg`` within ``corner_max_steps`` with a wall on the outside (right side
  for a left turn) is *cornering*.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KINDS = ("corridor", "turn around", "corner")


@dataclass(frozen=True)
class SegmentSettings:
    """Thresholds of the segment finder. Readings in sensor units [0, 1023], times in
    control steps (100 ms), angles in degrees."""

    left_sensors: tuple[int, ...] = (0,)
    right_sensors: tuple[int, ...] = (5,)
    front_sensors: tuple[int, ...] = (2, 3)
    side_min: float = 12.0
    side_window: int = 15
    corridor_min_steps: int = 40
    corridor_gap_steps: int = 10
    corridor_min_mm: float = 100.0
    smooth_steps: int = 9
    turn_rate_min: float = 0.5
    merge_gap_steps: int = 12
    absorb_deg: float = 20.0
    around_min_deg: float = 150.0
    around_max_steps: int = 200
    front_min: float = 150.0
    front_margin_steps: int = 15
    corner_min_deg: float = 60.0
    corner_max_deg: float = 120.0
    corner_max_steps: int = 200
    outside_min: float = 100.0


@dataclass(frozen=True)
class BehaviourSegment:
    """One segment: kind (one of KINDS), steps start..end (inclusive), and for turns the
    net heading change turn_deg (CCW positive: > 0 is a left turn)."""

    kind: str
    start: int
    end: int
    turn_deg: float = 0.0

    @property
    def length(self) -> int:
        return self.end - self.start + 1

    def describe(self) -> str:
        """'corner, steps 812-901 (90 steps), left 87 deg'."""
        text = f"{self.kind}, steps {self.start}-{self.end} ({self.length} steps)"
        if self.kind != "corridor":
            side = "left" if self.turn_deg > 0 else "right"
            text += f", {side} {abs(self.turn_deg):.0f} deg"
        return text


@dataclass(frozen=True)
class Turn:
    """A merged turn: steps start..end, net heading change delta_deg (CCW positive)."""

    start: int
    end: int
    delta_deg: float


def moving_mean(x: np.ndarray, window: int) -> np.ndarray:
    """Centred moving mean along axis 0, edges padded with the end values; shape kept."""
    x = np.asarray(x, dtype=float)
    if window <= 1 or len(x) == 0:
        return x.copy()
    half = window // 2
    pad = [(half, window - 1 - half)] + [(0, 0)] * (x.ndim - 1)
    c = np.cumsum(np.pad(x, pad, mode="edge"), axis=0)
    c = np.concatenate([np.zeros((1, *x.shape[1:])), c])
    return (c[window:] - c[:-window]) / window


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) inclusive of every run of True."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.flatnonzero(np.diff(m.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(d[::2], d[1::2], strict=True)]


def heading_deg(pose: np.ndarray) -> np.ndarray:
    """Unwrapped heading (T,) in degrees from poses (T, 3)."""
    return np.degrees(np.unwrap(np.radians(np.asarray(pose, dtype=float)[:, 2])))


def find_corridors(readings: np.ndarray, settings: SegmentSettings | None = None,
                   pose: np.ndarray | None = None) -> list[BehaviourSegment]:
    """Corridor-passing segments: both sides walled for corridor_min_steps or more (and,
    given poses (T, 3), a path of at least corridor_min_mm)."""
    s = settings or SegmentSettings()
    r = np.asarray(readings, dtype=float)
    left = moving_mean(r[:, list(s.left_sensors)].max(axis=1), s.side_window)
    right = moving_mean(r[:, list(s.right_sensors)].max(axis=1), s.side_window)
    runs: list[tuple[int, int]] = []
    for a, b in _runs((left >= s.side_min) & (right >= s.side_min)):
        if runs and a - runs[-1][1] - 1 <= s.corridor_gap_steps:
            runs[-1] = (runs[-1][0], b)
        else:
            runs.append((a, b))
    if pose is not None:
        step = np.hypot(*np.diff(np.asarray(pose, dtype=float)[:, :2], axis=0).T)
        path = np.concatenate([[0.0], np.cumsum(step)])
        runs = [(a, b) for a, b in runs if path[b] - path[a] >= s.corridor_min_mm]
    return [BehaviourSegment("corridor", a, b) for a, b in runs
            if b - a + 1 >= s.corridor_min_steps]


def find_turns(pose: np.ndarray, settings: SegmentSettings | None = None) -> list[Turn]:
    """Every merged turn of the run (any angle), in time order."""
    s = settings or SegmentSettings()
    h = heading_deg(pose)
    if len(h) < 2:
        return []
    hs = moving_mean(h, s.smooth_steps)
    rate = np.gradient(hs)
    runs = [(1, a, b) for a, b in _runs(rate >= s.turn_rate_min)]
    runs += [(-1, a, b) for a, b in _runs(rate <= -s.turn_rate_min)]
    runs.sort(key=lambda r: r[1])
    turns: list[Turn] = []
    i = 0
    while i < len(runs):
        sign, a, b = runs[i]
        j = i + 1
        while j < len(runs):
            # the next run of the same direction, skipping at most one opposite run
            k = j if runs[j][0] == sign else j + 1
            if k >= len(runs) or runs[k][0] != sign:
                break
            nxt = runs[k]
            # merge across a short pause or a small wiggle the other way
            if nxt[1] - b - 1 > s.merge_gap_steps or sign * (hs[nxt[1]] - hs[b]) < -s.absorb_deg:
                break
            b, j = nxt[2], k + 1
        half = s.smooth_steps // 2
        a0, b0 = max(a - half, 0), min(b + half, len(h) - 1)
        turns.append(Turn(a0, b0, float(h[b0] - h[a0])))
        i = j
    return turns


def _seen(r: np.ndarray, sensors: tuple[int, ...], a: int, b: int, level: float) -> bool:
    a, b = max(a, 0), min(b, len(r) - 1)
    return bool(b >= a and r[a:b + 1, list(sensors)].max() >= level)


def classify_turns(turns: list[Turn], readings: np.ndarray,
                   settings: SegmentSettings | None = None) -> list[BehaviourSegment]:
    """Turning-around and cornering segments among turns (see the module docstring)."""
    s = settings or SegmentSettings()
    r = np.asarray(readings, dtype=float)
    out = []
    for t in turns:
        angle, steps = abs(t.delta_deg), t.end - t.start + 1
        if angle >= s.around_min_deg and steps <= s.around_max_steps:
            m = s.front_margin_steps
            if _seen(r, s.front_sensors, t.start - m, t.start + m, s.front_min):
                out.append(BehaviourSegment("turn around", t.start, t.end, t.delta_deg))
        elif s.corner_min_deg <= angle <= s.corner_max_deg and steps <= s.corner_max_steps:
            outside = s.right_sensors if t.delta_deg > 0 else s.left_sensors
            if _seen(r, outside, t.start, t.end, s.outside_min):
                out.append(BehaviourSegment("corner", t.start, t.end, t.delta_deg))
    return out


def find_segments(trace, settings: SegmentSettings | None = None) -> list[BehaviourSegment]:
    """All segments of a run, sorted by start step.

    trace: anything with ``pose`` (T, 3) and ``readings`` (T, 8) (a khepsim.Trace).
    Segments of different kinds may overlap (a corner inside a corridor).
    """
    s = settings or SegmentSettings()
    pose, readings = np.asarray(trace.pose), np.asarray(trace.readings)
    if pose.ndim != 2 or pose.shape[1] != 3 or readings.shape != (len(pose), 8):
        raise ValueError(f"need pose (T, 3) and readings (T, 8), got {pose.shape} and "
                         f"{readings.shape}")
    found = find_corridors(readings, s, pose) + classify_turns(find_turns(pose, s), readings, s)
    return sorted(found, key=lambda e: (e.start, KINDS.index(e.kind)))
