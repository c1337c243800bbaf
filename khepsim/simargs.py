"""The arguments of an episode, checked: step counts, flags, noise seeds, start poses.

`khepsim.sim` and `khepsim.episode.SimulationSettings` call these before anything is built,
so that a bad argument is a ValueError naming the parameter and the range expected
(numpy's own words, or a NaN pose that Box2D would carry through the episode, say
neither). The bounds are the
command lines' (`khepsim.options.MAX_STEPS`, `MAX_SEED`).
"""

from __future__ import annotations

import operator
from collections.abc import Sequence

import numpy as np

from .options import MAX_SEED, MAX_STEPS


def short(value: object) -> str:
    """``repr(value)``, cut to 60 characters for a message."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def integer(value: object, name: str, lo: int, hi: int) -> int:
    """``value`` as an int in [lo, hi] (numpy integers too; not bools or floats), else a
    ValueError naming ``name`` and the range."""
    try:
        if isinstance(value, (bool, np.bool_)):
            raise TypeError
        number = operator.index(value)
    except TypeError:
        number = None
    if number is None or not lo <= number <= hi:
        raise ValueError(f"{name}: expected an integer from {lo} to {hi}, got {short(value)}")
    return number


def steps(value: object) -> int:
    """A number of control steps: 0 to MAX_STEPS (100 ms each)."""
    return integer(value, "steps", 0, MAX_STEPS)


def flag(value: object, name: str) -> bool:
    """``value`` as a bool: True or False (numpy's too; not 0, 1 or a string), else a
    ValueError naming ``name``."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: expected True or False, got {short(value)}")
    return bool(value)


def seed(value: object, name: str = "seed") -> int:
    """A noise seed: 0 to MAX_SEED."""
    return integer(value, name, 0, MAX_SEED)


def seeds(values: Sequence[int]) -> list[int]:
    """One noise seed per robot, at least one robot."""
    try:
        listed = list(values)
    except TypeError:
        raise ValueError(f"seeds: expected a sequence of integers, got {short(values)}") from None
    if not listed:
        raise ValueError("seeds: expected one seed per robot, at least one, got none")
    return [seed(s, f"seeds[{i}]") for i, s in enumerate(listed)]


def start(value: object, n: int) -> np.ndarray:
    """Start poses (n, 3) (x mm, y mm, heading deg) from one pose (3,) or one per robot."""
    try:
        poses = np.asarray(value)
        if poses.dtype.kind == "c":
            raise TypeError
        poses = poses.astype(float)
    except (TypeError, ValueError):
        raise ValueError(f"start: expected real (x mm, y mm, heading deg) poses, got "
                         f"{short(value)}") from None
    if poses.shape not in ((3,), (n, 3)):
        raise ValueError(f"start: expected a pose (3,) or one per robot ({n}, 3), got shape "
                         f"{poses.shape}")
    bad = ~np.isfinite(poses.reshape(-1, 3)).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        which = "start" if poses.ndim == 1 else f"start[{i}]"
        raise ValueError(f"{which}: expected a finite pose (x mm, y mm, heading deg), got "
                         f"{poses.reshape(-1, 3)[i].tolist()}")
    return np.broadcast_to(poses, (n, 3)).copy()
