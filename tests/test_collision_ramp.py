"""The collision-weight ramp (``RunConfig.w_collisions_final``): each generation's training
fitness uses the ramped weight and nothing else changes; no ramp is the plain run."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from support import ROOT

from evolution import RunConfig
from evolution.config import ConfigError
from evolution.generation import load_world_set, score_generation
from evolution.parallel import SerialBackend

CONFIG = RunConfig(worlds=(str(ROOT / "worlds" / "corridor.json"),), population=6,
                   generations=5, steps=200, seed=3, init_toggle_p=0.15, no_rule="hold")


def _scores(config: RunConfig, generation: int):
    rng = np.random.default_rng(0)
    genomes = rng.integers(0, 2, size=(config.population, 350), dtype=np.uint8)
    return score_generation(SerialBackend(), load_world_set(config), config, genomes,
                            generation).evaluations


@pytest.mark.parametrize("generation", [0, 2, 4])
def test_each_generation_scores_with_its_ramped_weight_and_the_same_episodes(generation):
    ramp = replace(CONFIG, w_collisions_final=-30.0)
    plain, ramped = _scores(CONFIG, generation), _scores(ramp, generation)
    w = CONFIG.weights
    expected_weight = w.collisions + (-30.0 - w.collisions) * generation / 4
    for p, r in zip(plain, ramped, strict=True):
        assert (p.collisions, p.distance_cm, p.checkpoints, p.rules) == (
            r.collisions, r.distance_cm, r.checkpoints, r.rules)
        # the same episode, re-weighted: only the collision term moves
        assert r.fitness == pytest.approx(p.fitness + (expected_weight - w.collisions)
                                          * p.collisions, abs=1e-9)
    assert any(p.collisions for p in plain), "no collision: the test would not see a ramp"


def test_a_ramp_to_the_same_weight_is_the_plain_run():
    same = replace(CONFIG, w_collisions_final=CONFIG.weights.collisions)
    assert [e.fitness for e in _scores(same, 3)] == [e.fitness for e in _scores(CONFIG, 3)]


@pytest.mark.parametrize("value", [float("nan"), "strong", 1e300, True])
def test_a_bad_final_weight_is_refused_by_name(value):
    with pytest.raises(ConfigError, match="^w_collisions_final: expected a number"):
        replace(CONFIG, w_collisions_final=value).check()


def test_after_the_last_generation_the_weight_stays_at_its_final_value():
    ramp = replace(CONFIG, w_collisions_final=-30.0)
    # the rounds of evolution.methods may outnumber the GA's generations
    assert [ramp.training_weights(g).collisions for g in (4, 5, 400)] == [-30.0] * 3
