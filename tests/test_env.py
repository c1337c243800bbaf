"""The Gymnasium environment: API conformance, seeding, rewards, termination, frames."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip(
    "gymnasium", reason="gymnasium is an optional extra: pip install khepsim-fuzzy[gym]")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import khepsim.reward as reward  # noqa: E402
import worlds  # noqa: E402
from controllers.fitness import FitnessWeights  # noqa: E402
from khepsim import Braitenberg, load_world, simulate  # noqa: E402
from khepsim.env import ENV_ID, KheperaEnv, RewardWeights  # noqa: E402
from khepsim.reward import PAPER_REWARD_WEIGHTS  # noqa: E402

CORRIDOR = worlds.path("corridor")


def run_policy(env, policy, seed, limit=10_000):
    """Drive env with policy(obs) -> action; returns observations, rewards, last flags, info."""
    obs, info = env.reset(seed=seed)
    seen, rewards = [obs], []
    for _ in range(limit):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        seen.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(seen), np.array(rewards), (terminated, truncated), info


def test_reward_weight_defaults_equal_the_fitness_weights():
    fit = FitnessWeights()
    for field in dataclasses.fields(RewardWeights):
        assert getattr(RewardWeights(), field.name) == getattr(fit, field.name)
    assert fit.reward_weights() == RewardWeights() == PAPER_REWARD_WEIGHTS
    assert RewardWeights is reward.RewardWeights  # one class, importable without gymnasium


def test_a_runs_fitness_weights_are_the_reward_weights():
    fit = FitnessWeights(collisions=-7.0, distance=0.5, checkpoints=20.0, rules=-1.0)
    env = KheperaEnv(CORRIDOR, max_steps=5, reward_weights=fit)
    assert env.reward_weights == RewardWeights(-7.0, 0.5, 20.0)
    with pytest.raises(TypeError, match="reward_weights"):
        KheperaEnv(CORRIDOR, max_steps=5, reward_weights="paper")


def test_passes_gymnasiums_env_checker():
    env = gymnasium.make(ENV_ID, world=CORRIDOR, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    # the one recommendation we decline: actions are in the robot's units, [-10, 10]
    problems = [str(w.message) for w in caught if "normalized space" not in str(w.message)]
    assert problems == []
    env.close()


def test_make_by_module_prefix_imports_the_module():
    code = ("import gymnasium; env = gymnasium.make('khepsim.env:khepsim/Khepera-v0', "
            f"world={str(CORRIDOR)!r}); print(env.reset(seed=0)[0].shape)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "(8,)"


def test_spaces():
    env = KheperaEnv(CORRIDOR)
    assert env.observation_space.shape == (8,) and env.observation_space.dtype == np.float32
    assert env.observation_space.low.min() == 0 and env.observation_space.high.max() == 1023
    assert env.action_space.shape == (2,) and env.action_space.dtype == np.float32
    assert env.action_space.low.min() == -10 and env.action_space.high.max() == 10


def test_same_seed_same_episode_other_seed_other_noise():
    env_a, env_b = KheperaEnv(CORRIDOR, max_steps=80), KheperaEnv(CORRIDOR, max_steps=80)
    actions = np.random.default_rng(5).uniform(-10, 10, size=(80, 2)).astype(np.float32)
    it_a, it_b = iter(actions), iter(actions)
    obs_a, rew_a, _, info_a = run_policy(env_a, lambda o: next(it_a), seed=11)
    obs_b, rew_b, _, info_b = run_policy(env_b, lambda o: next(it_b), seed=11)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    np.testing.assert_array_equal(info_a["pose"], info_b["pose"])
    it_c = iter(actions)
    obs_c, *_ = run_policy(env_a, lambda o: next(it_c), seed=12)
    assert not np.array_equal(obs_a, obs_c)


def test_unseeded_resets_follow_the_first_seed():
    def episodes(env):
        firsts = [env.reset(seed=3)[0]]
        for _ in range(3):
            env.reset()
            firsts.append(env.step(np.array([5.0, 5.0], dtype=np.float32))[0])
        return np.array(firsts)

    np.testing.assert_array_equal(episodes(KheperaEnv(CORRIDOR)), episodes(KheperaEnv(CORRIDOR)))


def braitenberg():
    ctl = Braitenberg()
    return lambda readings: np.asarray(ctl(readings), dtype=np.float32)


def random_walk():
    # seed 3 in the corridor: collisions, all three checkpoints and the goal (found by trying)
    actions = iter(np.random.default_rng(3).uniform(-3, 10, size=(400, 2)).astype(np.float32))
    return lambda readings: next(actions)


@pytest.mark.parametrize("world_name, make_policy, seed, steps", [
    ("arena", braitenberg, 4, 600),
    ("corridor", random_walk, 3, 400),
])
def test_episode_equals_simulate_and_rewards_sum_to_the_weighted_totals(
        world_name, make_policy, seed, steps):
    """Same seed, same commands: the env's episode is simulate()'s, reward for reward."""
    world = load_world(worlds.path(world_name))
    weights = RewardWeights(collisions=-3.0, distance=1.0, checkpoints=500.0)
    env = KheperaEnv(world, max_steps=steps, reward_weights=weights)
    obs, rewards, _, info = run_policy(env, make_policy(), seed=seed)
    trace = simulate(world, make_policy(), steps=steps, seed=seed)
    assert trace.checkpoints > 0 and trace.distance_cm > 0
    assert len(rewards) == len(trace.pose)
    np.testing.assert_array_equal(obs[:-1], trace.readings)
    np.testing.assert_allclose(info["pose"], trace.final_pose, atol=1e-6)
    assert info["collisions"] == trace.collision_steps
    assert info["checkpoints"] == trace.checkpoints
    assert info["distance_cm"] == pytest.approx(trace.distance_cm)
    total = (-3.0 * trace.collision_steps + 1.0 * trace.distance_cm
             + 500.0 * trace.checkpoints)
    assert rewards.sum() == pytest.approx(total, abs=1e-9)


def test_random_walk_case_covers_every_reward_term():
    trace = simulate(load_world(CORRIDOR), random_walk(), steps=400, seed=3)
    assert trace.collision_steps > 0 and trace.reached_goal


def test_collision_steps_cost_their_weight():
    # drive straight into the corridor's end wall and keep pushing
    env = KheperaEnv(CORRIDOR, noise=False, max_steps=60,
                     reward_weights=RewardWeights(collisions=-7.0, distance=0.0,
                                                  checkpoints=0.0))
    env.reset(seed=0)
    total, touching = 0.0, 0
    for _ in range(60):
        _, reward, _, _, info = env.step(np.array([-10.0, -10.0], dtype=np.float32))
        total += reward
        touching += info["touching"]
    assert info["collisions"] == touching > 0
    assert total == pytest.approx(-7.0 * touching)


def test_reaching_the_goal_terminates():
    # 9 units, not 10: at 8 mm per step the noise-free robot lands exactly on the gate at
    # x = 700, which khepsim.sim's strict crossing test does not count (reported)
    env = KheperaEnv(CORRIDOR, noise=False)
    obs, rewards, (terminated, truncated), info = run_policy(
        env, lambda o: np.array([9.0, 9.0], dtype=np.float32), seed=0)
    assert terminated and not truncated
    assert info["goal_step"] == len(rewards) - 1
    assert info["checkpoints"] == 3  # two gates and the goal
    assert rewards[-1] >= 500.0  # the goal's checkpoint is paid in the step that reaches it


def test_without_terminate_at_goal_the_episode_goes_on_to_the_limit():
    env = KheperaEnv(CORRIDOR, noise=False, terminate_at_goal=False, max_steps=200)
    _, rewards, (terminated, truncated), info = run_policy(
        env, lambda o: np.array([9.0, 9.0], dtype=np.float32), seed=0)
    assert not terminated and truncated and len(rewards) == 200
    assert info["goal_step"] is not None


def test_step_limit_truncates():
    env = KheperaEnv(CORRIDOR, max_steps=25)
    _, rewards, (terminated, truncated), info = run_policy(
        env, lambda o: np.zeros(2, dtype=np.float32), seed=1)
    assert truncated and not terminated and len(rewards) == 25 and info["step"] == 25


def test_rgb_frames():
    env = KheperaEnv("arena", render_mode="rgb_array", render_width=320)
    env.reset(seed=0)
    first = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    assert first.shape[1] == 320
    for _ in range(30):
        env.step(np.array([8.0, 6.0], dtype=np.float32))
    later = env.render()
    assert later.shape == first.shape and not np.array_equal(first, later)
    env.close()
    env.close()  # closing twice is allowed
    assert KheperaEnv(CORRIDOR).render() is None  # no render mode, no frames


def test_bad_settings():
    with pytest.raises(ValueError, match="render_mode"):
        KheperaEnv(CORRIDOR, render_mode="human")
    with pytest.raises(ValueError, match="max_steps"):
        KheperaEnv(CORRIDOR, max_steps=0)
    with pytest.raises(RuntimeError, match="reset"):
        KheperaEnv(CORRIDOR).step(np.zeros(2, dtype=np.float32))


def _weights(**terms):
    """Anything with the three episode weights (FitnessWeights checks its own)."""
    import types

    return types.SimpleNamespace(**{"collisions": -3.0, "distance": 1.0, "checkpoints": 500.0,
                                    **terms})


@pytest.mark.parametrize("weights, needle", [
    (_weights(), None),
    (_weights(distance=float("nan")), "reward_weights.distance"),
    (_weights(checkpoints=float("inf")), "reward_weights.checkpoints"),
    (_weights(collisions=1j), "reward_weights.collisions"),
])
def test_reward_weights_must_be_finite(weights, needle):
    if needle is None:
        KheperaEnv(CORRIDOR, reward_weights=weights)
        return
    with pytest.raises(ValueError, match=needle):
        KheperaEnv(CORRIDOR, reward_weights=weights)


def test_reward_weights_refuse_nan_and_complex_themselves():
    with pytest.raises(ValueError, match="reward_weights.collisions: expected a finite"):
        RewardWeights(collisions=float("nan"))
    with pytest.raises(ValueError, match="reward_weights.distance"):
        RewardWeights(distance=1 + 2j)


@pytest.mark.parametrize("action", [[1 + 2j, 3.0], np.array([1.0, 2.0], dtype=complex)])
def test_complex_actions_are_refused_not_truncated(action):
    env = KheperaEnv(CORRIDOR)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action: expected two finite numbers.*complex"):
        env.step(action)


@pytest.mark.parametrize("option, value", [("render_width", -3), ("render_width", 2.5),
                                           ("trail", -1), ("trail", "long")])
def test_bad_render_settings_name_the_parameter(option, value):
    with pytest.raises(ValueError, match=option):
        KheperaEnv(CORRIDOR, **{option: value})
