"""The paper's genetic algorithm on DEAP's toolbox: bit-string genomes, tournament
selection, two-point crossover, bit-flip mutation and an elite kept unchanged.

DEAP's operators draw from Python's ``random`` module. The GA's stream is a
``random.Random`` of its own, seeded once per run and saved in every checkpoint, and
swapped into the module only while the operators run (`ga_random`): other code in the
process draws from the module too (an in-process Dask scheduler picks the worker to
gather from with ``random.choice``), and must not shift the GA's draws.
"""

from __future__ import annotations

import random
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from deap import algorithms, base, creator, tools

from controllers import GENOME_BITS

from .config import RunConfig

if not hasattr(creator, "FuzzyFitness"):
    creator.create("FuzzyFitness", base.Fitness, weights=(1.0,))
    creator.create("Genome", list, fitness=creator.FuzzyFitness)


@contextmanager
def ga_random(rng: random.Random) -> Iterator[None]:
    """Run DEAP's operators on ``rng``'s stream; the module's own stream is left as it was.

    Call it only between generations, when no evaluation is in flight.
    """
    outside = random.getstate()
    random.setstate(rng.getstate())
    try:
        yield
    finally:
        rng.setstate(random.getstate())
        random.setstate(outside)


def make_toolbox(config: RunConfig) -> base.Toolbox:
    """Operators for ``config``; "mutation 0.05" is read as ``config.mutation`` says."""
    tb = base.Toolbox()
    tb.register("bit", random.randint, 0, 1)
    tb.register("individual", tools.initRepeat, creator.Genome, tb.bit, GENOME_BITS)
    tb.register("population", tools.initRepeat, list, tb.individual)
    tb.register("mate", tools.cxTwoPoint)
    if config.mutation == "per-bit":
        tb.register("mutate", tools.mutFlipBit, indpb=config.mutpb)
    else:
        tb.register("mutate", tools.mutFlipBit, indpb=config.mut_bits / GENOME_BITS)
    tb.register("select", tools.selTournament, tournsize=config.tournament)
    return tb


def next_generation(tb: base.Toolbox, population: list, config: RunConfig) -> list:
    """Offspring of an evaluated population: the elite unchanged, the rest bred.

    Every member, the elite included, is evaluated again afterwards with fresh noise,
    which is why the paper's best fitness oscillates.
    """
    elite = [tb.clone(ind) for ind in tools.selBest(population, config.elite)]
    parents = tb.select(population, len(population) - config.elite)
    # varAnd mutates each offspring with probability mutpb: the per-individual reading.
    # Per bit, every offspring goes through mutFlipBit, whose indpb is mutpb.
    mutpb = 1.0 if config.mutation == "per-bit" else config.mutpb
    offspring = algorithms.varAnd(parents, tb, config.cxpb, mutpb)
    return elite + offspring


def genomes_array(population: list) -> np.ndarray:
    """Population (list of N bit lists) -> (N, 350) uint8."""
    return np.asarray(population, dtype=np.uint8).reshape(len(population), GENOME_BITS)


def from_bitstring(bits: str) -> list:
    """A DEAP individual from a genome string of '0'/'1' (as checkpoints store it)."""
    return creator.Genome(int(c) for c in bits)


def statistics() -> tools.Statistics:
    """DEAP statistics over the fitness: avg, std, min, max."""
    stats = tools.Statistics(key=lambda ind: ind.fitness.values[0])
    stats.register("avg", np.mean)
    stats.register("std", np.std)
    stats.register("min", np.min)
    stats.register("max", np.max)
    return stats
