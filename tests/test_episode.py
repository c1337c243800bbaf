"""Episode bookkeeping: checkpoints in order, the goal, and robot independence in a batch."""

from __future__ import annotations

import numpy as np

from khepsim.braitenberg import Braitenberg
from khepsim.sim import simulate, simulate_population
from khepsim.world import Goal, Pose, World

GATES = [[[100, -100], [100, 100]], [[200, -100], [200, 100]]]


def line_world(start_x: float = 0.0, heading: float = 0.0) -> World:
    walls = [[[-500, -300], [900, -300]], [[-500, 300], [900, 300]]]
    return World("line", walls, Pose(start_x, 0, heading), GATES, Goal(300, 0, 30))


def scripted(plan):
    """Commands from a list of (steps, v0, v1)."""
    seq = [(v0, v1) for n, v0, v1 in plan for _ in range(n)]
    it = iter(seq)
    return lambda readings: next(it, (0.0, 0.0))


def test_gates_count_once_each_in_order_and_goal_last():
    # forward over gate 1, back over it again, then on over gate 2 and into the goal
    ctl = scripted([(20, 8, 8), (15, -8, -8), (40, 8, 8)])
    tr = simulate(line_world(), ctl, steps=100, noise=False)
    assert tr.checkpoints == 3 and tr.goal_step is not None
    assert len(tr.pose) == tr.goal_step + 1  # the episode ends at the goal


def test_gate_crossed_out_of_order_does_not_count():
    # start between the gates facing +x: gate 2 comes first and must not count
    tr = simulate(line_world(start_x=150), scripted([(60, 8, 8)]), steps=60, noise=False)
    assert tr.checkpoints == 0 and tr.goal_step is None


def test_goal_after_skipped_gate_is_not_reached():
    world = World("skip", line_world().walls, Pose(250, 0, 0), GATES, Goal(300, 0, 30))
    tr = simulate(world, scripted([(20, 8, 8)]), steps=20, noise=False)
    assert tr.goal_step is None and tr.checkpoints == 0


def test_robot_alone_equals_robot_in_a_population():
    """Same seed, same episode, whatever else shares the batch (noise streams per robot)."""
    world = line_world(start_x=-400)
    brait = Braitenberg()
    gains = np.array([1.0, 2.5, 0.4, 3.0])[:, None]

    def population(readings):
        return brait(readings) * gains[: len(readings)]

    together = simulate_population(world, population, seeds=[11, 12, 13, 14], steps=300)
    alone = simulate_population(world, lambda r: brait(r) * 2.5, seeds=[12], steps=300)[0]
    mate = together[1]
    for name in ("pose", "readings", "commands", "touching"):
        assert np.array_equal(getattr(mate, name), getattr(alone, name)), name
    assert (mate.collision_steps, mate.distance_cm, mate.checkpoints, mate.goal_step) == (
        alone.collision_steps, alone.distance_cm, alone.checkpoints, alone.goal_step)


def test_landing_exactly_on_a_gate_counts_once():
    # free motion is exact: from x = -4, steps of 8 mm land on x = 100 and x = 200
    world = World("exact", line_world().walls, Pose(-4, 0, 0), GATES, Goal(300, 0, 30))
    tr = simulate(world, scripted([(60, 10, 10)]), steps=60, noise=False)
    assert np.any(np.isclose(tr.pose[:, 0], 100.0)), "the test must land on the gate"
    assert tr.checkpoints == 3 and tr.goal_step is not None


def test_goal_step_is_the_first_arrival_when_the_robot_keeps_going():
    tr = simulate(line_world(), scripted([(60, 8, 8)]), steps=60, noise=False,
                  stop_at_goal=False)
    stop = simulate(line_world(), scripted([(60, 8, 8)]), steps=60, noise=False)
    assert tr.goal_step == stop.goal_step and len(tr.pose) == 60


def test_a_large_population_draws_the_same_noise_in_smaller_blocks():
    """1000 robots draw noise 58 steps at a time, one robot 256: the streams are equal."""
    from khepsim.sim import Simulation

    world = line_world(start_x=-400)
    big, alone = Simulation(world, list(range(1000))), Simulation(world, [700])
    assert big._block_steps < alone._block_steps
    for t in range(300):
        big.t = alone.t = t
        assert np.array_equal(big._noise()[700], alone._noise()[0]), t


# ------------------------------------------------ the settings of an episode, one object
def _same_trace(a, b) -> None:
    for name in ("pose", "readings", "commands", "touching", "final_pose"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert (a.collision_steps, a.distance_cm, a.checkpoints, a.goal_step) == (
        b.collision_steps, b.distance_cm, b.checkpoints, b.goal_step)


def test_settings_and_keywords_run_the_same_episode():
    from khepsim import Khepera, SimulationSettings

    world = line_world(start_x=-400)
    robot = Khepera(motor_relative_sd=0.1)
    keywords = {"steps": 120, "robot": robot, "stop_at_goal": False,
                "stop_at_collision": True, "free_motion": False}
    settings = SimulationSettings(**keywords)
    _same_trace(simulate(world, Braitenberg(), seed=4, **keywords),
                simulate(world, Braitenberg(), seed=4, settings=settings))
    pop = simulate_population(world, lambda r: np.full((len(r), 2), 6.0), [1, 2],
                              settings=settings)
    kw = simulate_population(world, lambda r: np.full((len(r), 2), 6.0), [1, 2], **keywords)
    for a, b in zip(pop, kw, strict=True):
        _same_trace(a, b)


def test_a_setting_given_twice_is_refused():
    import pytest

    from khepsim import SimulationSettings
    from khepsim.sim import Simulation

    world = line_world()
    with pytest.raises(TypeError, match="noise= and settings= both given"):
        simulate(world, Braitenberg(), noise=False, settings=SimulationSettings(steps=3))
    simulate(world, Braitenberg(), noise=True, settings=SimulationSettings(steps=3))  # defaults
    with pytest.raises(TypeError, match="settings: expected a khepsim.SimulationSettings"):
        Simulation(world, [0], False)  # the old positional noise


def test_episode_settings_are_checked_frozen_and_hashable():
    import dataclasses
    import pickle

    import pytest

    from khepsim import Khepera, SimulationSettings

    s = SimulationSettings(steps=np.int64(7), noise=np.bool_(False))
    assert s.steps == 7 and type(s.steps) is int and s.noise is False
    assert hash(s) == hash(SimulationSettings(steps=7, noise=False))
    assert pickle.loads(pickle.dumps(s)) == s
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.steps = 8
    for bad, needle in [({"steps": -1}, "steps: expected an integer from 0"),
                        ({"noise": 1}, "noise: expected True or False"),
                        ({"stop_at_collision": "yes"}, "stop_at_collision: expected True"),
                        ({"free_motion": None}, "free_motion: expected True or False"),
                        ({"robot": "khepera"}, "robot: expected a khepsim.Khepera")]:
        with pytest.raises(ValueError, match=needle):
            SimulationSettings(**bad)
    assert SimulationSettings().robot == Khepera()
