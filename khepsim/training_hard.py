"""The harder training maze ``worlds/training_hard.json``, in the spirit of the paper's Fig. 11.

The corridor is laid out by a turtle: straight runs, circular arcs and sharp 90-degree
corners along a centreline, whose two walls are the centreline offset by half the width
(mitred at corners). Compared with ``worlds/training.json`` the route is longer, the
gates are fewer and farther apart, and besides the dead end the robot starts facing it
passes two dead-end side spurs, one on each side, so that a right-wall follower and a
left-wall follower must each turn around once on the way (the paper: "the robot can turn
right, left, and around"). Millimetres and degrees (counter-clockwise positive).

Public API:
    training_hard_dict() -> dict   the world in the world-file format (docs/worlds.md);
        ``python scripts/make_training_hard.py`` checks it and writes the shipped file
    ROUTE                          the turtle's route, step by step
    WIDTH_MM, SPUR_MM, ARC_STEP_DEG, START_XY, START_HEADING_DEG, GOAL_RADIUS_MM
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "ARC_STEP_DEG", "GOAL_RADIUS_MM", "ROUTE", "SPUR_MM", "START_HEADING_DEG", "START_XY",
    "WIDTH_MM", "training_hard_dict",
]

WIDTH_MM = 140.0  # corridor width, wall to wall: the paper's corridors are about the robot's 2.5 x
SPUR_MM = 330.0  # depth of a dead-end side spur, from the main corridor's wall
ARC_STEP_DEG = 7.5  # arcs become polylines of pieces this many degrees long

# The route: ("S", mm) straight, ("A", radius mm, degrees; > 0 left) arc, ("C", degrees)
# sharp corner, ("SPUR", "left"|"right") a dead-end spur opening off a straight piece,
# ("GATE",) a gate across the corridor here. Drawn and checked by hand to keep 130+ mm
# between neighbouring corridors.
ROUTE: list[tuple] = [
    ("S", 450), ("GATE",), ("S", 450),  # east from the start dead end
    ("A", 200, 90),  # left curve, heading north
    ("S", 130), ("SPUR", "right"), ("S", 230), ("GATE",), ("S", 300),
    ("C", -90),  # sharp right, heading east
    ("S", 600),
    ("A", 200, -90),  # right curve, heading south
    ("S", 150), ("GATE",), ("S", 150),
    ("C", 90),  # sharp left, heading east
    ("S", 300),
    ("C", 90),  # sharp left, heading north
    ("S", 660), ("SPUR", "left"), ("S", 100), ("GATE",), ("S", 100),
    ("A", 200, 90),  # left curve, heading west
    ("S", 350), ("GATE",), ("S", 350),
    ("A", 200, -90),  # right curve, heading north
    ("S", 100),
    ("C", 90),  # sharp left, heading west
    ("S", 400), ("GATE",), ("S", 400),
    ("A", 200, 90),  # left curve, heading south
    ("S", 600), ("GATE",), ("S", 600),
]
START_XY = (0.0, 0.0)  # centre of the start dead end's wall
START_HEADING_DEG = 0.0  # the route leaves the start dead end heading +x
GOAL_RADIUS_MM = 60.0


def _turtle(route: list[tuple]) -> tuple[list, list, list]:
    """Centreline points (with heading, deg), gates and spurs along ``route``.

    Returns ``(points, gates, spurs)``: points ``(x, y, heading_deg, kind)`` where kind is
    "line" or "corner"; gates ``(x, y, heading_deg)``; spurs ``(index into points, side)``.
    """
    x, y = START_XY
    h = START_HEADING_DEG
    pts: list = [(x, y, h, "line")]
    gates: list = []
    spurs: list = []
    for step in route:
        kind = step[0]
        if kind == "S":
            x += step[1] * math.cos(math.radians(h))
            y += step[1] * math.sin(math.radians(h))
            pts.append((x, y, h, "line"))
        elif kind == "A":
            r, ang = step[1], step[2]
            n = max(1, round(abs(ang) / ARC_STEP_DEG))
            # centre of the arc: r to the left (ang > 0) or right of the heading
            side = 1.0 if ang > 0 else -1.0
            cx = x - side * r * math.sin(math.radians(h))
            cy = y + side * r * math.cos(math.radians(h))
            for i in range(1, n + 1):
                hh = h + ang * i / n
                x = cx + side * r * math.sin(math.radians(hh))
                y = cy - side * r * math.cos(math.radians(hh))
                pts.append((x, y, hh, "line"))
            h += ang
        elif kind == "C":
            h += step[1]
            pts[-1] = (x, y, h, "corner")
        elif kind == "SPUR":
            # the spur's mouth is WIDTH_MM long and centred half a width ahead
            spurs.append((len(pts) - 1, step[1]))
            x += WIDTH_MM * math.cos(math.radians(h))
            y += WIDTH_MM * math.sin(math.radians(h))
            pts.append((x, y, h, "line"))
        elif kind == "GATE":
            gates.append((x, y, h))
        else:
            raise ValueError(f"unknown route step {step!r}")
    return pts, gates, spurs


def _offset(pts: list, d: float) -> list[np.ndarray]:
    """The centreline offset by ``d`` mm to its left (negative: right), mitred at joints."""
    out = []
    xy = np.array([(p[0], p[1]) for p in pts])
    for i in range(len(xy)):
        dirs = []
        if i > 0:
            dirs.append(xy[i] - xy[i - 1])
        if i < len(xy) - 1:
            dirs.append(xy[i + 1] - xy[i])
        normals = [np.array([-v[1], v[0]]) / np.linalg.norm(v) for v in dirs]
        if len(normals) == 1:
            out.append(xy[i] + d * normals[0])
            continue
        n = normals[0] + normals[1]
        n /= np.linalg.norm(n)
        # mitre: the offset lines meet d / cos(half the turn) from the joint
        out.append(xy[i] + d * n / float(np.dot(n, normals[0])))
    return out


def _spur_wall(mouth_a: np.ndarray, mouth_b: np.ndarray, outward: np.ndarray) -> list:
    """Wall points of a dead-end spur from ``mouth_a`` to ``mouth_b`` going ``outward``."""
    return [mouth_a, mouth_a + SPUR_MM * outward, mouth_b + SPUR_MM * outward, mouth_b]


def training_hard_dict() -> dict:
    """``worlds/training_hard.json`` as a dict in the world-file format (docs/worlds.md)."""
    pts, gates, spurs = _turtle(ROUTE)
    half = WIDTH_MM / 2
    walls_lr = {}
    for side, d in (("left", half), ("right", -half)):
        line = _offset(pts, d)
        # open each spur on its side: the wall goes out round the spur and back
        wall: list = []
        cuts = {i: s for i, s in spurs if s == side}
        for i, p in enumerate(line):
            wall.append(p)
            if i in cuts:
                a, b = line[i], line[i + 1]
                v = (b - a) / np.linalg.norm(b - a)
                normal = np.array([-v[1], v[0]]) * (1.0 if side == "left" else -1.0)
                wall.extend(_spur_wall(a, b, normal)[1:-1])
        walls_lr[side] = wall
    # the start dead end closes the first point's end, the goal end stays closed too
    first_l, first_r = walls_lr["left"][0], walls_lr["right"][0]
    last_l, last_r = walls_lr["left"][-1], walls_lr["right"][-1]
    walls = [
        {"polyline": [_r(p) for p in walls_lr["left"]]},
        {"polyline": [_r(p) for p in walls_lr["right"]]},
        {"segment": [_r(first_l), _r(first_r)]},
        {"segment": [_r(last_l), _r(last_r)]},
    ]
    checkpoints = []
    for gx, gy, gh in gates:
        n = np.array([-math.sin(math.radians(gh)), math.cos(math.radians(gh))])
        c = np.array([gx, gy])
        checkpoints.append({"from": _r(c + half * n), "to": _r(c - half * n)})
    end = pts[-1]
    back = np.array([math.cos(math.radians(end[2])), math.sin(math.radians(end[2]))])
    goal = np.array(end[:2]) - 100.0 * back
    start = np.array(START_XY) + 100.0 * np.array(
        [math.cos(math.radians(START_HEADING_DEG)), math.sin(math.radians(START_HEADING_DEG))])
    length = sum(step[1] for step in ROUTE if step[0] == "S") + WIDTH_MM * len(spurs) + sum(
        abs(math.radians(step[2])) * step[1] for step in ROUTE if step[0] == "A")
    return {
        "name": "training_hard",
        "description": (
            f"A harder training maze of the kind of the paper's Fig. 11 "
            f"(scripts/make_training_hard.py): one winding corridor {WIDTH_MM:.0f} mm wide, "
            f"straight and curved parts, turns both ways, about {length / 10:.0f} cm along "
            f"its centreline, {len(gates)} gates 0.75-1.4 m apart along it. The start faces "
            "the dead end 100 mm ahead (turn around first); two dead-end side spurs, one "
            "on the right and one on the left, make a wall follower of either hand turn "
            "around once more. The goal is at the far end."),
        "walls": walls,
        "start": {"x": _n(start[0]), "y": _n(start[1]), "heading_deg": START_HEADING_DEG + 180},
        "checkpoints": checkpoints,
        "goal": {"x": _n(goal[0]), "y": _n(goal[1]), "radius": GOAL_RADIUS_MM},
    }


def _n(v: float) -> float:
    return round(float(v), 1) + 0.0  # + 0.0: no "-0.0" in the file


def _r(p) -> list:
    return [_n(p[0]), _n(p[1])]
