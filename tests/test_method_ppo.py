"""PPO (Stable-Baselines3) as a method of the comparison: the exported policy, the batched
environment's rewards and costs, and a tiny run end to end (the real SB3 and torch)."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason='PPO needs the rl extra: pip install -e ".[rl]"')

import torch  # noqa: E402
from support import ROOT  # noqa: E402

from controllers.fitness import score_episode  # noqa: E402
from evolution import RunConfig  # noqa: E402
from evolution.compare import population_of  # noqa: E402
from evolution.evaluator import episode_settings, noise_seed  # noqa: E402
from evolution.methods import (  # noqa: E402
    MethodError,
    MethodSettings,
    MLPController,
    load_method_controller,
    ppo,
    train_method,
)
from evolution.methods.base import MethodRun  # noqa: E402
from evolution.worldset import drawn_worlds, start_pose  # noqa: E402
from khepsim import resolve_controller, simulate_population  # noqa: E402

N = 8
#: Two 3 x 2 training mazes per round of 120 steps, two validation mazes of 150: a round
#: of 8 robots is 1920 robot-steps and a validation 300, so a run takes seconds.
TINY = RunConfig(worlds=("seeds=1000-1003,cols=3-3,rows=2-2,cell=150-150",),
                 worlds_per_generation=2,
                 validate=("seeds=600-601,cols=4-4,rows=2-2,cell=150-150",),
                 validate_top=2, validate_every=2, val_w_collisions=-16.0, steps=120,
                 validate_steps=150, select_by="validation", no_rule="hold")


@pytest.fixture(scope="module")
def robust_run(tmp_path_factory) -> MethodRun:
    """A run of the robust preset (its 32 training mazes, 2000-step episodes)."""
    return MethodRun(MethodSettings("ppo", 10**9, population=N),
                     tmp_path_factory.mktemp("robust"), log=None)


def _tiny(budget: int = 3 * 1920 + 4 * 300) -> MethodSettings:
    # three rounds of 8 robots in 2 worlds of 120 steps, and room to validate each
    # round's policy (300 each) with a round's top (2) reserved ahead
    return MethodSettings("ppo", budget, seed=0, population=N, config=TINY, curve_points=2)


def test_the_exported_controller_acts_as_the_deterministic_policy(robust_run):
    env = ppo.make_env(robust_run.schedule, N)
    model = ppo.new_model(env, seed=0)
    torch.manual_seed(1)
    with torch.no_grad():  # weights large enough that the Box's clipping is met too
        for p in model.policy.parameters():
            p.normal_(0.0, 0.3)
    ctl = ppo.export(model)
    readings = np.random.default_rng(0).integers(0, 1024, (10_000, 8)).astype(float)
    actions, _ = model.predict((readings / 1023).astype(np.float32), deterministic=True)
    commands = ctl(readings)
    assert ctl.shape.sizes == (8, 64, 64, 2) and commands.shape == (10_000, 2)
    assert 0.05 < np.mean(np.abs(commands) == 10.0) < 0.95  # some clipped, some not
    np.testing.assert_allclose(commands, 10.0 * actions, rtol=0, atol=1e-4)  # 1e-5 x 10


def _mixed(n: int):
    """Robots 0..n/2-1 drive the shipped robust fuzzy controller (they reach goals);
    the others drive straight on, a little to the left (they hit walls)."""
    fuzzy = population_of(resolve_controller(
        str(ROOT / "controllers/evolved/robust_seed0.genome.json")), n)

    def drive(readings: np.ndarray) -> np.ndarray:
        out = np.array(fuzzy(readings), dtype=float)
        out[n // 2:] = [7.0, 8.0]
        return out

    drive.reset = fuzzy.reset
    return drive


def test_an_episode_batch_rewards_each_robot_its_ga_fitness(robust_run):
    run, episode = robust_run, 9  # round 1, the second world of its draw
    spent = run.meter.spent
    env = ppo.make_env(run.schedule, N, episode=episode)
    drive = _mixed(N)
    drive.reset()
    env.reset()
    returns = np.zeros(N)
    for t in range(run.config.steps):
        _, reward, done, infos = env.step(drive(env.readings) / 10.0)
        returns += reward
        assert done.all() == (t == run.config.steps - 1)
    assert run.meter.spent - spent == N * run.config.steps and env.episode == episode + 1
    assert all(i["TimeLimit.truncated"] and i["terminal_observation"].shape == (8,)
               for i in infos)
    c, ws = run.config, run.schedule.worlds
    w = drawn_worlds(c, len(ws.train), 1)[1]
    drive.reset()
    traces = simulate_population(  # the GA's episodes: stopping at the goal, not charged
        ws.train[w], lambda r: drive(r) / 10.0 * 10.0,
        [noise_seed(c.seed, 1, i, w) for i in range(N)],
        settings=episode_settings(c, ws.robot), record=False,
        start=start_pose(ws.train[w], c, 1, w, ws.grids[w], ws.robot))
    fitness = np.array([score_episode(c.training_weights(1), t, None).fitness for t in traces])
    assert any(t.goal_step is not None for t in traces)
    assert any(t.collision_steps > 0 for t in traces)
    np.testing.assert_allclose([i["fitness"] for i in infos], fitness, rtol=1e-12)
    np.testing.assert_allclose(returns * ppo.REWARD_SCALE, fitness, rtol=1e-6, atol=1e-3)


def test_a_tiny_run_writes_a_validated_controller_within_its_budget(tmp_path):
    trained = train_method(_tiny(), tmp_path / "run", log=None)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["rounds"] == 3 and trained.robot_steps <= _tiny().budget
    ctl = load_method_controller(tmp_path / "run" / "controller.json")
    assert isinstance(ctl, MLPController) and ctl.shape.sizes == (8, 64, 64, 2)
    x = np.full((3, 8), 300.0)
    assert np.array_equal(ctl(x), trained.controller(x))


class _Killed(Exception):
    pass


def test_a_killed_run_resumes_from_its_last_round(tmp_path, monkeypatch):
    offered, done, offer = {}, MethodRun.round_done, MethodRun.offer

    def noted(self, candidates, stack):  # each round's policy, by run and round
        offered[self.out.name, self.state.round] = candidates[0].params.copy()
        offer(self, candidates, stack)

    def dies_after_two(self, state):
        done(self, state)
        if self.state.round == 2:
            raise _Killed

    monkeypatch.setattr(MethodRun, "offer", noted)
    whole = train_method(_tiny(), tmp_path / "whole", log=None)
    monkeypatch.setattr(MethodRun, "round_done", dies_after_two)
    with pytest.raises(_Killed):
        train_method(_tiny(), tmp_path / "cut", log=None)
    monkeypatch.setattr(MethodRun, "round_done", done)
    resumed = train_method(_tiny(), tmp_path / "cut", log=None, resume=True)
    summary = json.loads((tmp_path / "cut" / "summary.json").read_text())
    assert summary["rounds"] == 3 and resumed.robot_steps == whole.robot_steps
    assert sorted(offered) == [("cut", r) for r in range(3)] + [("whole", r) for r in range(3)]
    # the third round trained on from the second's model: the same policy (bit for bit
    # on one machine, though only closeness is promised)
    np.testing.assert_allclose(offered["cut", 2], offered["whole", 2], rtol=0, atol=1e-6)
    assert not np.allclose(offered["whole", 1], offered["whole", 2], rtol=0, atol=1e-6)


def test_without_the_extra_training_is_one_line_naming_it(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import fails
    with pytest.raises(MethodError, match=r'^method ppo: .*pip install -e "\.\[rl\]"$'):
        train_method(_tiny(), tmp_path / "run", log=None)
