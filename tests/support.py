"""Helpers shared by several test modules (plain functions, not fixtures)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import strategies as st

from evolution.parallel import SerialBackend

ROOT = Path(__file__).resolve().parents[1]


def kill_run_after(args: list[str], out: Path, generation: int = 1,
                   timeout_s: float = 120, checkpoint: str = "checkpoint.json") -> int:
    """Start ``python -m evolution.run ARGS --out OUT``, SIGKILL it as soon as the
    checkpoint OUT/``checkpoint`` holds ``generation`` (or after ``timeout_s``); the
    checkpoint's generation."""
    proc = subprocess.Popen([sys.executable, "-m", "evolution.run", *args, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    ckpt = out / checkpoint
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        if ckpt.exists() and json.loads(ckpt.read_text())["generation"] >= generation:
            break
        time.sleep(0.005)  # a small run's generation takes tens of milliseconds
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return json.loads(ckpt.read_text())["generation"]


def damaged(draw, raw: bytes, kind: str) -> bytes:
    """``raw`` with one kind of damage a file can suffer, drawn with hypothesis's ``draw``:
    "truncate" (cut short), "bytes" (1-4 stray bytes inserted), "deep" (wrapped in 1000
    or 100 000 nested JSON arrays); any other kind leaves it as it is."""
    if kind == "truncate":
        return raw[: draw(st.integers(0, max(0, len(raw) - 1)))]
    if kind == "bytes":
        at = draw(st.integers(0, len(raw)))
        return raw[:at] + draw(st.binary(min_size=1, max_size=4)) + raw[at:]
    if kind == "deep":
        n = draw(st.sampled_from([1000, 100_000]))
        return b"[" * n + raw + b"]" * n
    return raw


class DiesAtGeneration(SerialBackend):
    """Evaluates normally until ``calls`` generations are done, then fails every chunk,
    as a run killed in that generation would stop."""

    def __init__(self, calls: int) -> None:
        self.left = calls

    def submit_all(self, fn, tasks):
        self.left -= 1
        if self.left < 0:
            return [RuntimeError("killed") for _ in tasks]
        return super().submit_all(fn, tasks)


def interrupted(config, out: Path, generations_done: int, **run_options) -> None:
    """Run ``config`` into ``out`` until it stops after ``generations_done`` generations
    (its checkpoint then holds generation ``generations_done - 1``)."""
    from evolution import EvaluationError, evolve

    with pytest.raises(EvaluationError):
        evolve(config, out, log=None, backend=DiesAtGeneration(generations_done), **run_options)
    assert json.loads((out / "checkpoint.json").read_text())["generation"] == \
        generations_done - 1


def distance_ahead_mm(world) -> float:
    """How far the nearest wall is along the start heading, by a ray cast written out
    here (an oracle independent of the sensors' ray caster)."""
    import math

    import numpy as np

    h = math.radians(world.start.heading_deg)
    p = np.array([world.start.x_mm, world.start.y_mm])
    d = np.array([math.cos(h), math.sin(h)])
    hits = []
    for a, b in world.walls:
        m = np.column_stack([d, a - b])
        if abs(np.linalg.det(m)) > 1e-9:
            t, u = np.linalg.solve(m, a - p)
            if t > 0 and 0 <= u <= 1:
                hits.append(t)
    return min(hits, default=math.inf)


def json_leaves(numbers: tuple = (), strings: tuple[str, ...] = (), text_size: int = 20
                ) -> st.SearchStrategy:
    """JSON scalars of every kind: null, booleans, text and numbers JSON allows but few
    files can use (NaN, infinities, 1e308, 2**64, ...). ``numbers`` and ``strings`` add
    values that files of the kind under test do use, so that draws reach deeper checks."""
    nums = st.one_of(st.integers(min_value=-(10**20), max_value=10**20),
                     st.floats(allow_nan=True, allow_infinity=True),
                     st.sampled_from([0, -1, 1e9, 1e308, -1e308, 2**64, 1e-300, *numbers]))
    kinds = [st.none(), st.booleans(), nums, st.text(max_size=text_size)]
    return st.one_of(*kinds, *([st.sampled_from(strings)] if strings else []))


def json_values(leaves: st.SearchStrategy | None = None, max_leaves: int = 8
                ) -> st.SearchStrategy:
    """JSON documents: ``leaves`` (default `json_leaves()`) nested in lists and objects."""
    return st.recursive(
        leaves if leaves is not None else json_leaves(),
        lambda inner: st.one_of(st.lists(inner, max_size=4),
                                st.dictionaries(st.text(max_size=8), inner, max_size=4)),
        max_leaves=max_leaves)
