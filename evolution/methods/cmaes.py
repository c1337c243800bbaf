"""CMA-ES (`cma`, Hansen's pycma) evolving the weights of a fixed-topology network.

The network is Kheperax's default policy shape (`mlp.MLPShape.kheperax`: 8 readings, one
hidden layer of ``hidden`` tanh units, 2 tanh outputs scaled to the wheel range; 90
weights for 8 hidden units). Each iteration asks pycma for lambda weight vectors, drives
all of them at once in the round's training mazes (`schedule.Schedule.score`: one
batched episode per maze) and tells pycma their negated fitness (it minimizes). The
round's best go to validation as the GA's do.

pycma draws its samples from numpy's global generator, seeded by its ``seed`` option;
the generator's state is saved with the strategy after every round, so a resumed run
draws what the uninterrupted one would have.
"""

from __future__ import annotations

import numpy as np

from .base import MethodRun
from .mlp import MLPPopulation, MLPShape

#: lambda when ``population`` is 0: larger than pycma's default (17 for 90 weights),
#: because the fitness of one round (8 of 32 mazes, noise) is noisy, and a batch of 50
#: robots costs about as much per step as one of 17.
DEFAULT_POPULATION = 50
#: The initial step size, in weight units: a tanh unit of inputs in [0, 1] is neither
#: saturated nor flat within one sigma of zero.
SIGMA0 = 0.5


def stack(controllers: list) -> MLPPopulation:
    """One population controller of MLP controllers of one shape."""
    first = controllers[0]
    return MLPPopulation(first.shape, np.stack([c.params for c in controllers]),
                         first.input_scale, first.output_scale)


def train(run: MethodRun) -> None:
    import cma

    shape = MLPShape.kheperax(run.settings.hidden)
    lam = run.settings.population or DEFAULT_POPULATION
    if run.method_state is None:
        es = cma.CMAEvolutionStrategy(np.zeros(shape.n_params), SIGMA0, {
            "popsize": lam, "seed": run.settings.seed + 1, "verbose": -9,
            "maxiter": np.inf, "tolfun": 0, "tolx": 0, "tolstagnation": np.inf,
            "tolflatfitness": np.inf})
    else:
        es, rng_state = run.method_state
        np.random.set_state(rng_state)  # noqa: NPY002 (pycma samples from it)
    run.next_round_cost = run.schedule.round_cost(lam)
    while run.can_go_on():
        x = np.array(es.ask())
        pop = MLPPopulation(shape, x)
        fitness = run.schedule.score(pop, lam, run.state.round)
        es.tell(list(x), list(-fitness))
        order = np.argsort(-fitness, kind="stable")
        run.offer([pop.member(int(i)) for i in order], stack)
        run.round_done((es, np.random.get_state()))  # noqa: NPY002
