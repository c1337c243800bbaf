"""worlds/training_hard.json: valid, drivable, harder than training.json in the ways
docs/worlds.md claims, solvable by a reactive controller, and rebuilt by its script
(``khepsim.training_hard`` builds it, ``scripts/make_training_hard.py`` writes it)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support import distance_ahead_mm

import worlds
from khepsim import resolve_controller, simulate
from khepsim.training_hard import ROUTE, training_hard_dict
from khepsim.worldfile import check_world_file, load_world

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def hard():
    return load_world(worlds.path("training_hard"))


@pytest.fixture(scope="module")
def follower_trace(hard):
    return simulate(hard, resolve_controller("wall_follower"), steps=5000, seed=0)


def test_loads_and_passes_the_checks(hard) -> None:
    assert hard.name == "training_hard"
    assert check_world_file(worlds.path("training_hard")) == []


def test_the_builder_and_its_script_rebuild_the_shipped_file(tmp_path) -> None:
    shipped = worlds.path("training_hard")
    assert training_hard_dict() == json.loads(shipped.read_text())
    out = tmp_path / "training_hard.json"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "make_training_hard.py"),
                    "--out", str(out)], cwd=ROOT, check=True, capture_output=True)
    assert out.read_bytes() == shipped.read_bytes()


def test_fewer_gates_farther_apart_than_training(hard) -> None:
    easy = load_world(worlds.path("training"))
    assert len(hard.gates) <= len(easy.gates) / 2
    width = np.linalg.norm(hard.gates[:, 0] - hard.gates[:, 1], axis=1)
    assert np.all((width >= 130) & (width <= 150))  # the paper's kind of corridor


def test_start_faces_a_dead_end(hard) -> None:
    assert 80 <= distance_ahead_mm(hard) <= 120


def test_spurs_on_both_sides_and_turns_both_ways() -> None:
    route = ROUTE
    assert {s[1] for s in route if s[0] == "SPUR"} == {"left", "right"}
    turns = [s[-1] for s in route if s[0] in ("A", "C")]
    assert min(turns) < 0 < max(turns)
    assert any(s[0] == "A" for s in route) and any(s[0] == "C" for s in route)


def test_a_reactive_controller_reaches_the_goal_on_a_longer_route(hard, follower_trace) -> None:
    """The hand-made right-wall follower gets through, into the right spur and out again,
    driving at least 1.5 x what it drives in training.json."""
    t = follower_trace
    assert t.reached_goal and t.checkpoints == hard.n_checkpoints and t.collision_steps == 0
    easy = simulate(load_world(worlds.path("training")), resolve_controller("wall_follower"),
                    steps=5000, seed=0)
    assert easy.reached_goal and t.distance_cm >= 1.5 * easy.distance_cm
    # the right spur lies east of the first northward run (x 1170-1500, y 330-470)
    x, y = t.pose[:, 0], t.pose[:, 1]
    assert ((x > 1400) & (y > 330) & (y < 470)).any()
