"""NEAT (neat-python) evolving the topology and weights of feed-forward networks.

Each round is one NEAT generation: the whole population is driven at once in the round's
training mazes (`schedule.Schedule.score` of one `neat_net.NEATPopulation`), each genome
is given its mean fitness, and neat-python speciates and reproduces
(``Population.run(fitness, 1)``). The round's networks go to validation best first, as
the GA's do. The networks start as neat's ``full_direct`` 8 x 2 (a Braitenberg vehicle's
wiring with random weights) and grow hidden nodes; every node is neat's ``tanh``
(tanh(2.5 z)), so the outputs are in [-1, 1] before the scaling to wheel commands.

Reproducibility: neat-python draws from Python's global `random`, seeded here by the
run's seed. After every round the population (genomes, species, neat's config with its
node counter, the innovation tracker) and ``random.getstate()`` are pickled to bytes,
saved as the method's state, and the next round starts from those bytes, resumed or not.
(Pickling neat 2.0's genome config and species set advances their live key counters,
so a run that went on with its live objects would name its new nodes and species
otherwise than a resumed one.)
"""

from __future__ import annotations

import os
import pickle
import random
import tempfile

import numpy as np

from .base import MethodRun
from .neat_net import NEATController, NEATPopulation

#: The population when ``population`` is 0: neat-python's usual size, and the GA's.
DEFAULT_POPULATION = 100

#: neat-python's settings, by section (``pop_size`` is the run's). Structural mutation
#: rates as in neat-python's examples; one elite per species and species of one allowed,
#: so that no number of species can ask for more genomes than the population has (neat
#: raises then); two species kept whatever their stagnation, so the run never dies out.
SETTINGS = {
    "NEAT": {"fitness_criterion": "max", "fitness_threshold": 1e30,
             "no_fitness_termination": True, "reset_on_extinction": True},
    "DefaultGenome": {
        "num_inputs": 8, "num_outputs": 2, "num_hidden": 0, "feed_forward": True,
        "initial_connection": "full_direct",
        "compatibility_disjoint_coefficient": 1.0, "compatibility_weight_coefficient": 0.5,
        "conn_add_prob": 0.5, "conn_delete_prob": 0.3,
        "node_add_prob": 0.2, "node_delete_prob": 0.1,
        "activation_default": "tanh", "activation_options": "tanh",
        "activation_mutate_rate": 0.0,
        "aggregation_default": "sum", "aggregation_options": "sum",
        "aggregation_mutate_rate": 0.0,
        "bias_init_mean": 0.0, "bias_init_stdev": 1.0, "bias_max_value": 30.0,
        "bias_min_value": -30.0, "bias_mutate_power": 0.5, "bias_mutate_rate": 0.7,
        "bias_replace_rate": 0.1,
        # response fixed at 1: with a free bias and weights it only rescales them
        "response_init_mean": 1.0, "response_init_stdev": 0.0, "response_max_value": 30.0,
        "response_min_value": -30.0, "response_mutate_power": 0.0,
        "response_mutate_rate": 0.0, "response_replace_rate": 0.0,
        "weight_init_mean": 0.0, "weight_init_stdev": 1.0, "weight_max_value": 30.0,
        "weight_min_value": -30.0, "weight_mutate_power": 0.5, "weight_mutate_rate": 0.8,
        "weight_replace_rate": 0.1,
        "enabled_default": True, "enabled_mutate_rate": 0.01,
    },
    "DefaultSpeciesSet": {"compatibility_threshold": 3.0},
    "DefaultStagnation": {"species_fitness_func": "max", "max_stagnation": 20,
                          "species_elitism": 2},
    "DefaultReproduction": {"elitism": 1, "survival_threshold": 0.2, "min_species_size": 1},
}


def neat_config(pop_size: int, **genome: object):
    """neat-python's Config of `SETTINGS`, ``pop_size`` genomes, with ``genome``
    overriding DefaultGenome items (tests use other activations and mutation rates).

    neat 2.0 reads its config from a file only: the text is written to a temporary one.
    """
    import neat

    sections = {**SETTINGS, "NEAT": {**SETTINGS["NEAT"], "pop_size": pop_size},
                "DefaultGenome": {**SETTINGS["DefaultGenome"], **genome}}
    text = "".join(f"[{name}]\n" + "".join(f"{k} = {v}\n" for k, v in items.items()) + "\n"
                   for name, items in sections.items())
    fd, path = tempfile.mkstemp(suffix=".ini", prefix="neat-")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        return neat.Config(neat.DefaultGenome, neat.DefaultReproduction,
                           neat.DefaultSpeciesSet, neat.DefaultStagnation, path)
    finally:
        os.unlink(path)


def stack(controllers: list) -> NEATPopulation:
    """One population controller of NEAT controllers."""
    return NEATPopulation(controllers)


def train(run: MethodRun) -> None:
    """Spends ``run``'s budget in NEAT generations (module docstring); the caller's
    ``random`` state is given back at the end."""
    import neat

    outer = random.getstate()
    try:
        n = run.settings.population or DEFAULT_POPULATION
        state = run.method_state
        if state is None:
            random.seed(run.settings.seed)
            state = _save(neat.Population(neat_config(n)))
        run.next_round_cost = run.schedule.round_cost(n)
        while run.can_go_on():
            pop = _restore(state)
            run.offer(_generation(run, pop), stack)
            state = _save(pop)
            run.next_round_cost = run.schedule.round_cost(len(pop.population))
            run.round_done(state)
    finally:
        random.setstate(outer)


def _generation(run: MethodRun, pop) -> list[NEATController]:
    """One NEAT generation of ``pop`` (neat's ``Population.run`` for one): its networks
    scored, then the next bred. The networks scored, best first."""
    scored: list[tuple[float, NEATController]] = []
    pop.run(lambda genomes, config: scored.extend(_evaluate(run, genomes, config)), 1)
    fitness = np.array([f for f, _ in scored])
    return [scored[i][1] for i in np.argsort(-fitness, kind="stable")]


def _evaluate(run: MethodRun, genomes: list, config) -> list[tuple[float, NEATController]]:
    """Scores a generation ((genome id, genome) pairs) in one batched `Schedule.score`,
    sets each genome's fitness; (fitness, controller) per genome, in their order."""
    controllers = [NEATController.from_genome(g, config) for _, g in genomes]
    kept = random.getstate()  # whatever the simulation draws, neat's stream goes on as saved
    fitness = run.schedule.score(NEATPopulation(controllers), len(controllers),
                                 run.state.round)
    random.setstate(kept)
    for (_, g), f in zip(genomes, fitness, strict=True):
        g.fitness = float(f)
    return list(zip((float(f) for f in fitness), controllers, strict=True))


def _save(pop) -> bytes:
    """A neat Population and Python's random state, as neat's Checkpointer keeps them."""
    return pickle.dumps((pop.config, pop.population, pop.species, pop.generation,
                         pop.reproduction.innovation_tracker, random.getstate()))


def _restore(state: bytes):
    """The Population `_save` pickled, with ``random`` where it was (neat's
    ``Checkpointer.restore_checkpoint``: the saved innovation tracker replaces the new)."""
    import neat

    config, population, species, generation, tracker, rng = pickle.loads(state)
    random.setstate(rng)
    pop = neat.Population(config, (population, species, generation))
    pop.reproduction.innovation_tracker = tracker
    config.genome_config.innovation_tracker = tracker
    return pop
