"""Generated mazes: valid, solvable (by an oracle that knows nothing of the generator's cell
graph), deterministic; suites, spec strings and the command line."""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from khepsim import Khepera, load_world, save_world, simulate
from khepsim import make_maze as cli
from khepsim.controller_spec import resolve_controller
from khepsim.mazes import make_maze, max_rooms, maze_dict
from khepsim.suites import SUITES, MazeSuite, is_suite, load_suite, load_worlds
from khepsim.world import World
from khepsim.worldfile import world_from_dict, world_to_dict

ROBOT_RADIUS_MM = Khepera().radius_mm
GRID_MM = 5.0


# ------------------------------------------------------------------ the oracle
def _dist_to_segments(px: np.ndarray, py: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Distance (mm) from each raster point to the nearest of ``segs`` (S, 2, 2)."""
    best = np.full(px.shape, np.inf)
    for (ax, ay), (bx, by) in segs:
        dx, dy = bx - ax, by - ay
        t = np.clip(((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        np.minimum(best, np.hypot(px - ax - t * dx, py - ay - t * dy), out=best)
    return best


def assert_solvable(world: World) -> None:
    """On a 5 mm raster, the robot's centre must keep its radius from every wall segment.
    Flood fill (4-connected breadth-first reachability) from the start must reach every
    gate and the goal, and with gate k closed (a line of raster cells) no later gate and
    not the goal may be reachable: so each gate spans its corridor, lies on every route,
    and the gates come in route order."""
    x0, y0, x1, y1 = world.bounds_mm()
    xs = np.arange(x0 - GRID_MM, x1 + 2 * GRID_MM, GRID_MM)
    ys = np.arange(y0 - GRID_MM, y1 + 2 * GRID_MM, GRID_MM)
    px, py = np.meshgrid(xs, ys)
    blocked = _dist_to_segments(px, py, world.walls) < ROBOT_RADIUS_MM
    # a band half a cell wide cannot be stepped over by a 4-connected move
    gate_band = [_dist_to_segments(px, py, g[None]) <= 0.75 * GRID_MM for g in world.gates]
    g = world.goal
    goal = np.hypot(px - g.x_mm, py - g.y_mm) <= g.radius_mm
    s = world.start
    at = (int(np.argmin(abs(ys - s.y_mm))), int(np.argmin(abs(xs - s.x_mm))))
    assert not blocked[at], f"{world.name}: start blocked"

    def reach(block: np.ndarray) -> np.ndarray:
        labels, _ = ndimage.label(~block)
        return labels == labels[at]

    free = reach(blocked)
    for k, band in enumerate(gate_band):
        assert (free & band).any(), f"{world.name}: gate {k + 1} unreachable"
    assert (free & goal).any(), f"{world.name}: goal unreachable"
    for k, band in enumerate(gate_band):
        cut = reach(blocked | band)
        for j in range(k + 1, len(gate_band)):
            assert not (cut & gate_band[j] & ~band).any(), (
                f"{world.name}: gate {j + 1} reachable without crossing gate {k + 1}")
        assert not (cut & goal).any(), f"{world.name}: goal reachable round gate {k + 1}"


def test_oracle_catches_bad_gates_and_blocked_routes() -> None:
    data = maze_dict(5, 4, 150, 1)
    assert len(data["checkpoints"]) >= 3
    assert_solvable(world_from_dict(data))

    def broken(**change) -> World:
        return world_from_dict({**json.loads(json.dumps(data)), **change})

    gates = data["checkpoints"]
    a, b = np.array(gates[0]["from"]), np.array(gates[0]["to"])
    short = {"from": list(a + (b - a) / 3), "to": list(a + (b - a) * 2 / 3)}
    wall = {"segment": [gates[1]["from"], gates[1]["to"]]}
    loopy = maze_dict(5, 4, 150, 1, loops=1.0)  # the same tree with every spare wall open
    for world, what in [(broken(checkpoints=[short] + gates[1:]), "without crossing gate 1"),
                        (broken(checkpoints=gates[::-1]), "without crossing"),
                        (broken(walls=data["walls"] + [wall]), "unreachable"),
                        (world_from_dict({**loopy, "checkpoints": gates}), "round gate|without")]:
        with pytest.raises(AssertionError, match=what):
            assert_solvable(world)


def _crosses_wall(world: World, p: np.ndarray, q: np.ndarray) -> bool:
    """Whether the segment p-q touches any wall segment (closed, so touching counts)."""
    def side(o, a, b):
        return np.sign((a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1])
                       - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0]))

    a, b = world.walls[:, 0], world.walls[:, 1]
    return bool(((side(p, q, a) * side(p, q, b) <= 0)
                 & (side(a, b, p) * side(a, b, q) <= 0)).any())


def _open_borders(world: World, cols: int, rows: int, cell: float) -> list[tuple]:
    """Neighbouring cell pairs whose centres see each other past every wall."""
    out = []
    for r in range(rows):
        for c in range(cols):
            p = np.array([(c + 0.5) * cell, (r + 0.5) * cell])
            for dr, dc in ((0, 1), (1, 0)):
                if r + dr < rows and c + dc < cols:
                    q = p + np.array([dc, dr]) * cell
                    if not _crosses_wall(world, p, q):
                        out.append(((r, c), (r + dr, c + dc)))
    return out


# ------------------------------------------------------------------ properties
@st.composite
def maze_args(draw: st.DrawFn, perfect: bool = False) -> dict:
    cols, rows = draw(st.integers(1, 6)), draw(st.integers(1, 5))
    assume(cols * rows >= 2)
    return {"cols": cols, "rows": rows,
            "cell_mm": draw(st.floats(100.0, 260.0).map(lambda x: round(x, 1))),
            "seed": draw(st.integers(0, 2**32)),
            "loops": 0.0 if perfect else draw(st.sampled_from([0.0, 0.1, 0.3, 1.0])),
            "rooms": 0 if perfect else draw(st.integers(0, max_rooms(cols, rows))),
            "curved": draw(st.booleans())}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(maze_args())
def test_generated_maze_is_valid_solvable_and_deterministic(args: dict) -> None:
    data = maze_dict(**args)
    assert json.loads(json.dumps(data)) == data and maze_dict(**args) == data
    with tempfile.TemporaryDirectory() as tmp:
        path = save_world(world_from_dict(data), Path(tmp) / "m.json")
        world = load_world(path)
    assert world_to_dict(world) == world_to_dict(make_maze(**args))
    cell, cols, rows = args["cell_mm"], args["cols"], args["rows"]
    s = world.start
    assert (s.x_mm, s.y_mm) in {((c + 0.5) * cell, (r + 0.5) * cell)
                                for c in (0, cols - 1) for r in (0, rows - 1)}
    h = math.radians(s.heading_deg)
    ahead = np.array([s.x_mm, s.y_mm]) + cell * np.array([math.cos(h), math.sin(h)])
    assert not _crosses_wall(world, np.array([s.x_mm, s.y_mm]), ahead)  # faces an open side
    assert world.goal.radius_mm == pytest.approx(0.3 * cell)
    assert_solvable(world)


@settings(max_examples=40, deadline=None)
@given(maze_args(perfect=True))
def test_perfect_maze_is_a_spanning_tree(args: dict) -> None:
    world = make_maze(**args)
    cols, rows, cell = args["cols"], args["rows"], args["cell_mm"]
    edges = _open_borders(world, cols, rows, cell)
    assert len(edges) == cols * rows - 1
    parent = {(r, c): (r, c) for r in range(rows) for c in range(cols)}

    def root(x):
        while parent[x] != x:
            x = parent[x]
        return x

    for a, b in edges:
        parent[root(a)] = root(b)
    assert len({root(x) for x in parent}) == 1  # connected, so with cells - 1 edges a tree
    route = json.loads(world.description.split("route ")[1].split(" ")[0])
    # gates at every other border of the route: 1 per 2 cells (rounded up)
    assert len(world.gates) == route // 2


def test_seeds_differ_and_loops_open_the_same_tree() -> None:
    dicts = [json.dumps(maze_dict(5, 4, 150, seed)["walls"]) for seed in range(20)]
    assert len(set(dicts)) >= 18
    tree = make_maze(5, 4, 150, 7)
    loopy = make_maze(5, 4, 150, 7, loops=0.5)
    assert len(_open_borders(loopy, 5, 4, 150)) > len(_open_borders(tree, 5, 4, 150))
    assert set(_open_borders(tree, 5, 4, 150)) <= set(_open_borders(loopy, 5, 4, 150))
    assert make_maze(5, 4, 150, 7).name == "maze-5x4-150mm-s7"
    assert make_maze(5, 4, 150, 7, name="mine").name == "mine"


def test_rooms_and_curves() -> None:
    plain, roomy = make_maze(6, 4, 150, 2), make_maze(6, 4, 150, 2, rooms=2)
    assert len(_open_borders(roomy, 6, 4, 150)) >= len(_open_borders(plain, 6, 4, 150)) + 2
    curved = make_maze(6, 4, 150, 2, curved=True)
    assert len(curved.walls) > len(plain.walls)
    assert not (set(map(tuple, plain.walls.reshape(-1, 4).tolist()))
                - set(map(tuple, curved.walls.reshape(-1, 4).tolist())))  # arcs only added
    assert_solvable(curved)


@pytest.mark.parametrize("kwargs, parameter", [
    ({"cols": 0}, "cols"), ({"rows": 51}, "rows"), ({"cols": 1, "rows": 1}, "cols"),
    ({"cell_mm": 99.0}, "cell_mm"), ({"cell_mm": float("nan")}, "cell_mm"),
    ({"seed": -1}, "seed"), ({"loops": 1.5}, "loops"), ({"rooms": 7}, "rooms"),
    ({"cols": 2.5}, "cols"), ({"name": ""}, "name"),
])
def test_bad_parameters_are_named(kwargs: dict, parameter: str) -> None:
    args = {"cols": 4, "rows": 3, "cell_mm": 150.0, "seed": 0} | kwargs
    with pytest.raises(ValueError, match=f"^{parameter}: expected"):
        make_maze(args.pop("cols"), args.pop("rows"), args.pop("cell_mm"), args.pop("seed"),
                  **args)


# ------------------------------------------------------------------ driving
@pytest.fixture(scope="module")
def wall_follower():
    return resolve_controller("wall_follower")


@pytest.mark.parametrize("cell, seed, curved", [
    (120, 0, False), (160, 3, True), (200, 1, False), (140, 5, True),
])
def test_wall_follower_reaches_the_goal(wall_follower, cell: float, seed: int,
                                        curved: bool) -> None:
    world = make_maze(5, 4, cell, seed, curved=curved)
    trace = simulate(world, wall_follower, steps=5000, seed=0)
    assert trace.reached_goal and trace.checkpoints == world.n_checkpoints


# ------------------------------------------------------------------ suites
def test_named_suites() -> None:
    assert {"train", "heldout", "loops"} <= set(SUITES)
    train, held = SUITES["train"], SUITES["heldout"]
    assert (train.seeds, train.cols, train.rows, train.cell_mm) == (
        (1000, 1015), (3, 5), (3, 4), (120, 260))
    assert (held.seeds, held.cols, held.rows, held.cell_mm) == (
        (0, 19), (4, 6), (3, 5), (120, 260))
    assert train.loops == held.loops == 0 and SUITES["loops"].loops > 0
    assert train.seeds[1] < held.seeds[0] or held.seeds[1] < train.seeds[0]
    tw, hw = train.worlds(), held.worlds()
    assert len(tw) == 16 and len(hw) == 20
    walls = {w.walls.tobytes() for w in tw}
    assert not walls & {w.walls.tobytes() for w in hw}
    assert not {w.name for w in tw} & {w.name for w in hw}
    for w in tw[:3] + hw[:3] + load_suite("loops")[:2]:
        assert_solvable(w)
    x0, y0, x1, y1 = hw[0].bounds_mm()
    cols, rows, cell = held.sizes(0)
    assert (x1 - x0, y1 - y0) == (cols * cell, rows * cell) and 120 <= cell <= 260


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 50), st.integers(0, 50), st.integers(1, 5), st.integers(0, 4),
       st.integers(1, 4), st.integers(0, 3), st.floats(100, 500).map(lambda x: round(x, 2)),
       st.floats(0, 200).map(lambda x: round(x, 3)), st.sampled_from([0.0, 0.25, 1.0]),
       st.booleans())
def test_spec_round_trip(s0, ds, c0, dc, r0, dr, cell, dcell, loops, curved) -> None:
    assume(c0 * r0 >= 2)
    suite = MazeSuite(seeds=(s0, s0 + ds), cols=(c0, c0 + dc), rows=(r0, r0 + dr),
                      cell_mm=(cell, cell + dcell), loops=loops,
                      rooms=min(1, max_rooms(c0, r0)), curved=curved)
    assert MazeSuite.parse(suite.spec()) == suite
    assert is_suite(suite.spec())


def test_spec_grammar() -> None:
    spec = "seeds=0-19,cols=4-6,rows=3-5,cell=120-260,loops=0.1"
    suite = MazeSuite.parse(spec)
    assert suite.spec() == spec and suite.loops == 0.1 and suite.rooms == 0
    assert MazeSuite.parse(" seeds = 3 , cols=4, rows=2-3, cell=150.5, curved=yes") == MazeSuite(
        seeds=(3, 3), cols=(4, 4), rows=(2, 3), cell_mm=(150.5, 150.5), curved=True)
    for name, suite in SUITES.items():
        assert MazeSuite.parse(suite.spec()) == suite and is_suite(name)
    assert not is_suite("training") and not is_suite("maze.json")


@pytest.mark.parametrize("spec, message", [
    ("cell=5-x", "suite spec 'cell=5-x': cell: expected MIN-MAX in mm, got '5-x'"),
    ("seeds=0-3,cols=4,rows=3", "cell: expected a value"),
    ("seeds=a,cols=4,rows=3,cell=150", "seeds: expected MIN-MAX whole numbers, got 'a'"),
    ("seeds=0,cols=4,rows=3,cell=150,colour=red", "colour: expected KEY=VALUE"),
    ("seeds=0,cols=4,rows=3,cell=150,cols=5", "cols: expected each key once"),
    ("seeds=0,cols=4,rows=3,cell=50-150", "cell: expected 100..1000 mm"),
    ("seeds=5-1,cols=4,rows=3,cell=150", "seeds: expected MIN <= MAX"),
    ("seeds=0,cols=3,rows=3,cell=150,rooms=2", "rooms: expected 0..1"),
    ("seeds=0,cols=3,rows=3,cell=150,loops=2", "loops: expected a share 0..1"),
    ("seeds=0,cols=3,rows=3,cell=150,curved=maybe", "curved: expected true or false"),
])
def test_bad_spec_names_the_key(spec: str, message: str) -> None:
    with pytest.raises(ValueError) as info:
        MazeSuite.parse(spec)
    assert message in str(info.value) and str(info.value).startswith(f"suite spec {spec!r}: ")
    assert not is_suite(spec)


def test_load_worlds_mixes_files_names_and_suites(tmp_path: Path) -> None:
    path = save_world(make_maze(3, 3, 150, 1), tmp_path / "one.json")
    got = load_worlds([str(path), "corridor", "seeds=4-6,cols=2-3,rows=2,cell=120", "train"])
    assert [w.name for w in got[:2]] == ["maze-3x3-150mm-s1", "corridor"]
    assert [w.name.split("-s")[1] for w in got[2:5]] == ["4", "5", "6"]
    assert len(got) == 5 + 16
    with pytest.raises(ValueError, match="cell: expected MIN-MAX"):
        load_worlds(["seeds=0,cols=3,rows=3,cell=x"])
    with pytest.raises(ValueError, match="no such file"):
        load_worlds([str(tmp_path / "none.json")])


# ------------------------------------------------------------------ command line
def test_cli_writes_a_loadable_world(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out, png = tmp_path / "maze.json", tmp_path / "maze.png"
    assert cli.main(["--cols", "6", "--rows", "4", "--cell-mm", "150", "--seed", "3",
                     "--out", str(out), "--loops", "0.2", "--rooms", "1", "--curved",
                     "--png", str(png)]) == 0
    world = load_world(out)
    assert world_to_dict(world) == maze_dict(6, 4, 150, 3, loops=0.2, rooms=1, curved=True)
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert str(out) in capsys.readouterr().out
    assert cli.main(["--suite", "seeds=0-2,cols=2-3,rows=2,cell=120-130",
                     "--out-dir", str(tmp_path / "s")]) == 0
    files = sorted((tmp_path / "s").glob("*.json"))
    assert len(files) == 3 and all(load_world(f) for f in files)


@pytest.mark.parametrize("argv, option", [
    (["--cols", "0", "--rows", "4", "--cell-mm", "150", "--out", "x.json"], "--cols"),
    (["--cols", "x", "--rows", "4", "--cell-mm", "150", "--out", "x.json"], "--cols"),
    (["--cols", "4", "--rows", "4", "--cell-mm", "60", "--out", "x.json"], "--cell-mm"),
    (["--cols", "4", "--rows", "4", "--cell-mm", "150", "--out", "x.json", "--rooms", "9"],
     "--rooms"),
    (["--cols", "4", "--rows", "4", "--cell-mm", "150", "--out", "x.json", "--loops", "-1"],
     "--loops"),
    (["--cols", "4", "--rows", "4", "--cell-mm", "150"], "--out"),
    (["--rows", "4", "--cell-mm", "150", "--out", "x.json"], "--cols"),
    (["--suite", "seeds=0,cols=3,rows=3,cell=5-x", "--out-dir", "d"], "--suite"),
    (["--suite", "nonesuch", "--out-dir", "d"], "--suite"),
    (["--suite", "train"], "--out-dir"),
    (["--suite", "train", "--out-dir", "d", "--cols", "3"], "--cols"),
])
def test_cli_bad_arguments(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                           capsys: pytest.CaptureFixture, argv: list[str],
                           option: str) -> None:
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    # khepsim.options.OneLineParser: "python -m khepsim.make_maze: error: argument ..."
    assert err.count("\n") == 0 and f"error: argument {option}" in err
    assert not list(tmp_path.iterdir())  # nothing written
