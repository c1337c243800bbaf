"""Random maze worlds for training and testing controllers (millimetres, degrees).

`make_maze` draws a grid of square cells, carves a spanning tree into it (randomized
depth-first search: long winding corridors, few dead ends), optionally opens 2 x 2 rooms
and removes a share of the remaining interior walls (loops), and turns it into a World
through the micromouse converter's grid code (`khepsim.micromouse.CellGrid`). Walls have
no thickness, so ``cell_mm`` is the corridor width. The start is the centre of a corner
cell, the goal the cell farthest from it along the maze, and checkpoint gates cross the
shortest route at every other cell border that cannot be walked round.

Families of such worlds (suites) and the lists of worlds that mix them with world files
are `khepsim.suites`. See docs/mazes.md.
"""

from __future__ import annotations

import math

import numpy as np

from khepsim.micromouse import STEPS, Cell, CellGrid, grid_world_dict, route_to
from khepsim.world import World
from khepsim.worldfile import world_from_dict

MIN_CELL_MM = 100.0  # the robot is 55 mm wide: at least ~45 mm to spare in every corridor
MAX_CELL_MM = 1000.0  # wider is an open arena, not a maze; the IR sensors see 50 mm
MAX_CELLS_PER_SIDE = 50
GATE_EVERY_CELLS = 2
GOAL_RADIUS_CELLS = 0.3
ARC_RADIUS_CELLS = 0.5  # corner fillets touch the two walls at their midpoints
ARC_PIECES = 8


class MazeParameterError(ValueError):
    """A maze parameter out of range; ``parameter`` names it (as in `make_maze`),
    ``reason`` says what was expected and what it got."""

    def __init__(self, parameter: str, reason: str) -> None:
        super().__init__(f"{parameter}: {reason}")
        self.parameter = parameter
        self.reason = reason

    def __reduce__(self):  # picklable across worker processes
        return (self.__class__, (self.parameter, self.reason))


def max_rooms(cols: int, rows: int) -> int:
    """How many disjoint 2 x 2 rooms a cols x rows maze holds."""
    return (cols // 2) * (rows // 2)


def check_parameters(cols: int, rows: int, cell_mm: float, seed: int, loops: float, rooms: int,
           name: str | None) -> None:
    for key, v in (("cols", cols), ("rows", rows), ("seed", seed), ("rooms", rooms)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise MazeParameterError(key, f"expected an integer, got {v!r}")
    for key, v in (("cols", cols), ("rows", rows)):
        if not 1 <= v <= MAX_CELLS_PER_SIDE:
            raise MazeParameterError(key, f"expected 1..{MAX_CELLS_PER_SIDE} cells, got {v}")
    if cols * rows < 2:
        raise MazeParameterError("cols", "expected at least 2 cells (cols x rows), got 1 x 1")
    if not (isinstance(cell_mm, (int, float, np.number)) and math.isfinite(cell_mm)
            and MIN_CELL_MM <= cell_mm <= MAX_CELL_MM):
        raise MazeParameterError("cell_mm", f"expected {MIN_CELL_MM:g}..{MAX_CELL_MM:g} mm "
                                 f"(the robot is 55 mm wide), got {cell_mm!r}")
    if seed < 0:
        raise MazeParameterError("seed", f"expected an integer >= 0, got {seed}")
    if not (isinstance(loops, (int, float, np.number)) and 0.0 <= loops <= 1.0):
        raise MazeParameterError("loops", f"expected a share 0..1 of the walls, got {loops!r}")
    if not 0 <= rooms <= max_rooms(cols, rows):
        raise MazeParameterError("rooms", f"expected 0..{max_rooms(cols, rows)} 2 x 2 rooms "
                                 f"in a {cols} x {rows} maze, got {rooms}")
    if name is not None and (not isinstance(name, str) or not name.strip()):
        raise MazeParameterError("name", f"expected a non-empty string, got {name!r}")


def _carve_tree(grid: CellGrid, rng: np.random.Generator) -> None:
    """Randomized depth-first search from cell (0, 0): a spanning tree of the cells."""
    seen = {(0, 0)}
    stack: list[Cell] = [(0, 0)]
    while stack:
        r, c = stack[-1]
        fresh = [(r + dr, c + dc) for dr, dc in STEPS
                 if 0 <= r + dr < grid.rows and 0 <= c + dc < grid.cols
                 and (r + dr, c + dc) not in seen]
        if not fresh:
            stack.pop()
            continue
        nxt = fresh[int(rng.integers(len(fresh)))]
        grid.set_wall((r, c), nxt, False)
        seen.add(nxt)
        stack.append(nxt)


def _carve_rooms(grid: CellGrid, rooms: int, rng: np.random.Generator) -> None:
    """Open ``rooms`` disjoint 2 x 2 blocks; slots on a lattice of even cells, shifted by
    one where a side is odd, so any count up to `max_rooms` fits."""
    dr = int(rng.integers(grid.rows % 2 + 1))
    dc = int(rng.integers(grid.cols % 2 + 1))
    slots = [(2 * i + dr, 2 * j + dc) for i in range(grid.rows // 2)
             for j in range(grid.cols // 2)]
    for k in sorted(rng.choice(len(slots), size=rooms, replace=False).tolist()):
        r, c = slots[k]
        for a, b in (((r, c), (r, c + 1)), ((r + 1, c), (r + 1, c + 1)),
                     ((r, c), (r + 1, c)), ((r, c + 1), (r + 1, c + 1))):
            grid.set_wall(a, b, False)


def _interior_walls(grid: CellGrid) -> list[tuple[Cell, Cell]]:
    """Every interior wall still standing, as the pair of cells it separates."""
    out = [((j - 1, c), (j, c)) for j in range(1, grid.rows) for c in range(grid.cols)
           if grid.hwall[j][c]]
    out += [((r, k - 1), (r, k)) for r in range(grid.rows) for k in range(1, grid.cols)
            if grid.vwall[r][k]]
    return out


def _open_loops(grid: CellGrid, loops: float, rng: np.random.Generator) -> None:
    walls = _interior_walls(grid)
    n = round(loops * len(walls))
    for k in rng.choice(len(walls), size=n, replace=False).tolist():
        grid.set_wall(*walls[k], False)


def _bridges(grid: CellGrid, root: Cell) -> set[frozenset[Cell]]:
    """Open borders whose closing would cut the maze in two (Tarjan's low-link, iterative).

    Only a gate on such a border cannot be walked round."""
    disc: dict[Cell, int] = {root: 0}
    low = {root: 0}
    out: set[frozenset[Cell]] = set()
    stack = [(root, None, iter(grid.neighbours(root)))]
    while stack:
        v, parent, todo = stack[-1]
        for w in todo:
            if w == parent:
                continue
            if w in disc:
                low[v] = min(low[v], disc[w])
            else:
                disc[w] = low[w] = len(disc)
                stack.append((w, v, iter(grid.neighbours(w))))
                break
        else:
            stack.pop()
            if parent is not None:
                low[parent] = min(low[parent], low[v])
                if low[v] > disc[parent]:
                    out.add(frozenset((parent, v)))
    return out


def _corner_arcs(grid: CellGrid, cell_mm: float) -> list[dict]:
    """A quarter-circle fillet in every cell where the corridor turns (two perpendicular
    open sides). The square corner behind it stays: it is the neighbours' wall too, and it
    closes the small pocket behind the arc."""
    out = []
    for r in range(grid.rows):
        for c in range(grid.cols):
            closed = [s for s in STEPS if not grid.open((r, c), s)]
            if len(closed) != 2 or closed[0][0] == -closed[1][0]:  # not an L: straight/end
                continue
            # directions of the two walls from the centre, as angles (rad); the arc spans
            # the 90 degrees between them, across the outer corner
            a0, a1 = (math.atan2(dr, dc) for dr, dc in closed)
            if (a1 - a0) % (2 * math.pi) > math.pi:
                a0, a1 = a1, a0
            cx, cy, rad = (c + 0.5) * cell_mm, (r + 0.5) * cell_mm, ARC_RADIUS_CELLS * cell_mm
            pts = [[cx + rad * math.cos(t), cy + rad * math.sin(t)]
                   for t in np.linspace(a0, a0 + math.pi / 2, ARC_PIECES + 1)]
            out.append({"polyline": [[round(x, 6), round(y, 6)] for x, y in pts]})
    return out


def default_name(cols: int, rows: int, cell_mm: float, seed: int, loops: float = 0.0,
                 rooms: int = 0, curved: bool = False) -> str:
    """``maze-6x4-150mm-s3``, with ``-loops0.2``, ``-rooms1``, ``-curved`` when set, so
    different arguments never share a name."""
    name = f"maze-{cols}x{rows}-{cell_mm:g}mm-s{seed}"
    name += f"-loops{loops:g}" if loops else ""
    name += f"-rooms{rooms}" if rooms else ""
    return name + ("-curved" if curved else "")


def maze_dict(cols: int, rows: int, cell_mm: float, seed: int, *, loops: float = 0.0,
              rooms: int = 0, curved: bool = False, name: str | None = None) -> dict:
    """The JSON-able world data of a random maze (what `make_maze` loads).

    Args:
        cols, rows: maze size in cells (1..50 each, at least 2 cells).
        cell_mm: cell pitch = corridor width between the (thickness-free) walls, mm,
            100..1000 (the robot is 55 mm wide).
        seed: >= 0; with the other arguments it fixes the maze exactly. The spanning tree
            and the start corner depend on (cols, rows, seed) only, so adding loops or
            rooms to a seed opens walls of the same tree.
        loops: 0 gives a perfect maze (a spanning tree: one route between any two cells);
            otherwise that share 0..1 of the interior walls left after the tree and rooms
            is removed.
        rooms: that many disjoint 2 x 2 cell rooms with their interior walls removed.
        curved: a quarter-circle fillet (radius cell/2) in the outer corner of every cell
            where the corridor turns.
        name: the world's name; default as `default_name`.

    Raises:
        MazeParameterError (a ValueError): a parameter out of range, naming it.
    """
    check_parameters(cols, rows, cell_mm, seed, loops, rooms, name)
    cols, rows, seed, rooms = int(cols), int(rows), int(seed), int(rooms)
    cell_mm, loops = float(cell_mm), float(loops)
    tree_rng, corner_rng, room_rng, loop_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4))
    grid = CellGrid.closed(rows, cols)
    _carve_tree(grid, tree_rng)
    corners = sorted({(0, 0), (0, cols - 1), (rows - 1, 0), (rows - 1, cols - 1)})
    start = corners[int(corner_rng.integers(len(corners)))]
    _carve_rooms(grid, rooms, room_rng)
    if loops:
        _open_loops(grid, loops, loop_rng)
    prev = grid.bfs(start)
    route = route_to(prev, list(prev)[-1])  # BFS order: the last cell reached is farthest
    bridges = _bridges(grid, start)
    borders: list[int] = []
    for k in range(1, len(route)):
        if (frozenset(route[k - 1: k + 1]) in bridges
                and (not borders or k - borders[-1] >= GATE_EVERY_CELLS)):
            borders.append(k)
    kind = "perfect (a spanning tree)" if not loops else f"{loops:g} of the spare walls open"
    kind += f", {rooms} room{'s' if rooms != 1 else ''}" if rooms else ""
    kind += ", curved corners" if curved else ""
    return grid_world_dict(
        grid, route, borders, [route[-1]], cell_mm=cell_mm, wall_mm=0.0,
        goal_radius_mm=GOAL_RADIUS_CELLS * cell_mm,
        name=name or default_name(cols, rows, cell_mm, seed, loops, rooms, curved),
        description=f"generated maze: {cols} x {rows} cells of {cell_mm:g} mm, seed {seed}, "
                    f"{kind}; route {len(route)} cells",
        extra_walls=_corner_arcs(grid, cell_mm) if curved else None)


def make_maze(cols: int, rows: int, cell_mm: float, seed: int, *, loops: float = 0.0,
              rooms: int = 0, curved: bool = False, name: str | None = None) -> World:
    """A random maze World; arguments as `maze_dict` (cell_mm in mm)."""
    return world_from_dict(maze_dict(cols, rows, cell_mm, seed, loops=loops, rooms=rooms,
                                     curved=curved, name=name))
