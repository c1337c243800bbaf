"""Micromouse maze import: contest files import and are drivable; bad files are located."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import worlds
from khepsim import import_maze
from khepsim.micromouse import MicromouseError, from_micromouse
from khepsim.worldfile import load_world, world_from_dict

try:
    from test_worlds import drivable
except ImportError:  # tests/ made a package
    from tests.test_worlds import drivable


# Shipped with the project (worlds/micromouse/README.md: source and licence), so these
# tests run in every checkout and never skip for missing data.
MAZE_FILES = worlds.micromouse_mazes()
SHIPPED_MAZES = ["50", "AAMC15Maze", "UK-techfest-2022-a", "alljapan-001-1980",
                 "maze-train-10x5-a", "minimaze", "noloop2", "test-zigzag-a",
                 "training-8x8-test1"]


def test_the_contest_mazes_are_shipped() -> None:
    assert sorted(p.stem for p in MAZE_FILES) == sorted(SHIPPED_MAZES)
    assert (worlds.MICROMOUSE_FOLDER / "README.md").is_file()
    # maze text files are not world files: the shipped world names are the JSON ones
    assert not set(SHIPPED_MAZES) & set(worlds.names())
    with pytest.raises(FileNotFoundError):
        worlds.path("AAMC15Maze")
    assert worlds.resolve("minimaze") == Path("minimaze")  # not found: for the loader to report


@pytest.mark.parametrize("path", MAZE_FILES, ids=lambda p: p.stem)
def test_contest_maze_imports_and_is_drivable(path: Path) -> None:
    lines = path.read_text().splitlines()
    w = from_micromouse(path, default_markers="S" not in "".join(lines))
    assert w.name == path.stem and len(w.gates) >= 1
    assert (w.start.x_mm % 180, w.start.y_mm % 180) == (90.0, 90.0)  # a cell centre
    cols, rows = (len(lines[0]) - 1) // 4, (len(lines) - 1) // 2
    assert w.bounds_mm() == (-6.0, -6.0, cols * 180 + 6.0, rows * 180 + 6.0)
    drivable(w, gates_separate=False)  # mazes with loops let a gate be walked round


def test_unmarked_maze_needs_default_markers() -> None:
    unmarked = [p for p in MAZE_FILES if "S" not in p.read_text()]
    assert unmarked, "the shipped training mazes mark no start"
    with pytest.raises(MicromouseError, match="no start") as info:
        from_micromouse(unmarked[0])
    assert info.value.line is None and str(unmarked[0]) in str(info.value)


SNAKE = """\
o---o---o---o
| G         |
o---o---o   o
|           |
o   o---o---o
| S         |
o---o---o---o
"""


def _boxes(*boxes: tuple[float, float, float, float]) -> np.ndarray:
    d = {"name": "x", "walls": [{"box": {"center": [cx, cy], "size": [w, h]}}
                                for cx, cy, w, h in boxes],
         "start": {"x": 90, "y": 90, "heading_deg": 0}, "goal": {"x": 90, "y": 90, "radius": 1}}
    return world_from_dict(d).walls


def test_tiny_maze_exactly(tmp_path: Path) -> None:
    p = tmp_path / "snake.txt"
    p.write_text(SNAKE)
    w = from_micromouse(p)
    # runs of wall pieces, one box each: horizontal top to bottom, then vertical
    expected = _boxes((270, 540, 552, 12), (180, 360, 372, 12), (360, 180, 372, 12),
                      (270, 0, 552, 12), (0, 270, 12, 552), (540, 270, 12, 552))
    np.testing.assert_allclose(w.walls, expected)
    assert list(w.wall_ids) == [i for i in range(6) for _ in range(4)]
    assert (w.start.x_mm, w.start.y_mm, w.start.heading_deg) == (90, 90, 90)  # north
    assert (w.goal.x_mm, w.goal.y_mm, w.goal.radius_mm) == (90, 450, 72)
    # route (0,0) (1,0) (1,1) (1,2) (2,2) (2,1) (2,0)=G: one gate, at the 3rd boundary,
    # from the face of post (2, 1) to the face of post (2, 2)
    np.testing.assert_allclose(w.gates, [[[360, 186], [360, 354]]])


def test_two_by_two_goal_centroid(tmp_path: Path) -> None:
    p = tmp_path / "open.txt"
    p.write_text("o---o---o---o\n| G   G     |\no   o   o   o\n| G   G     |\n"
                 "o   o   o   o\n| S         |\no---o---o---o\n")
    w = from_micromouse(p, cell_mm=200, wall_mm=10)
    assert (w.goal.x_mm, w.goal.y_mm, w.goal.radius_mm) == (200, 400, 80)
    assert w.start.heading_deg == 90
    assert len(w.walls) == 16  # the outline only: posts without walls are left out


def test_import_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src, out = tmp_path / "snake.txt", tmp_path / "snake.json"
    src.write_text(SNAKE)
    assert import_maze.main([str(src), "--out", str(out), "--cell-mm", "180"]) == 0
    assert load_world(out).name == "snake" and json.loads(out.read_text())["checkpoints"]
    bad = tmp_path / "bad.txt"
    bad.write_text(SNAKE.replace("o---o---o   o", "o---o---    o"))
    assert import_maze.main([str(bad), "--out", str(tmp_path / "b.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{bad}:3:9: missing post" in err
    assert not (tmp_path / "b.json").exists()


@pytest.mark.parametrize("text, line, col, what", [
    (SNAKE.replace("|           |", "|           | "), 4, 14, "ragged"),
    (SNAKE.replace("|           |", "|          |"), 4, 13, "ragged"),
    (SNAKE.replace("o   o---o---o", "o   o---*---o"), 5, 9, "missing post"),
    (SNAKE.replace("o   o---o---o", "o   o-- o---o"), 5, 6, "horizontal wall"),
    (SNAKE.replace("| S", "# S"), 6, 1, "vertical wall"),
    (SNAKE.replace("| G ", "| X "), 2, 3, "inside a cell"),
    (SNAKE.replace("| G         |", "| G          "), 2, 13, "outer wall"),
    (SNAKE.replace("o---o---o---o\n| G", "o---o   o---o\n| G"), 1, 6, "outer wall"),
    (SNAKE.replace("G  ", "S  "), 6, 3, "one start"),
    (SNAKE.replace("o---o---o   o", "o---o---o---o"), 2, 3, "goal unreachable"),
    ("", 1, 1, "empty"),
    ("o---o--o\n", 1, 9, "4 x cells"),
    ("o---o\n|   |\n", 3, 1, "end with a row of posts"),
])
def test_malformed_file_is_located(tmp_path: Path, text: str, line: int, col: int,
                                   what: str) -> None:
    p = tmp_path / "bad.txt"
    p.write_text(text)
    with pytest.raises(MicromouseError, match=what) as info:
        from_micromouse(p)
    err = info.value
    assert (err.line, err.column) == (line, col)
    assert str(err).startswith(f"{p}:{line}:{col}: ")


@pytest.mark.parametrize("text, what", [
    (SNAKE.replace("S", " "), "no start"),
    (SNAKE.replace("G", " "), "no goal"),
])
def test_missing_markers(tmp_path: Path, text: str, what: str) -> None:
    p = tmp_path / "bad.txt"
    p.write_text(text)
    with pytest.raises(MicromouseError, match=what) as info:
        from_micromouse(p)
    assert info.value.line is None and str(info.value).startswith(f"{p}: ")
    w = from_micromouse(p, default_markers=True)
    if what == "no goal":  # the reachable cell farthest from S: the old goal, 6 steps
        assert (w.goal.x_mm, w.goal.y_mm) == (90, 450)
    else:
        assert (w.start.x_mm, w.start.y_mm) == (90, 90)


def test_missing_file_and_bad_sizes(tmp_path: Path) -> None:
    with pytest.raises(MicromouseError, match="no such file"):
        from_micromouse(tmp_path / "none.txt")
    p = tmp_path / "snake.txt"
    p.write_text(SNAKE)
    with pytest.raises(ValueError, match="no room"):
        from_micromouse(p, cell_mm=60)
