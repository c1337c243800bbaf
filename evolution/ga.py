"""The paper's genetic algorithm on DEAP's toolbox: bit-string genomes, tournament
selection, two-point crossover, bit-flip mutation and an elite kept unchanged (the
operators are settings, `evolution.operators`); or NSGA-II over terms of eq. (18).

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
from functools import lru_cache

import numpy as np
from deap import algorithms, base, creator, tools
from deap.tools.emo import assignCrowdingDist

from controllers import GENOME_BITS, RuleBase, encode_genome
from controllers.fitness import Evaluation
from controllers.genome import MAX_RULES, RULES_OFFSET, genome_to_str, toggle_position
from controllers.rulebase import (
    INPUT_UNIVERSE,
    N_INPUTS,
    N_OUTPUTS,
    OUTPUT_UNIVERSE,
    grid_points,
    partition_terms,
)

from .config import RunConfig
from .limits import OBJECTIVES
from .operators import register_operators

if not hasattr(creator, "FuzzyFitness"):
    creator.create("FuzzyFitness", base.Fitness, weights=(1.0,))
    # ``evaluation``: the Evaluation an individual got when it was evaluated (None
    # before); it travels with the individual through cloning and selection.
    creator.create("Genome", list, fitness=creator.FuzzyFitness, evaluation=None)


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


def rule_bits(rulebase: RuleBase) -> str:
    """Genome bits 60-349 (290 characters '0'/'1') that encode ``rulebase``'s rules.

    Its membership functions play no part (they need not lie on the genome's grid):
    with ``RunConfig.fix_rules`` evolution supplies them.
    """
    if rulebase.n_rules > MAX_RULES:
        raise ValueError(f"{rulebase.n_rules} rules do not fit the genome's {MAX_RULES} slots")

    def neutral(lo: float, hi: float, n: int) -> np.ndarray:
        g = grid_points(lo, hi)
        return np.tile(partition_terms(lo, hi, g[3], g[6]), (n, 1, 1))

    placeholder = RuleBase(neutral(*INPUT_UNIVERSE, N_INPUTS), neutral(*OUTPUT_UNIVERSE, N_OUTPUTS),
                           rulebase.rules)
    return genome_to_str(encode_genome(placeholder))[RULES_OFFSET:]


def evolving_bits(config: RunConfig) -> int:
    """Length of an individual: the whole genome, or its 60 membership-function bits
    when the rules are fixed (``config.fix_rules``)."""
    return RULES_OFFSET if config.fix_rules else GENOME_BITS


#: Genome positions of the rules' toggle bits (an input takes part in a condition).
_TOGGLES = frozenset(toggle_position(r, i) for r in range(MAX_RULES) for i in range(N_INPUTS))


def individual_class(objectives: tuple[str, ...] = ()) -> type:
    """The DEAP individual class of a run: ``creator.Genome`` (one fitness value, eq. (18),
    maximized), or for NSGA-II a class whose fitness has one weight per objective, +1.0
    for a term maximized and -1.0 for one minimized (`config.OBJECTIVES`)."""
    if not objectives:
        return creator.Genome
    name = "Genome_" + "_".join(objectives)
    if not hasattr(creator, name):
        fitness = "Fitness_" + "_".join(objectives)
        creator.create(fitness, base.Fitness,
                       weights=tuple(float(OBJECTIVES[o]) for o in objectives))
        creator.create(name, list, fitness=getattr(creator, fitness), evaluation=None)
    return getattr(creator, name)


#: The Evaluation field of each objective.
_TERM = {"checkpoints": "checkpoints", "collisions": "collisions", "distance": "distance_cm",
         "rules": "rules", "fuzzy_sets": "fuzzy_sets", "wheel_change": "wheel_change",
         "spin": "spin"}


def fitness_class(objectives: tuple[str, ...] = ()) -> type:
    """The DEAP fitness class of `individual_class`'s individuals."""
    individual_class(objectives)
    return creator.FuzzyFitness if not objectives else getattr(
        creator, "Fitness_" + "_".join(objectives))


def objective_values(evaluation: Evaluation, objectives: tuple[str, ...]) -> tuple[float, ...]:
    """The fitness values of an evaluation: the terms of eq. (18) named by ``objectives``
    (unweighted: DEAP's weights give the senses; wheel_change and spin: the smoothness
    means, speed units per step), or (fitness,) for a single-objective run."""
    if not objectives:
        return (float(evaluation.fitness),)
    return tuple(float(getattr(evaluation, _TERM[o])) for o in objectives)


def random_individual(n_bits: int, toggle_p: float, cls: type | None = None) -> list:
    """A random individual: every bit fair, but each toggle bit 1 with ``toggle_p``.

    toggle_p = 0.5 is a uniformly random genome (the paper); smaller gives rules with
    fewer conditions, which fire more often.
    """
    toggles = _TOGGLES if n_bits == GENOME_BITS else frozenset()
    return (cls or creator.Genome)(int(random.random() < toggle_p) if k in toggles
                                   else random.randint(0, 1) for k in range(n_bits))


def make_toolbox(config: RunConfig) -> base.Toolbox:
    """Initialisation and the operators ``config`` names (`operators.register_operators`);
    "mutation 0.05" is read as ``config.mutation`` says."""
    n_bits = evolving_bits(config)
    cls = individual_class(config.objectives)
    tb = base.Toolbox()
    if config.init_toggle_p == 0.5:  # the paper's uniform genomes, drawn as before
        tb.register("bit", random.randint, 0, 1)
        tb.register("individual", tools.initRepeat, cls, tb.bit, n_bits)
    elif cls is creator.Genome:
        tb.register("individual", random_individual, n_bits, config.init_toggle_p)
    else:
        tb.register("individual", random_individual, n_bits, config.init_toggle_p, cls)
    tb.register("population", tools.initRepeat, list, tb.individual)
    register_operators(tb, config, n_bits)
    return tb


def demes(population: list, config: RunConfig) -> list[list]:
    """The population's ``config.islands`` demes: equal consecutive slices."""
    size = len(population) // config.islands
    return [population[k * size:(k + 1) * size] for k in range(config.islands)]


def next_generation(tb: base.Toolbox, population: list, config: RunConfig,
                    generation: int = 1) -> list:
    """Offspring of an evaluated population (bred for ``generation``).

    Islands (``config.islands`` > 1): each deme bred on its own, as below, after the
    ring migration of the generations that have one (``config.migrate_every``).

    One objective: the elite unchanged, the rest bred from ``tb.select``'s parents; every
    member, the elite included, is evaluated again afterwards with fresh noise, which is
    why the paper's best fitness oscillates. NSGA-II: as many offspring as survivors, bred
    from ``tb.parents`` (selTournamentDCD); the survivors keep their evaluations and are
    chosen again from survivors and offspring (`survivors`).
    """
    # varAnd mutates each offspring with probability mutpb: the per-individual reading.
    # Per bit, every offspring goes through mutFlipBit, whose indpb is mutpb.
    mutpb = 1.0 if config.mutation == "per-bit" else config.mutpb
    if config.objectives:
        # The crowding distances of the survivors' own fronts, computed here rather than
        # kept from the last survivor selection, so that a resumed run has them too.
        for front in tools.sortNondominated(population, len(population)):
            assignCrowdingDist(front)
        return algorithms.varAnd(tb.parents(population, len(population)), tb, config.cxpb,
                                 mutpb)
    if config.islands > 1:
        islands = [list(d) for d in demes(population, config)]
        if config.migrate_every and generation % config.migrate_every == 0:
            tools.migRing(islands, 1, tools.selBest, replacement=tools.selWorst)
        return [ind for deme in islands for ind in _bred(tb, deme, config, mutpb)]
    return _bred(tb, population, config, mutpb)


def _bred(tb: base.Toolbox, population: list, config: RunConfig, mutpb: float) -> list:
    """One population's (or deme's) next generation: its elite and the offspring of
    ``tb.select``'s parents."""
    elite = [tb.clone(ind) for ind in tools.selBest(population, config.elite)]
    parents = tb.select(population, len(population) - config.elite)
    offspring = algorithms.varAnd(parents, tb, config.cxpb, mutpb)
    return elite + offspring


def survivors(tb: base.Toolbox, parents: list, offspring: list, config: RunConfig) -> list:
    """The population after a generation was evaluated: the offspring themselves, or for
    NSGA-II ``tb.select`` (selNSGA2) of ``config.population`` from parents and offspring
    together (which keeps the best fronts: NSGA-II's elitism)."""
    if not config.objectives:
        return offspring
    return tb.select(parents + offspring, config.population)


def genomes_array(population: list, config: RunConfig) -> np.ndarray:
    """Population (list of N individuals) -> (N, 350) uint8 genomes: with fixed rules,
    each individual's membership-function bits followed by the fixed rule bits."""
    bits = np.asarray(population, dtype=np.uint8).reshape(len(population), -1)
    if not config.fix_rules:
        return bits
    return np.hstack([bits, np.tile(bits_array(config.fix_rules), (len(population), 1))])


@lru_cache(maxsize=16)
def bits_array(bits: str) -> np.ndarray:
    """A string of '0'/'1' as a read-only uint8 array, parsed once per string (the fixed
    rule bits of a run, its restarts' genomes)."""
    array = np.frombuffer(bits.encode("ascii"), dtype=np.uint8) - ord("0")
    array.flags.writeable = False
    return array


def from_bitstring(bits: str, cls: type | None = None) -> list:
    """A DEAP individual (of ``cls``, default ``creator.Genome``) from a string of '0'/'1'
    (as checkpoints store it)."""
    return (cls or creator.Genome)(int(c) for c in bits)


def to_bitstring(individual: list) -> str:
    """The inverse of `from_bitstring`: an individual (350 or 60 bits) as '0'/'1'."""
    return "".join("1" if b else "0" for b in individual)


def statistics() -> tools.Statistics:
    """DEAP statistics over Evaluations' fitness of eq. (18): avg, std, min, max (also in a
    multi-objective run, whose individuals' fitness holds the objectives)."""
    stats = tools.Statistics(key=lambda ev: ev.fitness)
    stats.register("avg", np.mean)
    stats.register("std", np.std)
    stats.register("min", np.min)
    stats.register("max", np.max)
    return stats
