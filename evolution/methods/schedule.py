"""The robust preset's training and validation, for any population of controllers.

Every method of the comparison (docs/methods.md) trains on what the fuzzy GA of
``--preset robust`` trains on: in round r (a GA's generation, a CMA-ES iteration, a
NEAT generation, a PPO rollout) the 8 of the 32 generated training mazes that the GA
draws in its generation r, from the same jittered start, with the same noise seeds and
2000-step episodes, scored by the episode terms of the same eq. (18) weights (the
collision, distance and checkpoint terms, and the smoothness terms where weighted; a
network has no rules to count, so those terms are 0). Its
candidates are validated as the GA's are: in the 48 validation mazes, 5000 steps, the
collision weight -16, and the final controller is the best by `generation.validation_key`.

A population is driven through the batched simulator: one `khepsim.simulate_population`
per world with one robot per candidate, never one robot at a time in Python. Every
robot-step simulated is charged to a `BudgetMeter`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from controllers.fitness import FitnessWeights, score_episode
from khepsim import World, simulate_population
from khepsim.trace import Trace

from ..config import RunConfig
from ..evaluator import episode_settings, noise_seed
from ..generation import WorldSet, load_world_set, validation_seed
from ..records import ValidationEpisode, ValidationResult
from ..worldset import drawn_worlds, start_pose

#: A population controller: readings (N, 8) in [0, 1023] -> wheel commands (N, 2), row i
#: driving robot i (`khepsim.simulate_population`).
PopulationController = Callable[[np.ndarray], np.ndarray]


@dataclass
class BudgetMeter:
    """Robot-steps spent (training and validation) against a budget.

    A robot-step is one robot advanced one 100 ms control step. An episode of N robots is
    charged N x the steps it ran (the batch runs until its last robot is done, as the GA's
    does), so the count is the simulator's work, the same for every method.
    """

    budget: int
    spent: int = 0

    def can_afford(self, robot_steps: int) -> bool:
        return self.spent + robot_steps <= self.budget

    def charge(self, traces: list[Trace]) -> None:
        """An episode batch: its robots x the steps it ran."""
        self.spent += len(traces) * max(t.steps_run for t in traces)

    def charge_steps(self, robot_steps: int) -> None:
        """Robot-steps simulated outside `Schedule` (a method stepping a `Simulation`)."""
        self.spent += int(robot_steps)


@dataclass(frozen=True)
class TrainingEpisode:
    """One training world of a round as the GA drives it: the world, its jittered start
    (x mm, y mm, heading deg) and one noise seed per candidate."""

    world: World
    start: np.ndarray
    seeds: list[int]


@dataclass
class Schedule:
    """Training rounds and validation of a run configured by ``config`` (a `RunConfig`,
    usually ``preset("robust", seed=S)``; only its worlds, steps, jitter, noise, robot,
    weights and validation settings are read)."""

    config: RunConfig
    meter: BudgetMeter
    worlds: WorldSet = field(init=False)

    def __post_init__(self) -> None:
        self.worlds = load_world_set(self.config)

    @property
    def worlds_per_round(self) -> int:
        return len(drawn_worlds(self.config, len(self.worlds.train), 0))

    def round_cost(self, n: int) -> int:
        """Robot-steps of one training round of n candidates (at most)."""
        return n * self.worlds_per_round * self.config.steps

    def episode(self, round_: int, k: int, n: int) -> TrainingEpisode:
        """The k-th of round ``round_``'s training worlds for n candidates: the GA's world,
        start and noise seeds of its generation ``round_``."""
        c = self.config
        w = drawn_worlds(c, len(self.worlds.train), round_)[k]
        world = self.worlds.train[w]
        start = start_pose(world, c, round_, w, self.worlds.grids[w], self.worlds.robot)
        return TrainingEpisode(world, start, [noise_seed(c.seed, round_, i, w)
                                              for i in range(n)])

    def validation_cost(self, n: int) -> int:
        """Robot-steps of validating n candidates (at most)."""
        return (n * len(self.worlds.validate) * self.config.validate_seeds
                * self.config.validation_steps)

    def score(self, controller: PopulationController, n: int, round_: int) -> np.ndarray:
        """Mean training fitness (n,) of n candidates (controller row i = candidate i) in
        round ``round_``'s worlds, as the GA scores its generation ``round_``."""
        c = self.config
        settings = episode_settings(c, self.worlds.robot)
        weights = c.training_weights(round_)
        total = np.zeros(n)
        for k in range(self.worlds_per_round):
            ep = self.episode(round_, k, n)
            traces = simulate_population(ep.world, controller, ep.seeds, settings=settings,
                                         record=False, start=ep.start)
            self.meter.charge(traces)
            total += [score_episode(weights, t, None).fitness for t in traces]
        return total / self.worlds_per_round

    def validate(self, controller: PopulationController, n: int) -> list[ValidationResult]:
        """n candidates in every validation world (`generation.score_validation`'s episodes:
        the same worlds, noise seeds, steps and weights)."""
        c = self.config
        settings = episode_settings(c, self.worlds.robot, validation=True)
        weights = c.validation_weights
        reps = c.validate_seeds
        episodes: list[list[tuple[str, int, Trace]]] = [[] for _ in range(n)]
        for v, world in enumerate(self.worlds.validate):
            seeds = [validation_seed(c.seed, v, r) for r in range(reps)]
            traces = simulate_population(world, _repeated(controller, reps), seeds * n,
                                         settings=settings, record=False)
            self.meter.charge(traces)
            for j in range(n):
                episodes[j] += [(world.name, s, t) for s, t in
                                zip(seeds, traces[j * reps:(j + 1) * reps], strict=True)]
        return [_result(e, weights) for e in episodes]


def _repeated(controller: PopulationController, reps: int) -> PopulationController:
    """Drives each candidate's row ``reps`` times: rows j * reps .. j * reps + reps - 1 are
    candidate j (its validation episodes)."""
    if reps == 1:
        return controller
    return controller.repeated(reps)


def _result(episodes: list[tuple[str, int, Trace]], weights: FitnessWeights
            ) -> ValidationResult:
    return ValidationResult.of_episodes(tuple(
        ValidationEpisode(name, seed, score_episode(weights, t, None))
        for name, seed, t in episodes))


__all__ = ["BudgetMeter", "PopulationController", "Schedule", "TrainingEpisode"]
