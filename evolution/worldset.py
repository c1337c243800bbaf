"""The worlds a run trains and validates in: resolved once, drawn per generation.

Every draw (which K training worlds a generation sees, how far each start pose is
jittered) comes from ``numpy.random.SeedSequence([run seed, generation, purpose, ...])``
and from nothing else, so it is the same on resume and whatever the workers.

A world file's content is part of a run's settings: `world_files` records the sha256 of
each in the checkpoint, and `check_world_files` refuses to resume on a file that was
edited since (generated mazes are rebuilt from their spec and need no hash).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from khepsim import Khepera, World, WorldError
from khepsim.sensors import WallGrid

from .config import ConfigError, RunConfig

_DRAW, _JITTER = 1, 2  # the purposes, kept apart in the seed sequence
#: A jittered start keeps at least this much room between the body and every wall.
_START_CLEARANCE_MM = 2.0


def load_world_list(items: Sequence[str], setting: str) -> list[World]:
    """The worlds named by ``items`` (files, shipped names, suites), or a ConfigError
    that names ``setting`` and the item."""
    from khepsim.suites import load_worlds

    try:
        return load_worlds(list(items))
    except (WorldError, FileNotFoundError, ValueError, OSError) as exc:
        raise ConfigError(f"{setting}: {exc}") from None


def drawn_worlds(config: RunConfig, n_worlds: int, generation: int) -> list[int]:
    """Indices of the training worlds generation ``generation`` is evaluated in, sorted."""
    k = config.worlds_per_generation
    if k == 0 or k >= n_worlds:
        return list(range(n_worlds))
    rng = np.random.default_rng(np.random.SeedSequence([config.seed, generation, _DRAW]))
    return sorted(int(i) for i in rng.choice(n_worlds, size=k, replace=False))


def world_files(train: Sequence[World], validate: Sequence[World]) -> dict:
    """The sha256 of every world read from a file, by list and position:
    ``{"worlds": [{"index", "file", "sha256"}, ...], "validate": [...]}``."""

    def entries(worlds: Sequence[World], setting: str) -> list[dict]:
        out = []
        for k, w in enumerate(worlds):
            if w.source is None:
                continue
            try:
                digest = hashlib.sha256(Path(w.source).read_bytes()).hexdigest()
            except OSError as exc:
                raise ConfigError(f"{setting}: {w.source}: cannot be read "
                                  f"({exc.strerror or exc})") from None
            out.append({"index": k, "file": str(w.source), "sha256": digest})
        return out

    return {"worlds": entries(train, "worlds"), "validate": entries(validate, "validate")}


def check_world_files(saved: dict | None, current: dict, saved_in: Path) -> None:
    """Refuse to resume when a world file's content differs from the one the run began
    with (``saved``, from ``saved_in``; None: an older run that recorded none)."""
    if saved is None:
        return
    for setting in ("worlds", "validate"):
        before = {e["index"]: e for e in saved[setting]}
        now = {e["index"]: e for e in current[setting]}
        for k in sorted(set(before) | set(now)):
            old, new = before.get(k), now.get(k)
            if old is not None and new is not None and old["sha256"] == new["sha256"]:
                continue
            file = (new or old)["file"]
            what = ("is not the file the run began with" if old is None or new is None
                    else "changed since the run began")
            raise ConfigError(f"resume: world file {file} ({setting}[{k}]) {what} (its "
                              f"sha256 is not the one in {saved_in}); restore it, or start a "
                              f"new run with another --out")


def check_jitter(config: RunConfig, train: Sequence[World]) -> None:
    """Refuse a start jitter that could move a start out of its world: further than the
    start is from the edge of the world's walls, in x or in y."""
    if config.jitter_mm == 0:
        return
    for w in train:
        points = w.walls.reshape(-1, 2)
        lo, hi = points.min(axis=0), points.max(axis=0)
        s = np.array([w.start.x_mm, w.start.y_mm])
        margin = float(min(np.min(s - lo), np.min(hi - s)))
        if config.jitter_mm > margin:
            limit = max(0.0, math.floor(margin * 10) / 10)
            raise ConfigError(f"jitter_mm: expected at most {limit:g} mm, got "
                              f"{config.jitter_mm:g}: the start of world {w.name!r} is "
                              f"{limit:g} mm from the edge of its walls, and a start moved "
                              f"further could leave the world")


def _crosses_wall(walls: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the segment a-b (2,) meets any wall (W, 2, 2)."""
    p, q = walls[:, 0], walls[:, 1]

    def cross(o, u, v):  # z of (u - o) x (v - o), broadcast over walls
        return (u[..., 0] - o[..., 0]) * (v[..., 1] - o[..., 1]) - \
            (u[..., 1] - o[..., 1]) * (v[..., 0] - o[..., 0])

    d1, d2 = cross(p, q, a), cross(p, q, b)
    d3, d4 = cross(a, b, p), cross(a, b, q)
    return bool(np.any((d1 * d2 <= 0) & (d3 * d4 <= 0)))


def start_pose(world: World, config: RunConfig, generation: int, world_index: int,
               grid: WallGrid, robot: Khepera) -> np.ndarray:
    """The start pose (3,) x mm, y mm, heading deg for ``world`` in ``generation``.

    The world's own start moved by up to ``jitter_mm`` and turned by up to ``jitter_deg``;
    a move that would bring the body near a wall, or take it through one (into another
    corridor, or out of the world), is halved until it does not (the world's own start is
    always clear).
    """
    base = np.array([world.start.x_mm, world.start.y_mm, world.start.heading_deg])
    if config.jitter_mm == 0 and config.jitter_deg == 0:
        return base
    rng = np.random.default_rng(
        np.random.SeedSequence([config.seed, generation, _JITTER, world_index]))
    shift = rng.uniform(-1.0, 1.0, 2) * config.jitter_mm
    turn = rng.uniform(-1.0, 1.0) * config.jitter_deg
    for _ in range(8):
        xy = base[:2] + shift
        if (grid.clearance_mm(xy[None])[0] >= robot.radius_mm + _START_CLEARANCE_MM
                and not _crosses_wall(world.walls, base[:2], xy)):
            return np.array([xy[0], xy[1], base[2] + turn])
        shift = shift / 2
    return np.array([base[0], base[1], base[2] + turn])

