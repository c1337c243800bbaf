"""World files: the shipped worlds are valid and drivable, bad files give clear errors."""

from __future__ import annotations

import json
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import support  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from scipy import ndimage  # noqa: E402
from support import distance_ahead_mm  # noqa: E402

import worlds  # noqa: E402
from khepsim import Khepera, show, simulate  # noqa: E402
from khepsim.robot import KHEPERA_RADIUS_MM  # noqa: E402
from khepsim.world import World  # noqa: E402
from khepsim.worldfile import (  # noqa: E402
    WorldError,
    check_world_file,
    load_world,
    save_world,
    world_from_dict,
    world_to_dict,
)
from khepsim.worldplot import draw_world  # noqa: E402

SHIPPED = ["training", "training_hard", "new1", "new2", "arena", "corridor", "corridor_narrow",
           "corner", "corner_narrow"]


# ------------------------------------------------------------------ drivability
def _near_segments(xs: np.ndarray, ys: np.ndarray, segs: np.ndarray, dist: float) -> np.ndarray:
    """Boolean grid: cell centres closer than ``dist`` mm to any of the segments."""
    mask = np.zeros((len(ys), len(xs)), dtype=bool)
    for (ax_, ay), (bx, by) in segs:
        # only the cells in the segment's padded bounding box can be near it
        i0, i1 = np.searchsorted(xs, [min(ax_, bx) - dist, max(ax_, bx) + dist])
        j0, j1 = np.searchsorted(ys, [min(ay, by) - dist, max(ay, by) + dist])
        if i0 >= i1 or j0 >= j1:
            continue
        gx, gy = np.meshgrid(xs[i0:i1], ys[j0:j1])
        dx, dy = bx - ax_, by - ay
        t = np.clip(((gx - ax_) * dx + (gy - ay) * dy) / max(dx * dx + dy * dy, 1e-12), 0, 1)
        d = np.hypot(gx - (ax_ + t * dx), gy - (ay + t * dy))
        mask[j0:j1, i0:i1] |= d < dist
    return mask


def drivable(world: World, *, grid_mm: float = 5.0, clearance_mm: float = 30.0,
             gates_separate: bool = True) -> None:
    """Assert that a robot centre can get from the start through every gate, in order, to
    the goal, keeping ``clearance_mm`` from every wall (so no gap on the route is narrower
    than about 2 x clearance).

    Breadth-first search is done by connected-component labelling of the free cells of a
    ``grid_mm`` raster. With ``gates_separate`` it also checks that each gate cannot be
    bypassed: with gate i closed, gate i+1 and the goal are unreachable from the start.
    """
    x0, y0, x1, y1 = world.bounds_mm()
    xs = np.arange(x0 - grid_mm, x1 + 2 * grid_mm, grid_mm)
    ys = np.arange(y0 - grid_mm, y1 + 2 * grid_mm, grid_mm)
    blocked = _near_segments(xs, ys, world.walls, clearance_mm)
    gate_cells = [_near_segments(xs, ys, g[None], grid_mm * 0.75) for g in world.gates]
    gx, gy = np.meshgrid(xs, ys)
    goal = world.goal
    goal_cells = np.hypot(gx - goal.x_mm, gy - goal.y_mm) <= goal.radius_mm
    s = world.start
    sj, si = int(np.argmin(abs(ys - s.y_mm))), int(np.argmin(abs(xs - s.x_mm)))

    def reach(block: np.ndarray) -> np.ndarray:
        labels, _ = ndimage.label(~block)  # 4-connected flood fill = BFS reachability
        assert labels[sj, si] != 0, f"{world.name}: start cell blocked"
        return labels == labels[sj, si]

    reached = reach(blocked)
    targets = gate_cells + [goal_cells]
    for k, cells in enumerate(targets):
        what = f"gate {k + 1}" if k < len(gate_cells) else "the goal"
        assert (reached & cells).any(), f"{world.name}: {what} unreachable"
    if not gates_separate:
        return
    for k, gate in enumerate(gate_cells):
        closed = reach(blocked | _near_segments(xs, ys, world.gates[k][None], grid_mm))
        for later in targets[k + 1:]:
            assert not (closed & later & ~gate).any(), (
                f"{world.name}: gate {k + 1} can be bypassed")


# ------------------------------------------------------------------ shipped worlds
@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_world_loads_and_is_drivable(name: str) -> None:
    w = load_world(worlds.path(name))
    assert w.name == name and len(w.gates) >= 1
    assert check_world_file(worlds.path(name)) == []
    drivable(w)


@pytest.mark.parametrize("name", ["training", "new1", "new2"])
def test_maze_worlds_have_paper_features(name: str) -> None:
    w = load_world(worlds.path(name))
    x0, y0, x1, y1 = w.bounds_mm()
    assert 1200 <= max(x1 - x0, y1 - y0) <= 2000
    # the start faces a dead end 80-120 mm ahead: cast a ray along the heading
    assert 80 <= distance_ahead_mm(w) <= 120
    spacing = np.linalg.norm(np.diff(w.gates.mean(axis=1), axis=0), axis=1)
    assert len(w.gates) >= 8 and spacing.max() < 450
    width = np.linalg.norm(w.gates[:, 0] - w.gates[:, 1], axis=1)
    assert np.all((width >= 110) & (width <= 150))  # gates span the corridor wall to wall
    pieces = np.bincount(w.wall_ids)
    assert (pieces >= 8).sum() >= 4  # curved corridors: both walls as polylines, 2+ curves


def test_path_lists_available_names() -> None:
    assert worlds.path("training").name == "training.json"
    with pytest.raises(FileNotFoundError, match="available: .*training"):
        worlds.path("nosuch")


# ------------------------------------------------------------------ bad input
def _good() -> dict:
    return json.loads(worlds.path("corridor").read_text())


def _write(tmp_path: Path, data: dict | str, name: str = "bad.json") -> Path:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else json.dumps(data))
    return p


def _error(p: Path) -> WorldError:
    with pytest.raises(WorldError) as info:
        load_world(p)
    err = info.value
    assert str(p) in str(err) and err.path == p
    assert err.problems and err.problems[0].json_path == err.json_path
    return err


def test_missing_field(tmp_path: Path) -> None:
    d = _good()
    del d["goal"]
    err = _error(_write(tmp_path, d))
    assert err.json_path == "$.goal" and "$.goal: expected a field 'goal'" in str(err)
    d = _good()
    del d["start"]["heading_deg"]
    assert _error(_write(tmp_path, d)).json_path == "$.start.heading_deg"


def test_wrong_type(tmp_path: Path) -> None:
    d = _good()
    d["start"]["x"] = "abc"
    err = _error(_write(tmp_path, d))
    assert err.json_path == "$.start.x" and "expected a number" in str(err)
    d = _good()
    d["walls"][1] = {"segment": [[0, 0], "oops"]}
    assert _error(_write(tmp_path, d)).json_path == "$.walls[1].segment[1]"


def test_unknown_field_and_unknown_wall_kind(tmp_path: Path) -> None:
    d = _good()
    d["goal"]["radius_mm"] = 5
    assert _error(_write(tmp_path, d)).json_path == "$.goal.radius_mm"
    d = _good()
    d["walls"][3] = {"circle": [0, 0]}
    err = _error(_write(tmp_path, d))
    assert err.json_path == "$.walls[3]" and "'segment', 'polyline' or 'box'" in err.expected


def test_zero_length_wall(tmp_path: Path) -> None:
    d = _good()
    d["walls"][2] = {"segment": [[5, 5], [5, 5]]}
    p = _write(tmp_path, d)
    err = _error(p)
    assert str(err) == (f"{p}: $.walls[2].segment: expected two distinct points, got a "
                        "zero-length segment")
    d = _good()
    d["walls"].append({"polyline": [[0, 0], [10, 0], [10, 0]]})
    assert _error(_write(tmp_path, d)).json_path == "$.walls[4].polyline[2]"


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_number(tmp_path: Path, token: str) -> None:
    text = json.dumps(_good()).replace('"y": 65, "heading_deg"', f'"y": {token}, "heading_deg"')
    assert token in text
    err = _error(_write(tmp_path, text))
    assert err.json_path == "$.start.y" and "finite" in err.expected


def test_start_inside_or_touching_a_wall(tmp_path: Path) -> None:
    d = _good()
    d["start"]["y"] = 20  # 20 mm from the wall at y = 0: the Khepera's body overlaps it
    assert KHEPERA_RADIUS_MM == Khepera().radius_mm == 27.5
    err = _error(_write(tmp_path, d))
    assert err.json_path == "$.start" and "$.walls[2]" in err.got
    d["start"]["y"] = 28  # touching within the 1 mm margin
    assert _error(_write(tmp_path, d)).json_path == "$.start"


def test_start_is_checked_for_the_robot_that_drives(tmp_path: Path) -> None:
    """A start with room for the 27.5 mm Khepera is refused for a 30 mm body, both when
    the file is loaded for that robot and when a World checked for the default is driven."""
    d = _good()
    d["start"]["y"] = 29.5  # 29.5 mm from the wall at y = 0: 27.5 + 1 fits, 30 + 1 does not
    p = _write(tmp_path, d, "near.json")
    big = Khepera(radius_mm=30.0)
    world = load_world(p)  # checked for the default Khepera
    assert load_world(p, robot=Khepera()).start == world.start
    with pytest.raises(WorldError) as info:
        load_world(p, robot=big)
    assert info.value.json_path == "$.start" and "body radius 30 mm" in info.value.expected
    assert [q.json_path for q in check_world_file(p, robot=big)] == ["$.start"]
    with pytest.raises(WorldError, match=r"\$\.start"):
        world_from_dict(d, robot=big)
    with pytest.raises(WorldError, match=r"\$\.start"):
        save_world(world, tmp_path / "copy.json", robot=big)
    assert not (tmp_path / "copy.json").exists()
    still = lambda r: (0.0, 0.0)  # noqa: E731
    simulate(world, still, steps=1, noise=False)  # fine for the body it was checked for
    with pytest.raises(WorldError, match="at least 30 mm") as info:
        simulate(world, still, steps=1, noise=False, robot=big)
    assert info.value.json_path == "$.start" and str(p) in str(info.value)
    with pytest.raises(ValueError, match="start pose of robot 0"):
        simulate(world, still, steps=1, noise=False, start=np.array([100.0, 20.0, 0.0]))
    from evolution.evaluator import Evaluator
    from khepsim import SimulationSettings

    with pytest.raises(WorldError, match=r"\$\.start"):
        Evaluator(p, SimulationSettings(steps=1, robot=big))


def test_goal_and_gate_outside_bounds(tmp_path: Path) -> None:
    d = _good()
    d["goal"]["x"] = 1500
    err = _error(_write(tmp_path, d))
    assert err.json_path == "$.goal" and "bounding box" in err.expected
    d = _good()
    d["checkpoints"][1]["to"] = [700, -50]
    assert _error(_write(tmp_path, d)).json_path == "$.checkpoints[1].to"


def test_invalid_json_reports_line_and_column(tmp_path: Path) -> None:
    p = _write(tmp_path, '{\n  "name": "x",\n  "walls": [,]\n}\n')
    err = _error(p)
    assert (err.line, err.column) == (3, 13)
    assert str(err).startswith(f"{p}:3:13: expected valid JSON")


def test_missing_file(tmp_path: Path) -> None:
    p = tmp_path / "nowhere.json"
    err = _error(p)
    assert "no such file" in str(err)


def test_check_collects_every_problem(tmp_path: Path) -> None:
    d = _good()
    d["walls"][2] = {"segment": [[5, 5], [5, 5]]}
    d["start"]["x"] = "abc"
    d["goal"]["radius"] = -1
    del d["name"]
    probs = check_world_file(_write(tmp_path, d))
    assert {p.json_path for p in probs} == {
        "$.name", "$.walls[2].segment", "$.start.x", "$.goal.radius"}
    with pytest.raises(WorldError) as info:
        world_from_dict(d, source="mine.json")
    assert len(info.value.problems) == 4 and str(info.value).startswith("mine.json: $.")


def test_duplicate_keys_are_reported(tmp_path: Path) -> None:
    text = json.dumps(_good())[:-1] + ', "name": "again"}'
    assert _error(_write(tmp_path, text)).json_path == "$.name"


json_values = support.json_values(support.json_leaves(text_size=5), max_leaves=20)


@settings(max_examples=200, deadline=None)
@given(json_values)
def test_garbage_never_escapes_as_other_errors(value: object) -> None:
    try:
        world_from_dict(value)
    except WorldError as err:
        assert err.problems and str(err).startswith("<dict>: ")


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(["walls", "start", "checkpoints", "goal", "name"]), st.data())
def test_garbage_inside_a_valid_world(key: str, data: st.DataObject) -> None:
    d = _good()
    target = d[key]
    if isinstance(target, dict) and target:
        target[data.draw(st.sampled_from(sorted(target)))] = data.draw(json_values)
    elif isinstance(target, list) and target:
        target[data.draw(st.integers(0, len(target) - 1))] = data.draw(json_values)
    else:
        d[key] = data.draw(json_values)
    try:
        world_from_dict(d)
    except WorldError:
        pass


@settings(max_examples=100, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.text(max_size=60) | st.binary(max_size=60))
def test_garbage_files(tmp_path: Path, content: str | bytes) -> None:
    p = tmp_path / "garbage.json"
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content, encoding="utf-8")
    assert isinstance(check_world_file(p), list)
    with pytest.raises(WorldError):
        load_world(p)


# ------------------------------------------------------------------ round trip and save
def _same(a: World, b: World) -> None:
    assert a.name == b.name and a.description == b.description
    np.testing.assert_array_equal(a.walls, b.walls)
    np.testing.assert_array_equal(a.wall_ids, b.wall_ids)
    np.testing.assert_array_equal(a.gates, b.gates)
    assert a.start == b.start and a.goal == b.goal


@pytest.mark.parametrize("name", SHIPPED)
def test_round_trip(name: str) -> None:
    w = load_world(worlds.path(name))
    _same(w, world_from_dict(world_to_dict(w)))


def test_round_trip_of_boxes() -> None:
    d = _good()
    d["walls"].append({"box": {"center": [600, 65], "size": [20, 30], "angle_deg": 30}})
    d["start"]["x"] = 300
    w = world_from_dict(d)
    assert len(w.walls) == 8 and list(w.wall_ids[-4:]) == [4] * 4
    _same(w, world_from_dict(world_to_dict(w)))


def test_save_world_is_atomic(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    w = load_world(worlds.path("training"))
    out = tmp_path / "copy.json"
    save_world(w, out)
    assert os.listdir(tmp_path) == ["copy.json"]
    _same(w, load_world(out))
    before = out.read_bytes()

    def fail(*_: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        save_world(load_world(worlds.path("corner")), out)
    assert os.listdir(tmp_path) == ["copy.json"] and out.read_bytes() == before


def test_save_refuses_an_invalid_world(tmp_path: Path) -> None:
    w = load_world(worlds.path("corridor"))
    bad = World(name=w.name, walls=w.walls, start=type(w.start)(5.0, 5.0, 0.0),
                gates=w.gates, goal=w.goal)
    with pytest.raises(WorldError, match=r"\$\.start"):
        save_world(bad, tmp_path / "bad.json")
    assert os.listdir(tmp_path) == []


# ------------------------------------------------------------------ drawing and viewer
def test_draw_world() -> None:
    fig, ax = plt.subplots()
    draw_world(ax, load_world(worlds.path("training")), indices=True, grid_mm=100)
    texts = [t.get_text() for t in ax.texts]
    assert "1" in texts and "0" in texts and ax.get_aspect() == 1.0
    assert ax.get_xlabel() == "x (mm)"
    plt.close(fig)


def test_show_valid_world(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "w.png"
    assert show.main([str(worlds.path("corner")), "--out", str(out), "--grid-mm", "50"]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith("corner:") and "gates" in line and out.stat().st_size > 1000


def test_show_lists_every_problem(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = _good()
    d["walls"][2] = {"segment": [[5, 5], [5, 5]]}
    d["goal"]["radius"] = 0
    p = _write(tmp_path, d)
    assert show.main([str(p), "--out", str(tmp_path / "w.png")]) == 2
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2 and all(ln.startswith(f"{p}: $.") for ln in lines)
    assert show.main([str(tmp_path / "missing.json")]) == 2
    assert "no such file" in capsys.readouterr().out


def test_shipped_worlds_are_found_by_name_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert load_world("training").name == "training"
    assert load_world("worlds/new1.json").name == "new1"
    with pytest.raises(WorldError, match="no_such_world"):
        load_world("no_such_world")
    (tmp_path / "worlds").mkdir()
    local = world_to_dict(load_world("corner"))
    local["name"] = "my corner"
    (tmp_path / "worlds" / "corner.json").write_text(json.dumps(local))
    assert load_world("worlds/corner.json").name == "my corner"  # a real file wins
