"""Checking world data: the JSON Schema, then what a schema cannot say.

`check_data` turns parsed JSON into a list of `WorldProblem` (each naming the file, the JSON
path of the field and what was expected) plus the world's parts: walls flattened into
segments, start, gates and goal. Zero-length walls, non-finite or absurd numbers, worlds
beyond the size limits (`MAX_COORD_MM`, `MAX_SPAN_MM`, `MAX_SEGMENTS`), a start pose
touching a wall, and a goal or gate outside the walls are caught here.
`khepsim.worldfile` reads and writes the files.

The start check is made for a robot of a given radius: by default the Khepera's
(`khepsim.robot.KHEPERA_RADIUS_MM`); callers that know the robot pass its ``radius_mm``,
so a world that is fine for a 55 mm Khepera is not passed for a larger body.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from khepsim.robot import KHEPERA_RADIUS_MM
from khepsim.world import Goal, Pose
from khepsim.worldschema import (  # noqa: F401 (SCHEMA_PATH, WorldProblem: re-exported)
    SCHEMA_PATH,
    WorldProblem,
    schema_problems,
    value_problems,
)

START_CLEARANCE_MM = 1.0  # beyond the body: a start pose that touches a wall is a bad start
_ZERO_MM = 1e-6
# Limits on a world's size (docs/worlds.md, "Validation"). Valid but absurd worlds are
# rejected here rather than made slow everywhere else: the IR sensors' wall grid has one
# 25 mm cell per wall listing (memory grows with area x walls), the viewer draws a grid
# over the whole extent, and Box2D computes in float32 centimetres.
MAX_COORD_MM = 100_000.0  # every point within 100 m of the origin (float32 keeps ~0.01 mm)
MAX_SPAN_MM = 20_000.0  # all walls within a 20 m x 20 m box (a Khepera arena is 1-3 m)
MAX_SEGMENTS = 5_000  # wall segments after flattening (the 16 x 16 micromouse maze has 584)
MAX_GATES = 5_000  # checkpoint gates (the shipped worlds have at most 15)
# World files are refused above this size before they are parsed. The largest legitimate
# one: MAX_SEGMENTS segment walls written with indent 4 and 17-digit coordinates is 1.5 MB
# (dumps_world writes it in 0.54 MB; the 584-wall contest maze is 14 kB).
MAX_WORLD_BYTES = 2 * 2**20
_TOO_MANY_WALLS = (f"at most {MAX_SEGMENTS} wall segments (a box is 4, a polyline one per "
                   f"piece)")


def _pt(v: Any) -> tuple[float, float]:
    return float(v[0]), float(v[1])


def _flatten_wall(i: int, w: dict, file: str) -> tuple[list, list[WorldProblem]]:
    """Segments of one schema-valid wall entry, and its geometric problems."""
    segs: list[tuple[tuple[float, float], tuple[float, float]]] = []
    probs: list[WorldProblem] = []
    if "segment" in w:
        a, b = _pt(w["segment"][0]), _pt(w["segment"][1])
        if math.dist(a, b) < _ZERO_MM:
            probs.append(WorldProblem(file, f"$.walls[{i}].segment", "two distinct points",
                                      "a zero-length segment"))
        segs.append((a, b))
    elif "polyline" in w:
        pts = [_pt(p) for p in w["polyline"]]
        closed = bool(w.get("closed", False))
        for j in range(1, len(pts)):
            if math.dist(pts[j - 1], pts[j]) < _ZERO_MM:
                probs.append(WorldProblem(file, f"$.walls[{i}].polyline[{j}]",
                                          "a point distinct from the previous one",
                                          f"a repeat of {list(pts[j])}"))
            segs.append((pts[j - 1], pts[j]))
        if closed:
            if len(pts) < 3:
                probs.append(WorldProblem(file, f"$.walls[{i}].polyline",
                                          "at least 3 points for a closed polyline",
                                          f"{len(pts)} points"))
            elif math.dist(pts[-1], pts[0]) < _ZERO_MM:
                probs.append(WorldProblem(file, f"$.walls[{i}].closed", "the last point to "
                                          "differ from the first (closing adds the last "
                                          "segment)", "the first point repeated at the end"))
            else:
                segs.append((pts[-1], pts[0]))
    else:
        box = w["box"]
        cx, cy = _pt(box["center"])
        hw, hh = float(box["size"][0]) / 2.0, float(box["size"][1]) / 2.0
        a = math.radians(float(box.get("angle_deg", 0.0)))
        c, s = math.cos(a), math.sin(a)
        corners = [(cx + c * dx - s * dy, cy + s * dx + c * dy)
                   for dx, dy in ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh))]
        segs.extend((corners[k], corners[(k + 1) % 4]) for k in range(4))
    return segs, probs


def _seg_dist(p: np.ndarray, walls: np.ndarray) -> np.ndarray:
    """Distance in mm from point p to each segment of walls (W, 2, 2)."""
    a, b = walls[:, 0], walls[:, 1]
    ab = b - a
    den = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / den, 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * ab - p, axis=1)


def _clean(paths: set[str], prefix: str) -> bool:
    """True if no problem lies at, above or below the JSON path prefix."""
    for q in paths:
        if q == prefix or q.startswith(prefix + ".") or q.startswith(prefix + "["):
            return False
        if prefix.startswith(q + ".") or prefix.startswith(q + "[") or q == "$":
            return False
    return True


_LAST_STEP = re.compile(r"(\.[^.\[]*|\[[^\]]*\])$")


def _position(path: str, order: dict[str, int]) -> int:
    """Document position of a JSON path, or of its nearest existing parent (missing fields)."""
    while path not in order and path != "$":
        shorter = _LAST_STEP.sub("", path)
        if shorter == path:
            break
        path = shorter
    return order.get(path, 0)


def _start_problem(start: Pose, warr: np.ndarray, ids: list[int], file: str,
                   radius_mm: float) -> WorldProblem | None:
    d = _seg_dist(np.array([start.x_mm, start.y_mm]), warr)
    k = int(np.argmin(d))
    need = radius_mm + START_CLEARANCE_MM
    if d[k] >= need:
        return None
    return WorldProblem(file, "$.start", f"the robot centre at least {need:g} mm from every "
                        f"wall (body radius {radius_mm:g} mm + {START_CLEARANCE_MM:g} mm)",
                        f"{d[k]:.1f} mm from $.walls[{ids[k]}]")


_FAR = f"a point within {MAX_COORD_MM:g} mm of the origin in x and y"


def _size_problem(warr: np.ndarray, ids: list[int], file: str) -> WorldProblem | None:
    """The first size limit the walls (W, 2, 2; segment i from entry ids[i]) exceed:
    segment count, distance from the origin, extent. One problem for all walls: only a
    point too far out has one entry to blame."""
    if len(warr) > MAX_SEGMENTS:
        return WorldProblem(file, "$.walls", _TOO_MANY_WALLS, f"{len(warr)} segments")
    if not len(warr):
        return None
    pts = warr.reshape(-1, 2)
    reach = float(np.abs(pts).max())
    if reach > MAX_COORD_MM:
        k = int(np.argmax(np.abs(pts).max(axis=1)))
        x, y = pts[k]
        return WorldProblem(file, f"$.walls[{ids[k // 2]}]", f"walls with every point "
                            f"within {MAX_COORD_MM:g} mm of the origin in x and y",
                            f"a point at ({x:g}, {y:g})")
    span = pts.max(axis=0) - pts.min(axis=0)
    if float(span.max()) > MAX_SPAN_MM:
        return WorldProblem(file, "$.walls", f"walls spanning at most {MAX_SPAN_MM:g} mm in x "
                            f"and in y", f"{span[0]:g} x {span[1]:g} mm")
    return None


def _segments_in(wall: Any) -> int:
    """The segments a wall entry flattens into (1 for anything malformed: the schema
    check words that)."""
    if not isinstance(wall, dict):
        return 1
    if isinstance(wall.get("polyline"), list):
        return max(len(wall["polyline"]) - 1, 1) + (wall.get("closed") is True)
    return 4 if "box" in wall else 1


def _count_problem(data: Any, file: str) -> WorldProblem | None:
    """Too many walls or gates, counted before any other check.

    The other checks cost about a millisecond per wall (the schema's most), so a file of
    100 000 walls took over a minute to be refused; counting takes microseconds.
    """
    if not isinstance(data, dict):
        return None
    walls, gates = data.get("walls"), data.get("checkpoints")
    if isinstance(walls, list) and len(walls) > MAX_SEGMENTS:  # each is one at least
        return WorldProblem(file, "$.walls", _TOO_MANY_WALLS, f"{len(walls)} wall entries")
    n = sum(map(_segments_in, walls)) if isinstance(walls, list) else 0
    if n > MAX_SEGMENTS:
        return WorldProblem(file, "$.walls", _TOO_MANY_WALLS, f"{n} segments")
    if isinstance(gates, list) and len(gates) > MAX_GATES:
        return WorldProblem(file, "$.checkpoints", f"at most {MAX_GATES} checkpoint gates",
                            f"{len(gates)} gates")
    return None


def _check(data: Any, file: str, radius_mm: float) -> tuple[list[WorldProblem], dict]:
    """All problems of parsed JSON data, and the World's parts that could be built.

    Geometric checks look only at parts that passed the schema, so one mistake is
    reported once, not again as a consequence.
    """
    too_many = _count_problem(data, file)
    if too_many:  # the one problem worth the time: nothing else is checked
        return [too_many], {}
    order: dict[str, int] = {}
    probs = value_problems(data, file, order)
    bad = {p.json_path for p in probs}
    probs += [p for p in schema_problems(data, file) if p.json_path not in bad]
    bad = {p.json_path for p in probs}
    if not isinstance(data, dict):
        return probs, {}
    wall_list = data.get("walls")
    walls, ids, all_walls_ok = [], [], isinstance(wall_list, list)
    for i, w in enumerate(wall_list if all_walls_ok else []):
        if not _clean(bad, f"$.walls[{i}]"):
            all_walls_ok = False
            continue
        segs, wp = _flatten_wall(i, w, file)
        probs += wp
        walls += segs
        ids += [i] * len(segs)
    warr = np.asarray(walls, dtype=float).reshape(-1, 2, 2)
    points: list[tuple[str, tuple[float, float]]] = []  # for the bounding-box check
    start = goal = None
    if all_walls_ok:
        size_problem = _size_problem(warr, ids, file)
        if size_problem:
            probs.append(size_problem)
            all_walls_ok = False  # no bounding-box check against an absurd box
    if _clean(bad, "$.start"):
        s = data["start"]
        start = Pose(float(s["x"]), float(s["y"]), float(s["heading_deg"]))
        points.append(("$.start", (start.x_mm, start.y_mm)))
        problem = _start_problem(start, warr, ids, file, radius_mm) if len(warr) else None
        if problem:
            probs.append(problem)
    cps = data.get("checkpoints", [])
    gates = []
    for j, g in enumerate(cps if isinstance(cps, list) else []):
        if not _clean(bad, f"$.checkpoints[{j}]"):
            continue
        a, b = _pt(g["from"]), _pt(g["to"])
        if math.dist(a, b) < _ZERO_MM:
            probs.append(WorldProblem(file, f"$.checkpoints[{j}]", "two distinct points",
                                      "a zero-length gate"))
        gates.append((a, b))
        points += [(f"$.checkpoints[{j}].from", a), (f"$.checkpoints[{j}].to", b)]
    if _clean(bad, "$.goal"):
        g = data["goal"]
        goal = Goal(float(g["x"]), float(g["y"]), float(g["radius"]))
        points.append(("$.goal", (goal.x_mm, goal.y_mm)))
        if goal.radius_mm > MAX_SPAN_MM:
            probs.append(WorldProblem(file, "$.goal.radius", f"a radius of at most "
                                      f"{MAX_SPAN_MM:g} mm", f"{goal.radius_mm:g}"))
    far = [(jp, xy) for jp, xy in points if max(abs(xy[0]), abs(xy[1])) > MAX_COORD_MM]
    probs += [WorldProblem(file, jp, _FAR, f"({x:g}, {y:g})") for jp, (x, y) in far]
    if len(warr) and all_walls_ok:  # with a wall missing the box would be wrong
        x0, y0 = warr[..., 0].min(), warr[..., 1].min()
        x1, y1 = warr[..., 0].max(), warr[..., 1].max()
        box = f"a point inside the walls' bounding box x {x0:g}..{x1:g}, y {y0:g}..{y1:g} mm"
        tol = 1e-6
        for jp, (x, y) in points:
            if (jp, (x, y)) in far:
                continue  # reported once, as too far out
            if not (x0 - tol <= x <= x1 + tol and y0 - tol <= y <= y1 + tol):
                probs.append(WorldProblem(file, jp, box, f"({x:g}, {y:g})"))
    probs.sort(key=lambda p: _position(p.json_path, order))
    return probs, {"walls": warr, "ids": np.asarray(ids, dtype=int), "start": start,
                   "gates": np.asarray(gates, dtype=float).reshape(-1, 2, 2), "goal": goal}



def check_data(data: Any, file: str, radius_mm: float = KHEPERA_RADIUS_MM
               ) -> tuple[list[WorldProblem], dict]:
    """Every problem of parsed world data (``file`` names it in messages), and its parts.

    ``radius_mm``: the body radius of the robot the start pose must leave room for
    (default: the Khepera's, `khepsim.robot.KHEPERA_RADIUS_MM`).
    """
    radius = float(radius_mm)
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius_mm must be a positive finite number, got {radius_mm!r}")
    try:
        probs, parts = _check(data, file, radius)
    except RecursionError:
        probs, parts = [WorldProblem(file, "$", "JSON nested less deeply", "too deep")], {}
    return probs, parts
