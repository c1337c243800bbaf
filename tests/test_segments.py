"""The segment finder on constructed runs (exact geometry) and on scripted robots driven
through a corner world and a dead end."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from controllers.analysis import SegmentSettings, find_segments
from controllers.analysis.segments import find_turns, moving_mean
from khepsim import load_world, simulate

WORLDS = Path(__file__).resolve().parents[1] / "worlds"


def run_of(headings, readings):
    """A constructed run: poses on a line (positions do not matter) and readings."""
    h = np.asarray(headings, dtype=float)
    pose = np.column_stack([np.arange(len(h)) * 4.0, np.zeros(len(h)), h])
    return SimpleNamespace(pose=pose, readings=np.asarray(readings, dtype=float))


def corner_run():
    """Straight 100 steps between two walls, a 90 deg left turn at 3 deg/step (steps
    100-129) with the wall on the right, then straight with no wall on the left."""
    h = np.concatenate([np.zeros(100), 3.0 * np.arange(1, 31), np.full(100, 90.0)])
    r = np.zeros((len(h), 8))
    r[:, 5] = 300.0
    r[:100, 0] = 300.0
    return run_of(h, r)


def test_moving_mean_keeps_shape_and_constants():
    x = np.array([1.0, 1.0, 4.0, 1.0, 1.0])
    assert moving_mean(x, 3) == pytest.approx([1, 2, 2, 2, 1])
    assert moving_mean(np.full((7, 2), 3.0), 5) == pytest.approx(np.full((7, 2), 3.0))


def test_constructed_corner_and_corridor():
    segs = find_segments(corner_run())
    assert [e.kind for e in segs] == ["corridor", "corner"]
    corridor, corner = segs
    # the left wall ends at step 99; the 25-step side mean still sees it for 12 more
    assert corridor.start == 0 and 99 <= corridor.end <= 112
    assert abs(corner.start - 100) <= 8 and abs(corner.end - 129) <= 8
    assert corner.turn_deg == pytest.approx(90.0, abs=1.0)
    assert "left 90 deg" in corner.describe()


def test_a_corner_needs_a_wall_on_the_outside():
    run = corner_run()
    run.readings[:, 5] = 0.0  # nothing on the right (outside of a left turn)
    assert [e.kind for e in find_segments(run)] == []


def test_a_corner_with_a_pause_is_one_turn():
    h = np.concatenate([np.zeros(60), 3.0 * np.arange(1, 16), np.full(8, 45.0),
                        45 + 3.0 * np.arange(1, 16), np.full(60, 90.0)])
    r = np.zeros((len(h), 8))
    r[:, 5] = 300.0
    turns = [t for t in find_turns(run_of(h, r).pose) if abs(t.delta_deg) > 10]
    assert len(turns) == 1 and turns[0].delta_deg == pytest.approx(90, abs=1)
    assert [e.kind for e in find_segments(run_of(h, r))] == ["corner"]


def test_a_wiggly_corner_is_still_one_corner():
    t = np.arange(200)
    h = np.clip((t - 60) * 2.0, 0, 90) + 4.0 * np.sin(t / 2.0)  # weaving +-4 deg
    r = np.zeros((200, 8))
    r[:, 5] = 300.0
    corners = [e for e in find_segments(run_of(h, r)) if e.kind == "corner"]
    assert len(corners) == 1 and corners[0].turn_deg == pytest.approx(90, abs=8)


def test_constructed_turn_around_needs_a_front_wall():
    h = np.concatenate([np.zeros(55), -5.0 * np.arange(1, 37), np.full(60, -180.0)])
    r = np.zeros((len(h), 8))
    r[45:65, 2:4] = 500.0
    segs = find_segments(run_of(h, r))
    assert [e.kind for e in segs] == ["turn around"]
    assert abs(segs[0].start - 55) <= 8 and abs(segs[0].end - 90) <= 8
    assert segs[0].turn_deg == pytest.approx(-180, abs=1)
    r[:, 2:4] = 0.0  # a U-shaped curve with nothing ahead is no turning around
    assert find_segments(run_of(h, r)) == []


def test_small_turns_and_bad_shapes():
    h = np.concatenate([np.zeros(50), 2.0 * np.arange(1, 21), np.full(50, 40.0)])
    r = np.full((len(h), 8), 300.0)
    assert [e.kind for e in find_segments(run_of(h, r))] == ["corridor"]
    with pytest.raises(ValueError, match="readings"):
        find_segments(SimpleNamespace(pose=np.zeros((5, 3)), readings=np.zeros((4, 8))))


def scripted_turner(turn_steps: int):
    """Drive forward until a wall is close in front, spin left for turn_steps, drive on."""
    state = {"phase": "forward", "left": turn_steps}

    def controller(readings):
        if state["phase"] == "forward" and max(readings[2], readings[3]) > 300:
            state["phase"] = "spin"
        if state["phase"] == "spin":
            state["left"] -= 1
            if state["left"] < 0:
                state["phase"] = "done"
            else:
                return (-3.0, 3.0)  # 5.19 deg per step to the left
        return (4.0, 4.0)

    return controller


def test_scripted_robot_turns_the_corner_of_the_corner_world():
    world = load_world(WORLDS / "corner.json")
    trace = simulate(world, scripted_turner(17), steps=400, noise=False)
    spin = [t for t, c in enumerate(trace.commands) if c[0] < 0]
    segs = find_segments(trace)
    corners = [e for e in segs if e.kind == "corner"]
    assert len(corners) == 1, segs
    assert abs(corners[0].start - spin[0]) <= 8 and abs(corners[0].end - spin[-1]) <= 8
    assert corners[0].turn_deg == pytest.approx(88, abs=5)
    # the robot drove centred between the walls up to the corner
    corridors = [e for e in segs if e.kind == "corridor"]
    assert corridors and corridors[0].start == 0 and corridors[0].end > spin[0] - 60
    assert not any(e.kind == "turn around" for e in segs)


def test_scripted_robot_turns_around_in_a_dead_end():
    world = load_world(WORLDS / "corridor.json")  # the far end is closed
    trace = simulate(world, scripted_turner(35), steps=500, noise=False, stop_at_goal=False)
    spin = [t for t, c in enumerate(trace.commands) if c[0] < 0]
    arounds = [e for e in find_segments(trace) if e.kind == "turn around"]
    assert len(arounds) == 1
    assert abs(arounds[0].start - spin[0]) <= 8 and abs(arounds[0].end - spin[-1]) <= 8
    assert arounds[0].turn_deg == pytest.approx(182, abs=5)


def test_settings_change_what_counts():
    strict = SegmentSettings(corner_min_deg=95.0)
    assert [e.kind for e in find_segments(corner_run(), strict)] == ["corridor"]


def test_standing_between_walls_is_no_corridor_passing():
    r = np.full((100, 8), 300.0)
    still = SimpleNamespace(pose=np.zeros((100, 3)), readings=r)
    assert find_segments(still) == []
    assert [e.kind for e in find_segments(run_of(np.zeros(100), r))] == ["corridor"]
