"""Import micromouse contest mazes (the community's text format) as Worlds.

The format (micromouseonline/mazefiles): rows of posts ``o`` joined by horizontal walls
``---`` (or three spaces), alternating with cell rows of vertical walls ``|`` (or a
space) and three-character cell interiors that may hold ``S`` (start) or ``G`` (goal)::

    o---o---o
    | G     |
    o   o---o
    | S     |
    o---o---o

Text row 1 is the maze's top (+y). Cell (row r, column c) counted from the bottom-left
spans x in [c, c+1] and y in [r, r+1] cells. Each maximal straight run of wall pieces
becomes one box ``wall_mm`` thick reaching over the posts at its ends (one box rather
than one per piece, so a robot sliding along it meets no seams); posts with no wall are
left out.
"""

from __future__ import annotations

import math
import os
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from khepsim.robot import KHEPERA_RADIUS_MM
from khepsim.textfile import MissingFileError, TextFileError, read_text
from khepsim.world import World
from khepsim.worldfile import START_CLEARANCE_MM, world_from_dict

GATE_EVERY_CELLS = 3
# Maze files are refused above this size before they are read: a 16 x 16 contest maze is
# 2178 bytes, a 128 x 128 one 132 kB, and far smaller mazes already exceed a world's
# MAX_SEGMENTS wall segments.
MAX_MAZE_BYTES = 256 * 2**10
GOAL_RADIUS_CELLS = 0.4

Cell = tuple[int, int]  # (row from the bottom, column from the left)
STEPS = ((1, 0), (0, 1), (-1, 0), (0, -1))  # N, E, S, W: the search order (deterministic)


class MicromouseError(ValueError):
    """A malformed maze file. ``line`` and ``column`` are 1-based, None when the problem
    has no place in the file (no start, no goal)."""

    def __init__(self, path: str | os.PathLike, line: int | None, column: int | None,
                 message: str) -> None:
        where = f"{os.fspath(path)}:{line}:{column}" if line is not None else os.fspath(path)
        super().__init__(f"{where}: {message}")
        self.path = Path(path)
        self.line = line
        self.column = column
        self.reason = message

    def __reduce__(self):
        return (self.__class__, (self.path, self.line, self.column, self.reason))


@dataclass
class CellGrid:
    """A rectangle of square cells with walls on their borders (shared with
    ``khepsim.mazes``). Cell (r, c) counts from the bottom-left; ``hwall[j][c]`` is the
    wall on the line y = j cells between x = c and c + 1, ``vwall[r][k]`` the wall on the
    line x = k cells between y = r and r + 1."""

    rows: int
    cols: int
    hwall: list[list[bool]]
    vwall: list[list[bool]]

    @classmethod
    def closed(cls, rows: int, cols: int) -> CellGrid:
        """A grid with every wall present (every cell boxed in)."""
        return cls(rows, cols, [[True] * cols for _ in range(rows + 1)],
                   [[True] * (cols + 1) for _ in range(rows)])

    def open(self, cell: Cell, step: tuple[int, int]) -> bool:
        r, c = cell
        dr, dc = step
        if dr:
            return 0 <= r + dr < self.rows and not self.hwall[r + max(dr, 0)][c]
        return 0 <= c + dc < self.cols and not self.vwall[r][c + max(dc, 0)]

    def set_wall(self, a: Cell, b: Cell, present: bool) -> None:
        """Put up or take down the wall between neighbouring cells a and b."""
        if a[1] == b[1]:
            self.hwall[max(a[0], b[0])][a[1]] = present
        else:
            self.vwall[a[0]][max(a[1], b[1])] = present

    def neighbours(self, cell: Cell) -> list[Cell]:
        """The cells reachable from ``cell`` in one step, in N, E, S, W order."""
        return [(cell[0] + dr, cell[1] + dc) for dr, dc in STEPS if self.open(cell, (dr, dc))]

    def bfs(self, start: Cell) -> dict[Cell, Cell | None]:
        """Breadth-first search over open cell edges: each reached cell's predecessor, in
        the order reached (so the last is a farthest cell)."""
        prev: dict[Cell, Cell | None] = {start: None}
        todo = deque([start])
        while todo:
            cell = todo.popleft()
            for nxt in self.neighbours(cell):
                if nxt not in prev:
                    prev[nxt] = cell
                    todo.append(nxt)
        return prev

    def post_has_wall(self, k: int, j: int) -> bool:
        """Whether post (x = k, y = j cells) has any wall piece attached."""
        return ((k > 0 and self.hwall[j][k - 1]) or (k < self.cols and self.hwall[j][k])
                or (j > 0 and self.vwall[j - 1][k]) or (j < self.rows and self.vwall[j][k]))

    def wall_entries(self, cell: float, wall: float) -> list[dict]:
        """World-file wall entries, horizontal runs top to bottom, then vertical runs left
        to right: a box ``wall`` mm thick over the end posts, or for ``wall == 0`` a
        segment from post to post (walls of no thickness)."""
        out: list[dict] = []

        def add(a: int, b: int, at: int, horizontal: bool) -> None:
            # a run of wall pieces from post a to post b on grid line `at` (in cells)
            u0, u1, v, mid, size = a * cell, b * cell, at * cell, (a + b) / 2 * cell, \
                (b - a) * cell + wall
            if wall == 0:
                ends = [[u0, v], [u1, v]] if horizontal else [[v, u0], [v, u1]]
                out.append({"segment": ends})
            elif horizontal:
                out.append({"box": {"center": [mid, v], "size": [size, wall]}})
            else:
                out.append({"box": {"center": [v, mid], "size": [wall, size]}})

        for j in range(self.rows, -1, -1):
            for a, b in _runs(self.hwall[j]):
                add(a, b, j, True)
        for k in range(self.cols + 1):
            column = [self.vwall[r][k] for r in range(self.rows)]
            for a, b in reversed(_runs(column)):
                add(a, b, k, False)
        return out

    def gate(self, a: Cell, b: Cell, cell: float, wall: float) -> dict:
        """The gate on the border between neighbouring cells a and b, from wall face to
        wall face; through open areas it reaches on to the next post that carries a wall,
        so it cannot be walked round within the open area."""
        vertical = a[0] == b[0]  # a move in x crosses a vertical grid line
        line = max(a[1], b[1]) if vertical else max(a[0], b[0])
        lo = a[0] if vertical else a[1]
        hi = lo + 1
        limit = self.rows if vertical else self.cols

        def post(i: int) -> bool:
            return self.post_has_wall(line, i) if vertical else self.post_has_wall(i, line)

        while lo > 0 and not post(lo):
            lo -= 1
        while hi < limit and not post(hi):
            hi += 1
        u0, u1, v = lo * cell + wall / 2, hi * cell - wall / 2, line * cell
        if vertical:
            return {"from": [v, u0], "to": [v, u1]}
        return {"from": [u0, v], "to": [u1, v]}


def route_to(prev: dict[Cell, Cell | None], target: Cell) -> list[Cell]:
    """The cells from the search's start to ``target``, following ``prev`` (from `bfs`)."""
    route = [target]
    while prev[route[-1]] is not None:
        route.append(prev[route[-1]])
    return route[::-1]


def grid_world_dict(grid: CellGrid, route: list[Cell], gate_borders: list[int],
                    goal_cells: list[Cell], *, cell_mm: float, wall_mm: float,
                    goal_radius_mm: float, name: str, description: str,
                    extra_walls: list[dict] | None = None) -> dict:
    """World-file data for a grid: its walls (then ``extra_walls``), the start at the
    centre of ``route[0]`` heading into ``route[1]``, a gate at each border ``k`` in
    ``gate_borders`` (the one between ``route[k - 1]`` and ``route[k]``) and the goal
    circle at the centroid of ``goal_cells``; millimetres and degrees."""
    (r0, c0), (r1, c1) = route[0], route[1]
    gy = sum(g[0] for g in goal_cells) / len(goal_cells)
    gx = sum(g[1] for g in goal_cells) / len(goal_cells)
    return {
        "name": name,
        "description": description,
        "walls": grid.wall_entries(cell_mm, wall_mm) + list(extra_walls or []),
        "start": {"x": (c0 + 0.5) * cell_mm, "y": (r0 + 0.5) * cell_mm,
                  "heading_deg": math.degrees(math.atan2(r1 - r0, c1 - c0)) % 360.0},
        "checkpoints": [grid.gate(route[k - 1], route[k], cell_mm, wall_mm)
                        for k in gate_borders],
        "goal": {"x": (gx + 0.5) * cell_mm, "y": (gy + 0.5) * cell_mm,
                 "radius": goal_radius_mm},
    }


@dataclass
class _Maze(CellGrid):
    """A parsed file: the grid and the marked cells, with where in the file they are."""

    starts: list[tuple[Cell, int, int]]  # (cell, line, column)
    goals: list[tuple[Cell, int, int]]


def _read(path: str | os.PathLike) -> str:
    """The maze's text: a regular UTF-8 file of at most MAX_MAZE_BYTES (khepsim.textfile)."""
    try:
        return read_text(path, what="a micromouse maze text file", max_bytes=MAX_MAZE_BYTES)
    except MissingFileError:
        raise MicromouseError(path, None, None, "no such file") from None
    except TextFileError as exc:
        raise MicromouseError(path, exc.line, exc.column,
                              f"expected {exc.expected}, got {exc.got}") from None


def _parse(path: str | os.PathLike) -> _Maze:
    text = _read(path)
    lines = [ln.rstrip("\r") for ln in text.split("\n")]
    while lines and not lines[-1].strip():
        lines.pop()  # trailing blank lines are harmless
    if not lines:
        raise MicromouseError(path, 1, 1, "expected a row of posts like 'o---o---o', got an "
                              "empty file")
    width = len(lines[0])
    if width < 5 or (width - 1) % 4:
        raise MicromouseError(path, 1, width + 1, f"expected a row of posts 'o---o...' of "
                              f"4 x cells + 1 characters, got {width} characters")
    if len(lines) < 3 or len(lines) % 2 == 0:
        raise MicromouseError(path, len(lines) + 1, 1, "expected the maze to end with a row "
                              "of posts (an odd number of lines, at least 3)")
    cols, rows = (width - 1) // 4, (len(lines) - 1) // 2
    hwall = [[False] * cols for _ in range(rows + 1)]
    vwall = [[False] * (cols + 1) for _ in range(rows)]
    starts: list[tuple[Cell, int, int]] = []
    goals: list[tuple[Cell, int, int]] = []
    for t, ln in enumerate(lines):
        if len(ln) != width:
            raise MicromouseError(path, t + 1, min(len(ln), width) + 1,
                                  f"ragged line: {len(ln)} characters, expected {width} "
                                  "like line 1")
        if "\t" in ln:
            raise MicromouseError(path, t + 1, ln.index("\t") + 1, "unexpected tab")
        for k in range(cols + 1):
            ch = ln[4 * k]
            if t % 2 == 0:
                if ch != "o":
                    raise MicromouseError(path, t + 1, 4 * k + 1,
                                          f"missing post: expected 'o', got {ch!r}")
            elif ch not in "| ":
                raise MicromouseError(path, t + 1, 4 * k + 1,
                                      f"expected a vertical wall '|' or a space, got {ch!r}")
            else:
                vwall[rows - 1 - t // 2][k] = ch == "|"
            if k == cols:
                break
            piece = ln[4 * k + 1: 4 * k + 4]
            if t % 2 == 0:
                if piece not in ("---", "   "):
                    raise MicromouseError(path, t + 1, 4 * k + 2, f"expected a horizontal "
                                          f"wall '---' or three spaces, got {piece!r}")
                hwall[rows - t // 2][k] = piece == "---"
                continue
            cell = (rows - 1 - t // 2, k)
            for off, ch2 in enumerate(piece):
                col = 4 * k + 2 + off
                if ch2 == "S":
                    starts.append((cell, t + 1, col))
                elif ch2 == "G":
                    goals.append((cell, t + 1, col))
                elif ch2 != " ":
                    raise MicromouseError(path, t + 1, col, "expected 'S', 'G' or a space "
                                          f"inside a cell, got {ch2!r}")
    _check_outline(path, rows, cols, hwall, vwall)
    if len(starts) > 1:
        _, line, col = starts[1]
        raise MicromouseError(path, line, col, "expected one start cell 'S', got another")
    return _Maze(rows, cols, hwall, vwall, starts, goals)


def _check_outline(path: str | os.PathLike, rows: int, cols: int, hwall: list[list[bool]],
                   vwall: list[list[bool]]) -> None:
    """The outer wall must be closed, or the robot could leave the maze."""
    for c in range(cols):
        for j, line in ((rows, 1), (0, 2 * rows + 1)):
            if not hwall[j][c]:
                raise MicromouseError(path, line, 4 * c + 2, "expected the outer wall '---'")
    for r in range(rows):
        for k in (0, cols):
            if not vwall[r][k]:
                raise MicromouseError(path, 2 * (rows - 1 - r) + 2, 4 * k + 1,
                                      "expected the outer wall '|'")


def _runs(flags: list[bool]) -> list[tuple[int, int]]:
    """Maximal runs of True as (first, last + 1) index pairs."""
    out, k = [], 0
    while k < len(flags):
        if flags[k]:
            end = k
            while end < len(flags) and flags[end]:
                end += 1
            out.append((k, end))
            k = end
        else:
            k += 1
    return out


def from_micromouse(path: str | os.PathLike, cell_mm: float = 180.0, wall_mm: float = 12.0,
                    *, default_markers: bool = False) -> World:
    """Read a micromouse maze text file as a World (millimetres).

    The start pose is the centre of the ``S`` cell heading along the shortest route to the
    nearest ``G`` cell (into its open neighbour); the goal is a circle of radius 0.4 cell
    at the centroid of the ``G`` cells; a checkpoint gate spans the corridor at every
    third cell boundary along that route, before the goal cells.

    Args:
        path: the maze file.
        cell_mm: cell pitch (post to post) in mm; 180 in the classic contest.
        wall_mm: wall and post thickness in mm; 12 in the classic contest.
        default_markers: the training mazes of the collection mark neither start nor goal.
            If True, a maze without ``S`` starts in the bottom-left cell (the contest's
            start corner) and one without ``G`` has its goal in the reachable cell farthest
            from the start. If False (default) a missing marker is an error.

    Raises:
        MicromouseError: malformed file (ragged lines, missing posts or walls, no start,
            no goal, unreachable goal), naming the file, line and column.
        ValueError: sizes that leave the robot no room.
    """
    if not (math.isfinite(cell_mm) and math.isfinite(wall_mm) and 0 < wall_mm < cell_mm):
        raise ValueError(f"expected 0 < wall_mm < cell_mm, got {wall_mm} and {cell_mm}")
    if cell_mm - wall_mm < 2 * (KHEPERA_RADIUS_MM + START_CLEARANCE_MM):
        raise ValueError(f"cell_mm - wall_mm = {cell_mm - wall_mm:g} mm leaves no room for "
                         f"the robot (diameter {2 * KHEPERA_RADIUS_MM:g} mm)")
    maze = _parse(path)
    hint = " (default_markers=True or --default-markers puts it by convention)"
    if maze.starts:
        start = maze.starts[0][0]
    elif default_markers:
        start = (0, 0)
    else:
        raise MicromouseError(path, None, None, "no start: expected a cell marked 'S'" + hint)
    prev = maze.bfs(start)
    if maze.goals:
        goal_cells = [g for g, _, _ in maze.goals]
        reached = [g for g in prev if g in set(goal_cells)]  # dict order = BFS order
        if not reached:
            _, line, col = maze.goals[0]
            raise MicromouseError(path, line, col, "goal unreachable: no open path from "
                                  "the start cell 'S' to any 'G' cell")
        target = reached[0]
    elif default_markers:
        target = list(prev)[-1]  # BFS order: the last reached is the farthest
        goal_cells = [target]
    else:
        raise MicromouseError(path, None, None, "no goal: expected cells marked 'G'" + hint)
    route = route_to(prev, target)
    if len(route) < 2:
        raise MicromouseError(path, None, None, "expected the start apart from the goal")
    borders = [k for k in range(GATE_EVERY_CELLS, len(route), GATE_EVERY_CELLS)
               if route[k] not in goal_cells]
    name = Path(path).stem
    data = grid_world_dict(
        maze, route, borders, goal_cells, cell_mm=cell_mm, wall_mm=wall_mm,
        goal_radius_mm=GOAL_RADIUS_CELLS * cell_mm, name=name,
        description=f"micromouse maze {Path(path).name}: {maze.rows} x {maze.cols} cells "
                    f"of {cell_mm:g} mm, walls {wall_mm:g} mm")
    return world_from_dict(data, source=path)
