"""Read, check and write world files (JSON, millimetres and degrees).

The format is published as a JSON Schema in ``khepsim/schema/world.schema.json`` and
explained in ``docs/worlds.md``. Loading checks the schema and then what a schema cannot
say (zero-length walls, non-finite numbers, a start pose touching a wall, a goal or gate
outside the walls). Every problem names the file, the JSON path of the field and what was
expected, for example::

    worlds/bad.json: $.walls[2].segment: expected two distinct points, got a zero-length segment
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

import worlds as shipped_worlds
from khepsim.atomic import write_text_atomic
from khepsim.robot import KHEPERA_RADIUS_MM, Khepera
from khepsim.textfile import TextFileError, read_text
from khepsim.world import World
from khepsim.worldcheck import (  # noqa: F401 (re-exported: the file API names them)
    MAX_WORLD_BYTES,
    SCHEMA_PATH,
    START_CLEARANCE_MM,
    WorldProblem,
    check_data,
)


def _radius(robot: Khepera | None) -> float:
    """The body radius the start pose is checked for: the robot's, else the Khepera's."""
    return KHEPERA_RADIUS_MM if robot is None else robot.radius_mm


class WorldError(ValueError):
    """A world file (or dict) is not a valid world.

    Attributes:
        path: the file, or None for a dict without a source.
        json_path: JSON path of the first bad field, like ``$.walls[3].segment[1]``.
        expected: what that field should have been.
        got: what it was.
        problems: every problem found (the first is the one in the message).
    """

    def __init__(self, problem: WorldProblem, problems: list[WorldProblem] | None = None,
                 path: Path | None = None) -> None:
        super().__init__(str(problem))
        self.problem = problem
        self.problems = list(problems) if problems else [problem]
        self.path = path
        self.json_path = problem.json_path
        self.expected = problem.expected
        self.got = problem.got
        self.line = problem.line
        self.column = problem.column

    def __reduce__(self):  # picklable across worker processes
        return (self.__class__, (self.problem, self.problems, self.path))



class _Obj(dict):
    """A parsed JSON object that remembers keys given more than once."""

    dups: list[str]


def _pairs_hook(pairs: list[tuple[str, Any]]) -> _Obj:
    obj = _Obj()
    obj.dups = []
    for k, v in pairs:
        if k in obj:
            obj.dups.append(k)
        obj[k] = v
    return obj



def _world(data: Any, parts: dict, source: Path | None) -> World:
    name = data.get("name") if isinstance(data, dict) else None
    desc = data.get("description") if isinstance(data, dict) else None
    return World(name=name if isinstance(name, str) else "?", walls=parts["walls"],
                 start=parts["start"], gates=parts["gates"], goal=parts["goal"],
                 wall_ids=parts["ids"], source=source,
                 description=desc if isinstance(desc, str) else "")


def _read(path: str | os.PathLike) -> tuple[str, Any, list[WorldProblem]]:
    """Parse a file; returns (file label, data, problems).

    Only a regular file of at most MAX_WORLD_BYTES is read (`khepsim.textfile`): a
    device such as /dev/zero or a FIFO would never end, a huge file takes minutes.
    """
    file = os.fspath(path)
    try:
        text = read_text(path, what="a world file", max_bytes=MAX_WORLD_BYTES)
    except TextFileError as exc:
        return file, None, [WorldProblem(file, "$", exc.expected, exc.got, exc.line,
                                         exc.column)]
    try:
        return file, json.loads(text, object_pairs_hook=_pairs_hook), []
    except json.JSONDecodeError as exc:
        return file, None, [WorldProblem(file, "$", "valid JSON", exc.msg, exc.lineno,
                                         exc.colno)]
    except (ValueError, RecursionError) as exc:  # e.g. an integer too long to convert
        return file, None, [WorldProblem(file, "$", "valid JSON", str(exc) or "too deep")]


# ---------------------------------------------------------------- public API
def inspect_world_file(path: str | os.PathLike, *, robot: Khepera | None = None
                       ) -> tuple[World | None, list[WorldProblem]]:
    """Every problem of a world file, and as much of the world as could be built (for a
    viewer): the World is None unless at least one wall, the start and the goal are usable.
    Never raises for bad input. ``robot``: as for :func:`load_world`."""
    file, data, probs = _read(path)
    if probs:
        return None, probs
    probs, parts = check_data(data, file, _radius(robot))
    if not parts or not len(parts["walls"]) or parts["start"] is None or parts["goal"] is None:
        return None, probs
    return _world(data, parts, Path(path)), probs


def check_world_file(path: str | os.PathLike, *, robot: Khepera | None = None
                     ) -> list[WorldProblem]:
    """Every problem of a world file (an empty list if it is valid); never raises for bad input."""
    return inspect_world_file(path, robot=robot)[1]


def load_world(path: str | os.PathLike, *, robot: Khepera | None = None) -> World:
    """Read and check a world file (millimetres, degrees).

    ``path`` may also name a shipped world ("training"); "worlds/training.json" finds
    the shipped file from any working folder when there is no such file there.
    ``robot``: the robot the world is for; its start pose must leave room for that
    robot's body (``radius_mm`` + START_CLEARANCE_MM from every wall). Default: a
    `Khepera` (radius `khepsim.robot.KHEPERA_RADIUS_MM`).

    Raises:
        WorldError: naming the file, the JSON path of the first bad field and what was
            expected; ``problems`` holds every problem found.
    """
    try:
        path = shipped_worlds.resolve(path)
    except (OSError, ValueError):
        pass  # e.g. a name too long for the OS, or with a NUL: _read reports it for the file
    file, data, probs = _read(path)
    src = Path(path)
    if not probs:
        probs, parts = check_data(data, file, _radius(robot))
    if probs:
        raise WorldError(probs[0], probs, src)
    return _world(data, parts, src.resolve())


def world_from_dict(data: Any, source: str | os.PathLike | None = None, *,
                    robot: Khepera | None = None) -> World:
    """Check parsed world data (as from ``json.load``) and build the World.

    ``robot``: as for :func:`load_world`.

    Raises:
        WorldError: as :func:`load_world`; the file is shown as ``source`` or ``<dict>``.
    """
    file = os.fspath(source) if source is not None else "<dict>"
    probs, parts = check_data(data, file, _radius(robot))
    src = Path(source) if source is not None else None
    if probs:
        raise WorldError(probs[0], probs, src)
    return _world(data, parts, src)


def _num(v: float) -> float | int:
    f = float(v)
    return int(f) if f.is_integer() and abs(f) < 2**53 else f


def _p(p: np.ndarray) -> list:
    return [_num(p[0]), _num(p[1])]


def world_to_dict(world: World) -> dict:
    """The world as file data. Segments sharing a wall id and joined end to start become
    one polyline (closed when it returns to its start), so files round-trip exactly;
    ``wall_ids`` are renumbered to the index of the entry written."""
    entries: list[dict] = []
    walls, ids = world.walls, world.wall_ids
    k = 0
    while k < len(walls):
        chain = [walls[k]]
        while (k + 1 < len(walls) and ids[k + 1] == ids[k]
               and np.array_equal(walls[k + 1][0], walls[k][1])):
            k += 1
            chain.append(walls[k])
        k += 1
        if len(chain) == 1:
            entries.append({"segment": [_p(chain[0][0]), _p(chain[0][1])]})
            continue
        pts = [_p(s[0]) for s in chain]
        if len(chain) >= 3 and np.array_equal(chain[-1][1], chain[0][0]):
            entries.append({"polyline": pts, "closed": True})
        else:
            entries.append({"polyline": pts + [_p(chain[-1][1])]})
    out: dict[str, Any] = {"name": world.name}
    if world.description:
        out["description"] = world.description
    s, g = world.start, world.goal
    out["walls"] = entries
    out["start"] = {"x": _num(s.x_mm), "y": _num(s.y_mm), "heading_deg": _num(s.heading_deg)}
    out["checkpoints"] = [{"from": _p(a), "to": _p(b)} for a, b in world.gates]
    out["goal"] = {"x": _num(g.x_mm), "y": _num(g.y_mm), "radius": _num(g.radius_mm)}
    return out


def dumps_world(data: dict) -> str:
    """World data as JSON text with one wall or gate per line (easy to read and diff)."""
    lines = []
    for key, val in data.items():
        if isinstance(val, list) and val:
            items = ",\n".join("    " + json.dumps(v, allow_nan=False) for v in val)
            body = "[\n" + items + "\n  ]"
        else:
            body = json.dumps(val, allow_nan=False)
        lines.append(f"  {json.dumps(key)}: {body}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


def save_world(world: World, path: str | os.PathLike, *, robot: Khepera | None = None) -> Path:
    """Check the world and write it atomically (temp file in the same folder, then
    ``os.replace``), so a reader never sees half a file. Returns the path written.
    ``robot``: as for :func:`load_world`.

    Raises:
        WorldError: if the world is not valid (nothing is written).
    """
    path = Path(path)
    data = world_to_dict(world)
    probs, _ = check_data(data, os.fspath(path), _radius(robot))
    if probs:
        raise WorldError(probs[0], probs, path)
    write_text_atomic(path, dumps_world(data))
    return path
