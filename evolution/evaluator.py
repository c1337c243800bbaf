"""Evaluating genomes: decode, drive the whole batch through the world at once, score.

An individual's noise stream is seeded by (run seed, generation, index in the
population) and by nothing else, so its fitness is the same alone, in a batch of
any size, on any worker.

Episodes run by one `khepsim.SimulationSettings`; a run's settings become one in one place,
`episode_settings` (RunConfig's ``collision_ends_episode`` is the episode's
``stop_at_collision``). This module is ``evolution.evaluator``: the name
``evolution.evaluate`` is the function `evaluate`, which no submodule shadows.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from controllers import FuzzyPopulation, RuleBase, decode_genome
from controllers.fitness import Evaluation, FitnessWeights, score_episode
from khepsim import Khepera, RayCaster, SimulationSettings, World, load_world, simulate_population
from khepsim.episode import from_keywords

if TYPE_CHECKING:
    from .config import RunConfig


def episode_settings(config: RunConfig, robot: Khepera | None = None, *,
                     validation: bool = False) -> SimulationSettings:
    """The episodes of a run, as `SimulationSettings`: the one place a `RunConfig` becomes them.

    Training episodes run ``config.steps`` and end at a collision if
    ``config.collision_ends_episode``; validation episodes (``validation``) run
    ``config.validation_steps`` and always their full length.
    """
    return SimulationSettings(
        steps=config.validation_steps if validation else config.steps,
        noise=config.noise,
        robot=robot or Khepera(),
        stop_at_collision=config.collision_ends_episode and not validation,
    )


def noise_seed(run_seed: int, generation: int, index: int, world: int = 0) -> int:
    """The noise seed of individual ``index`` of ``generation`` in training world ``world``
    of the run seeded ``run_seed`` (world 0's seeds are those of a one-world run)."""
    key = [run_seed, generation, index] + ([world] if world else [])
    return int(np.random.SeedSequence(key).generate_state(1)[0])


#: Decoded genomes kept per process. A generation repeats many of the last one's genomes
#: (the elite, offspring neither crossed nor mutated) and validation drives the same few
#: in every world; decoding one costs about 0.5 ms, as much as ~100 robot-steps.
DECODE_CACHE_SIZE = 4096


@lru_cache(maxsize=DECODE_CACHE_SIZE)
def _decode_cached(bits: bytes) -> RuleBase:
    # RuleBase is immutable, so one object may serve every episode that drives it
    return decode_genome(np.frombuffer(bits, dtype=np.uint8))


def decode_genomes(genomes: np.ndarray) -> list[RuleBase]:
    """Rule bases of genomes (N, 350) uint8, each decoded once per process (LRU cache)."""
    return [_decode_cached(g.tobytes()) for g in np.ascontiguousarray(genomes, dtype=np.uint8)]


class Evaluator:
    """Scores batches of genomes in one world, episodes run by ``settings`` (default
    ``SimulationSettings()``); one lives in each worker process.

    The sensors' culling grid is built once and reused; Box2D worlds are built fresh
    for every episode (they do not pickle, so only genomes and seeds travel).
    """

    def __init__(self, world: World | str | Path, settings: SimulationSettings | None = None,
                 weights: FitnessWeights | None = None, no_rule: str = "zero") -> None:
        if settings is not None and not isinstance(settings, SimulationSettings):
            raise TypeError(f"settings: expected a khepsim.SimulationSettings, got "
                            f"{type(settings).__name__}")
        self.settings = settings or SimulationSettings()
        self.robot = self.settings.robot
        self.world = world if isinstance(world, World) else load_world(world, robot=self.robot)
        self.weights = weights or FitnessWeights()
        self.no_rule = no_rule
        self._caster = RayCaster(self.world, self.robot)

    def __call__(self, genomes: np.ndarray, seeds: Sequence[int],
                 start: np.ndarray | None = None) -> list[Evaluation]:
        """Genomes (N, 350) of 0/1 with one noise seed each -> N Evaluations.

        ``start``: the start pose (3,) x mm, y mm, heading deg (default: the world's).
        """
        genomes = np.asarray(genomes, dtype=np.uint8).reshape(len(seeds), -1)
        rulebases = decode_genomes(genomes)
        traces = simulate_population(
            self.world, FuzzyPopulation(rulebases, no_rule=self.no_rule), list(seeds),
            settings=self.settings, record=False, caster=self._caster, start=start,
        )
        return [score_episode(self.weights, tr, rb)
                for rb, tr in zip(rulebases, traces, strict=True)]


def evaluate(genomes: np.ndarray | Sequence[Sequence[int]], world: World | str | Path,
             steps: int = 5000, seed: int = 0, *, generation: int = 0,
             weights: FitnessWeights | None = None, noise: bool = True,
             no_rule: str = "zero", settings: SimulationSettings | None = None
             ) -> list[Evaluation]:
    """Fitness and its five terms for each genome, as the GA scores them.

    Args:
        genomes: (N, 350) bits.
        world: a World or a world file.
        steps, noise: of the episodes; or ``settings`` (`khepsim.SimulationSettings`) for
            all of them (not both: a keyword other than its default beside it raises
            TypeError).
        seed, generation: with each genome's index, fix its noise stream.
    """
    settings = from_keywords(settings, steps=steps, noise=noise)
    genomes = np.asarray(genomes, dtype=np.uint8)
    seeds = [noise_seed(seed, generation, i) for i in range(len(genomes))]
    return Evaluator(world, settings, weights, no_rule)(genomes, seeds)
