"""The fuzzy GA's own algorithm (DEAP, the robust preset's operators) on the CMA-ES
method's network: which of the two makes the difference, the optimizer or the
controller it optimizes? (docs/methods.md)

The genome is the 90 weights of `mlp.MLPShape.kheperax` (8 hidden units) instead of
350 bits; everything else is the robust preset's GA: a population of ``population``
(default 50, as the cheap fuzzy restarts), tournaments of 3, an elite of 2, two-point
crossover with probability 0.5, and a mutation of each weight with probability 0.05
(DEAP's ``mutGaussian``, sigma 0.5, the CMA-ES method's initial step size; the first
generation is drawn from N(0, 0.5^2) too, CMA-ES's first distribution).

DEAP's operators draw from Python's ``random`` module: its state is swapped in around
the operators (`evolution.ga.ga_random`) and saved with the population every round.
"""

from __future__ import annotations

import random

import numpy as np
from deap import base, creator, tools

from ..ga import ga_random
from .base import MethodRun
from .cmaes import SIGMA0, stack
from .mlp import MLPPopulation, MLPShape

DEFAULT_POPULATION = 50
TOURNAMENT, ELITE, CXPB, INDPB = 3, 2, 0.5, 0.05

__all__ = ["DEFAULT_POPULATION", "stack", "train"]

if not hasattr(creator, "MLPWeights"):
    creator.create("MLPFitness", base.Fitness, weights=(1.0,))
    creator.create("MLPWeights", list, fitness=creator.MLPFitness)


def _offspring(pop: np.ndarray, fitness: np.ndarray) -> np.ndarray:
    """The next generation (n, 90): the elite, then tournament winners crossed and
    mutated (DEAP's selTournament, cxTwoPoint, mutGaussian on lists of weights)."""
    n = len(pop)
    order = np.argsort(-fitness, kind="stable")
    ranked = []
    for weights, value in zip(pop, fitness, strict=True):
        ind = creator.MLPWeights(float(w) for w in weights)
        ind.fitness.values = (float(value),)
        ranked.append(ind)
    parents = [list(p) for p in tools.selTournament(ranked, n - ELITE, TOURNAMENT)]
    for a, b in zip(parents[::2], parents[1::2], strict=False):
        if random.random() < CXPB:
            tools.cxTwoPoint(a, b)
    for p in parents:
        tools.mutGaussian(p, 0.0, SIGMA0, INDPB)
    return np.vstack([pop[order[:ELITE]], np.array(parents)])


def train(run: MethodRun) -> None:
    shape = MLPShape.kheperax(run.settings.hidden)
    n = run.settings.population or DEFAULT_POPULATION
    if run.method_state is None:
        rng = random.Random(run.settings.seed)
        pop = np.random.default_rng(run.settings.seed).normal(0, SIGMA0, (n, shape.n_params))
    else:
        pop, rng = run.method_state
    run.next_round_cost = run.schedule.round_cost(n)
    while run.can_go_on():
        nets = MLPPopulation(shape, pop)
        fitness = run.schedule.score(nets, n, run.state.round)
        order = np.argsort(-fitness, kind="stable")
        run.offer([nets.member(int(i)) for i in order], stack)
        with ga_random(rng):
            pop = _offspring(pop, fitness)
        run.round_done((pop, rng))
