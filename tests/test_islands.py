"""The island model (``RunConfig.islands``, ``migrate_every``): demes bred apart, the
ring migration, and validation candidates from every deme."""

from __future__ import annotations

import random
from dataclasses import replace

import pytest
from support import ROOT, DiesAtGeneration

from evolution import EvaluationError, RunConfig, evolve, ga
from evolution.checkpoint import Checkpoint
from evolution.config import ConfigError

BASE = RunConfig(population=12, islands=3, elite=1, tournament=2, mutpb=0.0, cxpb=1.0)


def _population(config: RunConfig) -> list:
    """Deme k: every genome all k % 2 bits; fitness falling with the position."""
    cls = ga.individual_class(())
    size = config.population // config.islands
    pop = []
    for i in range(config.population):
        ind = cls([(i // size) % 2] * ga.evolving_bits(config))
        ind.fitness.values = (float(-i),)
        pop.append(ind)
    return pop


@pytest.mark.parametrize("seed", range(5))
def test_demes_breed_apart_until_they_migrate(seed):
    config = replace(BASE, migrate_every=4)
    tb = ga.make_toolbox(config)
    with ga.ga_random(random.Random(seed)):
        apart = ga.next_generation(tb, _population(config), config, generation=3)
        moved = ga.next_generation(tb, _population(config), config, generation=4)
    for k, deme in enumerate(ga.demes(apart, config)):
        assert {b for ind in deme for b in ind} == {k % 2}, f"deme {k} got genes of another"
    # along the ring, deme k's best replaces deme k+1's worst: deme 1 has zeros, 2 ones
    demes = ga.demes(moved, config)
    assert 0 in {b for ind in demes[1] for b in ind}
    assert 1 in {b for ind in demes[2] for b in ind}
    assert len(moved) == config.population


def test_every_deme_gives_validation_candidates(tmp_path):
    config = RunConfig(worlds=(str(ROOT / "worlds" / "corridor.json"),),
                       validate=("seeds=600-601,cols=3-3,rows=2-2,cell=150-150",),
                       validate_top=2, select_by="validation", population=12, islands=3,
                       migrate_every=2, generations=3, steps=100, seed=1, validate_every=4)
    with pytest.raises(EvaluationError):  # generation 0 evaluated, not yet validated
        evolve(config, tmp_path / "cut", log=None, backend=DiesAtGeneration(1))
    saved = Checkpoint.load(tmp_path / "cut")
    fitness = [e.fitness for e in saved.evaluations]  # generation 0's, by index
    for deme in range(3):  # the two fittest of each deme of 4, fittest first
        mine = [r.index for r in saved.pending_validation if r.index // 4 == deme]
        assert mine == sorted(range(4 * deme, 4 * deme + 4), key=lambda i: -fitness[i])[:2]
    assert len(saved.pending_validation) == 3 * 2
    result = evolve(config, tmp_path / "whole", log=None, workers=1)
    assert result.best.validation is not None


@pytest.mark.parametrize("change, field", [
    ({"islands": 5}, "islands"),  # not a divisor of 12
    ({"islands": 12}, "islands"),  # demes of one
    ({"islands": 6, "elite": 2}, "islands"),  # the elite fills a deme
    ({"islands": 6, "tournament": 3}, "islands"),
    ({"islands": 3, "validate_top": 5}, "validate_top"),
    ({"migrate_every": -1}, "migrate_every"),
    ({"objectives": ("checkpoints", "collisions"), "selection": "nsga2"}, "islands"),
])
def test_bad_islands_are_refused_by_name(change, field):
    with pytest.raises(ConfigError, match=field):
        replace(BASE, **change).check()
