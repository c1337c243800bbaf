"""PPO (Stable-Baselines3) training one MLP policy on the GA's training episodes.

The environment (`ScheduleEpisodes`, an SB3 ``VecEnv``) is N robots in ONE
`khepsim.Simulation`, all in the same world, their episodes synchronous: every episode
batch runs exactly ``config.steps`` control steps (100 ms each) and then ends for all N
robots at once, as a truncation (``TimeLimit.truncated`` with ``terminal_observation``,
so PPO bootstraps the value there), and the next batch starts. Episode batch e belongs
to training round r = e // K (K: the worlds the schedule draws per round, 8 for the
robust preset) and runs in world k = e % K of that round's draw, from that round's
jittered start, robot i with the GA's noise seed of individual i: the episodes the GA
runs for its generation r (`schedule.Schedule.score`).

Observation: the readings / 1023, float32 (8,) in [0, 1]. Action: (v0, v1) / 10, a Box
[-1, 1] (SB3's advice for Gaussian policies: with the Box [-10, 10] the initial unit
standard deviation and the mean's learning speed are a tenth of the range); the robot
is driven by 10 x the action, clipped. Reward: the increment of the robot's running
fitness total with round r's training weights (collisions x collision steps + distance x
cm + checkpoints x checkpoints, as `khepsim.env.KheperaEnv` rewards), divided by
`REWARD_SCALE`. The total stops growing where the GA's episode would have ended (at the
goal; at the first collision where ``collision_ends_episode``): the robot drives on
unrewarded until the batch ends, so an episode's rewards x `REWARD_SCALE` sum to the
fitness the GA's `Schedule.score` gives the same commands. Every env step charges N
robot-steps to the run's meter.

`train` trains in rounds of K episode batches; after each it exports the deterministic
policy as an `mlp.MLPController` (8, 64, 64, 2; tanh, tanh, identity; input_scale
1/1023, output_scale 10: exactly SB3's ``predict(deterministic=True)`` x 10, which
clips to the Box as MLPController clips to [-10, 10]), offers it for validation and
checkpoints. The checkpoint holds the SB3 model (saved to bytes, inside the run's
state.pkl, which `MethodRun` writes atomically), the episode counter and the torch,
numpy and Python random states; a resumed run continues from the round it stopped
after with the same model, optimizer, episodes and random streams. It is not promised
to be bit-identical to an uninterrupted one (torch's kernels and thread counts may
differ between machines and runs), though on one machine it was.

Stable-Baselines3 and torch are the ``rl`` extra; this module imports them only when
used, and says ``pip install -e ".[rl]"`` (a `MethodError`) when they are missing.
"""

from __future__ import annotations

import io
import math
import random
import time
from dataclasses import replace
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np

from khepsim import Simulation
from khepsim.robot import MAX_COMMAND, MAX_READING

from ..evaluator import episode_settings
from .base import MethodError, MethodRun
from .cmaes import stack
from .mlp import MLPController, MLPShape
from .schedule import Schedule

if TYPE_CHECKING:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnv

#: Robots (parallel envs) when ``population`` is 0. The simulator's cost per robot-step
#: falls until about 64 robots (a step of 64 costs 6x one of 1), and SB3's own cost per
#: env step (policy forward, buffer) is shared by all N; more robots would mean fewer
#: policy updates per robot-step.
DEFAULT_POPULATION = 64
#: Rewards are divided by this: a checkpoint is worth 500 (~5 after scaling), a
#: collision step -6 (-0.06), a step's path 0.2/cm (at most ~0.002 per step), so that
#: returns and value targets are of order 1-100, where Adam's steps and the value loss
#: suit them. It scales every reward alike, so the best policy is unchanged.
REWARD_SCALE = 100.0
#: Control steps per env per rollout, at most: the largest divisor of a round's steps
#: (K x steps: 16000 for the robust preset, giving 250) not above it, so that rounds end
#: on rollout boundaries. 250 x 64 robots = 16000 transitions per update.
MAX_ROLLOUT_STEPS = 256
#: Minibatches per rollout (batch_size = rollout / 4: 4000 for 64 robots), large
#: batches because per-batch overhead, not arithmetic, dominates a 64-unit MLP on a CPU.
MINIBATCHES = 4
#: PPO's other settings: SB3's defaults (learning rate 3e-4, clip 0.2, GAE lambda 0.95,
#: value coefficient 0.5, gradient norm 0.5, no entropy bonus) but for gamma 0.995, a
#: horizon of ~200 steps (20 s, 1.6 m at full speed: past the next gate or two, which
#: 0.99's 100 steps may not reach), and 5 epochs per rollout, not 10: with rollouts of
#: 16000 samples the update is already half of a round's time (5 epochs of 4 minibatches
#: is the usual recipe of massively parallel PPO).
PPO_KWARGS = {"learning_rate": 3e-4, "n_epochs": 5, "gamma": 0.995, "gae_lambda": 0.95,
              "clip_range": 0.2, "ent_coef": 0.0, "vf_coef": 0.5, "max_grad_norm": 0.5}
#: Actor and critic of two hidden layers of 64 tanh units each (SB3's MlpPolicy
#: default), separate; the Gaussian's initial std exp(-0.5) = 0.6 of the half-range
#: (6 speed units: exploration enough to leave the start, not mostly clipped as at 1).
POLICY_KWARGS = {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "log_std_init": -0.5}
#: Torch threads: 1, since a 64-unit MLP gains nothing from a second one and the
#: machine's other core is then left to the simulator and other work.
TORCH_THREADS = 1


def _rl() -> tuple[Any, Any]:
    """(torch, stable_baselines3), or the one-line MethodError naming the extra."""
    try:
        import stable_baselines3
        import torch
    except ImportError:
        raise MethodError('method ppo: expected Stable-Baselines3 and torch (the "rl" '
                          'extra): pip install -e ".[rl]"') from None
    return torch, stable_baselines3


class _Episodes:
    """The methods of `ScheduleEpisodes` (`vec_env_class` mixes them into SB3's VecEnv,
    whose constructor and ``_get_indices`` they use)."""

    render_mode = None  # VecEnv's constructor asks

    def __init__(self, schedule: Schedule, n: int, episode: int = 0) -> None:
        from gymnasium import spaces

        self.schedule, self.config, self.worlds = schedule, schedule.config, schedule.worlds
        self.meter = schedule.meter
        ga = episode_settings(self.config, self.worlds.robot)
        self.ends_at_goal, self.ends_at_collision = ga.stop_at_goal, ga.stop_at_collision
        #: the robots run the whole horizon whatever happens to them
        self.sim_settings = replace(ga, stop_at_goal=False, stop_at_collision=False)
        self.steps = self.config.steps
        #: episode batches per training round (worlds drawn per round)
        self.per_round = schedule.worlds_per_round
        #: the episode batch running now (or started by the next `reset`)
        self.episode = episode
        self.sim: Simulation | None = None
        #: the mean fitness of each episode batch ended since it was last emptied
        self.fitness: list[float] = []
        self._actions = np.zeros((n, 2))
        super().__init__(n, spaces.Box(0.0, 1.0, (8,), np.float32),
                         spaces.Box(-1.0, 1.0, (2,), np.float32))

    def reset(self) -> np.ndarray:
        """Start episode batch ``episode`` (again, if it was running); observations (N, 8)."""
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._start()

    def _start(self) -> np.ndarray:
        r, k = divmod(self.episode, self.per_round)
        ep = self.schedule.episode(r, k, self.num_envs)
        self.weights = self.config.training_weights(r).reward_weights()
        self.sim = Simulation(ep.world, ep.seeds, self.sim_settings, start=ep.start)
        self.total = np.zeros(self.num_envs)  # the running fitness totals
        self.over = np.zeros(self.num_envs, dtype=bool)  # the GA's episode has ended
        self._returns = np.zeros(self.num_envs)
        self._t0 = time.perf_counter()
        return self._observation()

    @property
    def readings(self) -> np.ndarray:
        """The readings (N, 8) in [0, 1023] the robots see now (the observation x 1023)."""
        return self.sim.observe()

    def _observation(self) -> np.ndarray:
        return (self.sim.observe() / MAX_READING).astype(np.float32)

    def step_async(self, actions: np.ndarray) -> None:
        """Actions (N, 2) in [-1, 1]: the wheel commands / 10."""
        self._actions = np.asarray(actions, dtype=float).reshape(self.num_envs, 2)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        """One control step of every robot: (observations (N, 8), rewards (N,) float32,
        dones (N,), infos); at the horizon, dones are all True and the observations are
        the next batch's first ones."""
        sim = self.sim
        sim.step(self._actions * MAX_COMMAND)
        self.meter.charge_steps(self.num_envs)
        now = self.weights.total(sim.collisions, sim.distance_mm / 10.0, sim.checkpoints)
        now = np.where(self.over, self.total, now)
        reward = ((now - self.total) / REWARD_SCALE).astype(np.float32)
        self.total = now
        self._returns += reward
        self.over |= self._ended()
        obs = self._observation()
        if sim.t < self.steps:
            return obs, reward, np.zeros(self.num_envs, dtype=bool), [
                {} for _ in range(self.num_envs)]
        return self._next_batch(obs, reward)

    def _ended(self) -> np.ndarray:
        """Which robots' GA episodes have ended (it ends at the goal, as the GA's does,
        and at the first collision where the config says so)."""
        sim, ended = self.sim, np.zeros(self.num_envs, dtype=bool)
        if self.ends_at_goal:
            ended |= sim.goal_step >= 0
        if self.ends_at_collision:
            ended |= sim.collisions > 0
        return ended

    def _next_batch(self, obs: np.ndarray, reward: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        """End the batch at the horizon (a truncation for every robot) and start the next.
        ``info["fitness"]``: the robot's fitness total (unscaled, float64)."""
        wall = round(time.perf_counter() - self._t0, 6)
        infos = [{"terminal_observation": obs[i], "TimeLimit.truncated": True,
                  "fitness": float(self.total[i]),
                  "episode": {"r": float(self._returns[i]), "l": self.steps, "t": wall}}
                 for i in range(self.num_envs)]
        self.fitness.append(float(self.total.mean()))
        self.episode += 1
        return self._start(), reward, np.ones(self.num_envs, dtype=bool), infos

    def close(self) -> None:
        self.sim = None

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self, attr_name, value)  # one simulation holds every env's state

    def env_method(self, method_name: str, *args, indices: Any = None, **kwargs) -> list[Any]:
        method = getattr(self, method_name)
        return [method(*args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


@cache
def vec_env_class() -> type:
    """`ScheduleEpisodes`: `_Episodes` as an SB3 ``VecEnv`` (built on first use, so that
    this module imports without the ``rl`` extra)."""
    _rl()
    from stable_baselines3.common.vec_env import VecEnv

    doc = ("N robots in one Simulation, episode batches of the GA's training rounds, as an "
           "SB3 VecEnv (evolution.methods.ppo's docstring).")
    return type("ScheduleEpisodes", (_Episodes, VecEnv), {"__module__": __name__,
                                                            "__doc__": doc})


def make_env(schedule: Schedule, n: int, episode: int = 0) -> VecEnv:
    """N robots' episode batches of ``schedule``'s training rounds, from batch ``episode``
    (an SB3 ``VecEnv``; the module's docstring says what it observes and rewards)."""
    weights = schedule.config.weights
    if weights.wheel_change or weights.spin:
        raise MethodError("weights: expected no smoothness terms for method ppo (their "
                          "per-step means are not rewarded), got wheel_change "
                          f"{weights.wheel_change:g}, spin {weights.spin:g}")
    return vec_env_class()(schedule, n, episode)


def rollout_steps(round_steps: int) -> int:
    """Steps per env per rollout: the largest divisor of ``round_steps`` (K x steps) not
    above `MAX_ROLLOUT_STEPS`, so that a round is a whole number of rollouts."""
    return max(d for d in range(1, min(round_steps, MAX_ROLLOUT_STEPS) + 1)
               if round_steps % d == 0)


def new_model(env: VecEnv, seed: int) -> PPO:
    """A fresh SB3 PPO ("MlpPolicy", CPU) on ``env`` with this module's hyperparameters."""
    torch, sb3 = _rl()
    n_steps = rollout_steps(env.per_round * env.steps)
    batch = math.ceil(n_steps * env.num_envs / MINIBATCHES)
    return sb3.PPO("MlpPolicy", env, n_steps=n_steps, batch_size=batch, seed=seed,
                   device="cpu", verbose=0, **PPO_KWARGS,
                   policy_kwargs={**POLICY_KWARGS, "activation_fn": torch.nn.Tanh})


def export(model: PPO) -> MLPController:
    """The deterministic policy of a PPO model as an MLPController: the features (the
    observation as it is) -> ``mlp_extractor.policy_net`` -> ``action_net`` (the Gaussian's
    mean), no squashing, x 10; SB3's predict clips it to the Box, MLPController to the
    wheel range, the same thing."""
    torch, _ = _rl()
    policy = model.policy
    hidden = list(policy.mlp_extractor.policy_net)
    linears = [m for m in hidden if isinstance(m, torch.nn.Linear)] + [policy.action_net]
    if (not all(isinstance(m, torch.nn.Linear) for m in linears) or len(hidden)
            != 2 * (len(linears) - 1) or not all(isinstance(m, torch.nn.Tanh)
                                                 for m in hidden[1::2])):
        got = [type(m).__name__ for m in hidden]
        raise MethodError(f"ppo: expected a policy of Linear and Tanh layers, got {got}")
    params = [t.detach().cpu().numpy().astype(float).ravel() for m in linears
              for t in (m.weight, m.bias)]
    sizes = (linears[0].in_features, *(m.out_features for m in linears))
    shape = MLPShape(sizes, ("tanh",) * (len(linears) - 1) + ("identity",))
    return MLPController(shape, np.concatenate(params), 1.0 / MAX_READING, MAX_COMMAND)


def save_state(model: PPO, env: VecEnv) -> dict:
    """What a resumed run needs: the model (SB3's zip, as bytes), the episode counter and
    the random states (torch's, numpy's global one, Python's)."""
    torch, _ = _rl()
    buf = io.BytesIO()
    model.save(buf)
    return {"model": buf.getvalue(), "episode": env.episode,
            "torch_rng": torch.get_rng_state().numpy().tobytes(),
            # SB3 draws its minibatches from numpy's global generator
            "numpy_rng": np.random.get_state(),  # noqa: NPY002
            "python_rng": random.getstate()}


def load_state(state: dict, env: VecEnv) -> PPO:
    """The model of `save_state` on ``env``, with the random streams where they were."""
    torch, sb3 = _rl()
    model = sb3.PPO.load(io.BytesIO(state["model"]), env=env, device="cpu")
    torch.set_rng_state(torch.frombuffer(bytearray(state["torch_rng"]), dtype=torch.uint8))
    np.random.set_state(state["numpy_rng"])  # noqa: NPY002
    random.setstate(state["python_rng"])
    return model


def train(run: MethodRun) -> None:
    """Spend ``run``'s budget in rounds of K episode batches of N robots (N = population,
    or `DEFAULT_POPULATION`), offering the deterministic policy after each."""
    torch, _ = _rl()
    torch.set_num_threads(TORCH_THREADS)
    n = run.settings.population or DEFAULT_POPULATION
    state = run.method_state
    env = make_env(run.schedule, n, state["episode"] if state else 0)
    model = load_state(state, env) if state else new_model(env, run.settings.seed)
    round_steps = env.per_round * env.steps
    run.next_round_cost = n * round_steps
    while run.can_go_on():
        if env.episode != run.state.round * env.per_round:
            raise MethodError(f"ppo: the checkpoint's episode batch {env.episode} is not "
                              f"the start of round {run.state.round}")
        model.learn(total_timesteps=n * round_steps, reset_num_timesteps=False)
        run.say(f"round {run.state.round}: mean training fitness "
                 f"{np.mean(env.fitness):.0f} (the stochastic policy's; {n} robots x "
                 f"{len(env.fitness)} worlds)")
        env.fitness.clear()
        run.offer([export(model)], stack)
        run.round_done(save_state(model, env))


__all__ = ["DEFAULT_POPULATION", "REWARD_SCALE", "export", "make_env", "new_model",
           "rollout_steps", "stack", "train", "vec_env_class"]
