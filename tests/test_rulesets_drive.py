"""The shipped hand-made rule sets (avoider, wall_follower) really drive.

In simulation with noise: over noise seeds 0-4 each reaches the goal of corridor.json and
corner.json on at least 4 of the 5 seeds within 3000 steps, and never stands still (or
stays wedged in one place) for more than 50 consecutive steps. A Mamdani rule base that
fires no rule commands 0 and the robot stops; rules that pull the wheels opposite ways
can also cancel to 0: both are what these tests catch. Runs in a few seconds (the goals
are reached in about 200 steps).
"""

from __future__ import annotations

import numpy as np
import pytest

import worlds
from controllers import load_controller
from controllers.analysis import MotionThresholds
from khepsim import load_world, simulate_population

RULESETS = ("avoider", "wall_follower")
WORLDS = ("corridor", "corner")
SEEDS = range(5)
STEPS = 3000
MAX_STILL_STEPS = 50
STILL = MotionThresholds().still  # both |v0| and |v1| at most this: the robot stands still


def _longest_run(flags: np.ndarray) -> int:
    best = run = 0
    for f in flags:
        run = run + 1 if f else 0
        best = max(best, run)
    return best


def _longest_stay(pose: np.ndarray, window: int = MAX_STILL_STEPS) -> int:
    """Longest stretch of steps (>= window) over which the robot stayed within 5 mm and
    20 degrees of where it was `window` steps before (wedged); 0 if none."""
    if len(pose) <= window:
        return 0
    moved = np.hypot(*(pose[window:, :2] - pose[:-window, :2]).T)
    turned = np.abs((pose[window:, 2] - pose[:-window, 2] + 180.0) % 360.0 - 180.0)
    run = _longest_run((moved < 5.0) & (turned < 20.0))
    return run + window if run else 0


@pytest.fixture(scope="module")
def traces():
    """(rule set, world) -> traces of seeds 0-4, each robot with its own noise stream."""
    out = {}
    for name in RULESETS:
        controller = load_controller(name)  # (N, 8) -> (N, 2): drives all seeds at once
        for world in WORLDS:
            out[name, world] = simulate_population(
                load_world(worlds.path(world)), controller, list(SEEDS), steps=STEPS)
    return out


@pytest.mark.parametrize("world", WORLDS)
@pytest.mark.parametrize("name", RULESETS)
def test_reaches_the_goal_on_most_seeds(traces, name, world):
    runs = traces[name, world]
    reached = [t.seed for t in runs if t.reached_goal]
    assert len(reached) >= 4, (
        f"{name} reached the goal of {world} on seeds {reached} only; checkpoints "
        f"{[t.checkpoints for t in runs]}, final poses {[t.final_pose.round() for t in runs]}")


@pytest.mark.parametrize("world", WORLDS)
@pytest.mark.parametrize("name", RULESETS)
def test_never_stands_still_or_wedges(traces, name, world):
    controller = load_controller(name)
    for t in traces[name, world]:
        still = np.abs(t.commands).max(axis=1) <= STILL
        assert _longest_run(still) <= MAX_STILL_STEPS, (
            f"{name} in {world}, seed {t.seed}: stood still for {_longest_run(still)} steps")
        no_rule = controller.firing_strength(t.readings).max(axis=1) == 0
        assert _longest_run(no_rule) <= MAX_STILL_STEPS, (
            f"{name} in {world}, seed {t.seed}: no rule fired for {_longest_run(no_rule)} "
            f"steps")
        stay = _longest_stay(t.pose)
        assert stay <= MAX_STILL_STEPS, (
            f"{name} in {world}, seed {t.seed}: stayed in one place for {stay} steps")


@pytest.mark.parametrize("name", RULESETS)
def test_some_rule_always_fires_and_the_command_is_never_a_stop(name):
    """By design (see the comments in the .rules files) the rule bases cover every
    reading and their rules never cancel to a standstill: checked on random readings,
    uniform and on a grid of typical values."""
    controller = load_controller(name)
    rng = np.random.default_rng(0)
    grid = np.array([0, 20, 40, 80, 150, 250, 300, 450, 550, 750, 1023], dtype=float)
    x = np.vstack([rng.uniform(0, 1023, (10_000, 8)), rng.choice(grid, (10_000, 8))])
    v, w = controller.evaluate(x)
    assert w.max(axis=1).min() >= 0.5 - 1e-9
    assert np.abs(v).max(axis=1).min() > 1.0
