"""Maze suites: named, reproducible families of generated mazes (`MazeSuite`, ``SUITES``;
spec strings like ``"seeds=0-19,cols=4-6,rows=3-5,cell=120-260,loops=0.1"``), and
`load_worlds`, which mixes world files, shipped world names and suites wherever a list
of worlds is asked for. The mazes themselves are `khepsim.mazes.make_maze`'s. See
docs/mazes.md.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from khepsim.mazes import (
    MazeParameterError,
    check_parameters,
    make_maze,
)
from khepsim.world import World
from khepsim.worldfile import load_world

#: A suite is built in memory at once: a typo such as seeds=0-99999999 must not hang.
MAX_SUITE_WORLDS = 10_000
_SUITE_TAG = 0x6D617A65  # keeps the size draws' stream apart from the maze's own
_INT = r"\d+"
_NUM = r"\d+(?:\.\d*)?|\.\d+"
_KEYS = ("seeds", "cols", "rows", "cell", "loops", "rooms", "curved")


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def _range(text: str, num: str) -> tuple[str, str] | None:
    m = re.fullmatch(rf"\s*({num})\s*(?:-\s*({num})\s*)?", text)
    return (m[1], m[2] or m[1]) if m else None


@dataclass(frozen=True)
class MazeSuite:
    """A named family of generated mazes: one world per seed in ``seeds`` (inclusive), each
    world's cols, rows and cell width (whole mm) drawn from its seed within the ranges
    (inclusive; ``cell_mm`` in mm)."""

    seeds: tuple[int, int]
    cols: tuple[int, int]
    rows: tuple[int, int]
    cell_mm: tuple[float, float]
    loops: float = 0.0
    rooms: int = 0
    curved: bool = False

    def __post_init__(self) -> None:
        # one representation per value, so equal suites compare and hash equal
        for key, conv in (("seeds", int), ("cols", int), ("rows", int), ("cell_mm", float)):
            object.__setattr__(self, key, tuple(conv(v) for v in getattr(self, key)))
        object.__setattr__(self, "loops", float(self.loops))
        for key, (lo, hi) in (("seeds", self.seeds), ("cols", self.cols),
                              ("rows", self.rows), ("cell_mm", self.cell_mm)):
            if lo > hi:
                raise MazeParameterError(key, f"expected MIN <= MAX, got {lo}-{hi}")
        if self.seeds[1] - self.seeds[0] + 1 > MAX_SUITE_WORLDS:
            raise MazeParameterError("seeds", f"expected at most {MAX_SUITE_WORLDS} worlds, got "
                                              f"{self.seeds[0]}-{self.seeds[1]}")
        # both ends of every range must make valid mazes; rooms must fit the smallest
        for seed in self.seeds:
            check_parameters(self.cols[0], self.rows[0], self.cell_mm[0], seed, self.loops,
                   self.rooms, None)
            check_parameters(self.cols[1], self.rows[1], self.cell_mm[1], seed, self.loops, 0, None)

    def sizes(self, seed: int) -> tuple[int, int, float]:
        """(cols, rows, cell_mm) of the world for ``seed``."""
        rng = np.random.default_rng([seed, _SUITE_TAG])
        cols = int(rng.integers(self.cols[0], self.cols[1] + 1))
        rows = int(rng.integers(self.rows[0], self.rows[1] + 1))
        cell = float(self.cell_mm[0]) + int(rng.integers(
            int(self.cell_mm[1] - self.cell_mm[0]) + 1))  # whole mm above the minimum
        return cols, rows, cell

    def worlds(self) -> list[World]:
        """One world per seed, in seed order."""
        return [make_maze(*self.sizes(s), s, loops=self.loops, rooms=self.rooms,
                          curved=self.curved) for s in range(self.seeds[0], self.seeds[1] + 1)]

    def spec(self) -> str:
        """The spec string `parse` reads back to this suite."""
        out = [f"seeds={self.seeds[0]}-{self.seeds[1]}", f"cols={self.cols[0]}-{self.cols[1]}",
               f"rows={self.rows[0]}-{self.rows[1]}",
               f"cell={_fmt(self.cell_mm[0])}-{_fmt(self.cell_mm[1])}"]
        out += [f"loops={_fmt(self.loops)}"] if self.loops else []
        out += [f"rooms={self.rooms}"] if self.rooms else []
        return ",".join(out + (["curved=true"] if self.curved else []))

    @classmethod
    def parse(cls, spec: str) -> MazeSuite:
        """A suite from ``"seeds=0-19,cols=4-6,rows=3-5,cell=120-260[,loops=0.1][,rooms=1]
        [,curved=true]"``; a range ``A-B`` may be one number ``A``.

        Raises:
            ValueError: naming the spec, the key and what was expected.
        """
        def bad(key: str, expected: str, got: str) -> ValueError:
            return ValueError(f"suite spec {spec!r}: {key}: expected {expected}, got {got!r}")

        got: dict[str, str] = {}
        for item in spec.split(","):
            key, eq, value = (s.strip() for s in item.partition("="))
            if key not in _KEYS or not eq:
                raise bad(key or item, f"KEY=VALUE with KEY one of {', '.join(_KEYS)}", item)
            if key in got:
                raise bad(key, "each key once", item)
            got[key] = value
        kw: dict = {}
        for key, num, what in (("seeds", _INT, "MIN-MAX whole numbers"),
                               ("cols", _INT, "MIN-MAX cells"), ("rows", _INT, "MIN-MAX cells"),
                               ("cell", _NUM, "MIN-MAX in mm")):
            if key not in got:
                continue
            pair = _range(got[key], num)
            if pair is None:
                raise bad(key, what, got[key])
            conv = float if key == "cell" else int
            kw["cell_mm" if key == "cell" else key] = (conv(pair[0]), conv(pair[1]))
        if "loops" in got:
            if not re.fullmatch(_NUM, got["loops"]):
                raise bad("loops", "a share 0..1", got["loops"])
            kw["loops"] = float(got["loops"])
        if "rooms" in got:
            if not re.fullmatch(_INT, got["rooms"]):
                raise bad("rooms", "a whole number of rooms", got["rooms"])
            kw["rooms"] = int(got["rooms"])
        if "curved" in got:
            flag = got["curved"].lower()
            if flag not in ("true", "false", "1", "0", "yes", "no"):
                raise bad("curved", "true or false", got["curved"])
            kw["curved"] = flag in ("true", "1", "yes")
        for key in ("seeds", "cols", "rows", "cell"):
            if key not in got:
                raise bad(key, "a value (seeds, cols, rows and cell are required)", "nothing")
        try:
            return cls(**kw)
        except MazeParameterError as exc:
            key = "cell" if exc.parameter == "cell_mm" else exc.parameter
            raise ValueError(f"suite spec {spec!r}: {key}: {exc.reason}") from None


SUITES: dict[str, MazeSuite] = {
    # what evolution trains on
    "train": MazeSuite(seeds=(1000, 1015), cols=(3, 5), rows=(3, 4), cell_mm=(120, 260)),
    # never used for training: generalisation is measured here (seeds disjoint from train)
    "heldout": MazeSuite(seeds=(0, 19), cols=(4, 6), rows=(3, 5), cell_mm=(120, 260)),
    # other topologies, for testing: loops and a room, or curved corners
    "loops": MazeSuite(seeds=(2000, 2007), cols=(4, 6), rows=(4, 5), cell_mm=(140, 260),
                       loops=0.2, rooms=1),
    "curved": MazeSuite(seeds=(3000, 3007), cols=(4, 6), rows=(3, 5), cell_mm=(120, 260),
                        curved=True),
}


def load_suite(name_or_spec: str) -> list[World]:
    """The worlds of a `SUITES` name or a spec string (see `MazeSuite.parse`)."""
    return suite_named(name_or_spec).worlds()


def suite_named(name_or_spec: str) -> MazeSuite:
    """The suite a `SUITES` name or a spec string stands for.

    Raises:
        ValueError: an unknown name (listing the names) or a bad spec (naming the key).
    """
    text = name_or_spec.strip()
    if text in SUITES:
        return SUITES[text]
    if "=" not in text:
        raise ValueError(f"no suite {text!r}: expected one of {', '.join(SUITES)} or a spec "
                         "like 'seeds=0-19,cols=4-6,rows=3-5,cell=120-260'")
    return MazeSuite.parse(text)


def is_suite(text: str) -> bool:
    """True if ``text`` names a suite in `SUITES` or parses as a suite spec."""
    if text.strip() in SUITES:
        return True
    try:
        MazeSuite.parse(text)
    except ValueError:
        return False
    return True


def load_worlds(items: Sequence[str]) -> list[World]:
    """Worlds in order: each item is a world file, a shipped world name ("training"), or a
    suite name or spec (expanded in place). An existing file wins over a suite of the same
    name; an item with ``=`` that is no file is read as a spec, so a bad spec reports what
    is wrong with it rather than "no such file".

    Raises:
        WorldError: a world file that is missing or invalid.
        ValueError: a bad suite spec.
    """
    out: list[World] = []
    for item in items:
        if not Path(item).is_file() and (is_suite(item) or "=" in item):
            out += load_suite(item)
        else:
            out.append(load_world(item))
    return out
