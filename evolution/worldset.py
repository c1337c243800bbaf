"""The worlds a run trains and validates in: resolved once, drawn per generation.

Every draw (which K training worlds a generation sees, how far each start pose is
jittered) comes from ``numpy.random.SeedSequence([run seed, generation, purpose, ...])``
and from nothing else, so it is the same on resume and whatever the workers.
"""

from __future__ import annotations

from collections.abc import Sequence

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
    from khepsim.mazes import load_worlds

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


def start_pose(world: World, config: RunConfig, generation: int, world_index: int,
               grid: WallGrid, robot: Khepera) -> np.ndarray:
    """The start pose (3,) x mm, y mm, heading deg for ``world`` in ``generation``.

    The world's own start moved by up to ``jitter_mm`` and turned by up to ``jitter_deg``;
    a move that would bring the body near a wall is halved until it does not (the world's
    own start is always clear).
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
        if grid.clearance_mm(xy[None])[0] >= robot.radius_mm + _START_CLEARANCE_MM:
            return np.array([xy[0], xy[1], base[2] + turn])
        shift = shift / 2
    return np.array([base[0], base[1], base[2] + turn])

