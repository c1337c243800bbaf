"""Evaluating genomes: decode, drive the whole batch through the world at once, score.

An individual's noise stream is seeded by (run seed, generation, index in the
population) and by nothing else, so its fitness is the same alone, in a batch of
any size, on any worker.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np

from controllers import FuzzyPopulation, RuleBase, decode_genome
from controllers.fitness import Evaluation, FitnessWeights, score_episode
from khepsim import Khepera, RayCaster, World, load_world, simulate_population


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
    """Scores batches of genomes in one world; one lives in each worker process.

    The sensors' culling grid is built once and reused; Box2D worlds are built fresh
    for every episode (they do not pickle, so only genomes and seeds travel).
    """

    def __init__(self, world: World | str | Path, steps: int = 5000,
                 weights: FitnessWeights | None = None, noise: bool = True,
                 robot: Khepera | None = None, no_rule: str = "zero",
                 stop_at_collision: bool = False) -> None:
        self.robot = robot or Khepera()
        self.world = world if isinstance(world, World) else load_world(world, robot=self.robot)
        self.steps = steps
        self.weights = weights or FitnessWeights()
        self.noise = noise
        self.no_rule = no_rule
        self.stop_at_collision = stop_at_collision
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
            self.steps, self.noise,
            robot=self.robot, record=False, caster=self._caster, start=start,
            stop_at_collision=self.stop_at_collision,
        )
        return [score_episode(self.weights, tr, rb)
                for rb, tr in zip(rulebases, traces, strict=True)]


def evaluate(genomes: np.ndarray | Sequence[Sequence[int]], world: World | str | Path,
             steps: int = 5000, seed: int = 0, *, generation: int = 0,
             weights: FitnessWeights | None = None, noise: bool = True,
             no_rule: str = "zero") -> list[Evaluation]:
    """Fitness and its five terms for each genome, as the GA scores them.

    Args:
        genomes: (N, 350) bits.
        world: a World or a world file.
        seed, generation: with each genome's index, fix its noise stream.
    """
    genomes = np.asarray(genomes, dtype=np.uint8)
    seeds = [noise_seed(seed, generation, i) for i in range(len(genomes))]
    return Evaluator(world, steps, weights, noise, no_rule=no_rule)(genomes, seeds)
