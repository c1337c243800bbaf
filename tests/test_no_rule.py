"""The no_rule setting: what a controller commands where none of its rules fire."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from controllers import (
    FuzzyController,
    FuzzyPopulation,
    encode_genome,
    load_controller,
    parse_rules,
)
from controllers.rulebase import grid_points
from evolution import Checkpoint, ConfigError, RunConfig, evaluate, evolve
from khepsim import simulate

ROOT = Path(__file__).resolve().parents[1]
_V = grid_points(-10.0, 10.0)  # on the genome's grid, so the rule base is a genome too
RULES = parse_rules(f"""
input d0, d1, d2, d3, d4, d5, d6, d7: partition 341 682
output v0, v1: partition {float(_V[3])!r} {float(_V[6])!r}
IF d4 is VF THEN v0 is FH and v1 is F
""")
FIRES = np.zeros(8)           # d4 = 0: VF, the rule fires fully
QUIET = np.full(8, 1023.0)    # d4 = 1023: VC, no rule fires


def test_zero_is_the_default_and_hold_keeps_the_last_command():
    zero = FuzzyController(RULES)
    hold = FuzzyController(RULES, no_rule="hold")
    first = hold(FIRES)
    assert np.all(first != 0) and np.array_equal(first, zero(FIRES))
    assert np.array_equal(zero(QUIET), [0.0, 0.0])
    assert np.array_equal(hold(QUIET), first) and np.array_equal(hold(QUIET), first)
    hold.reset()
    assert np.array_equal(hold(QUIET), [0.0, 0.0])
    steps = hold(np.stack([FIRES, QUIET, QUIET]))  # a (T, 8) batch is T consecutive steps
    assert np.array_equal(steps, [first, first, first])


def test_population_holds_per_row():
    pop = FuzzyPopulation([RULES, RULES], no_rule="hold")
    a = pop(np.stack([FIRES, QUIET]))
    assert np.all(a[0] != 0) and np.array_equal(a[1], [0.0, 0.0])
    b = pop(np.stack([QUIET, QUIET]))
    assert np.array_equal(b, a)
    with pytest.raises(ValueError, match="no_rule"):
        FuzzyPopulation([RULES], no_rule="keep")


def test_each_episode_starts_afresh():
    from khepsim import load_world

    world = load_world(ROOT / "worlds" / "corridor.json")
    ctl = FuzzyController(RULES, no_rule="hold")
    a = simulate(world, ctl, steps=200, seed=1)
    b = simulate(world, ctl, steps=200, seed=1)  # the held command of run a is forgotten
    assert np.array_equal(a.pose, b.pose)


def test_evaluation_uses_the_setting():
    """The rule turns right until the right wall is near: then zero stops, hold goes on."""
    genome = encode_genome(RULES)
    corridor = ROOT / "worlds" / "corridor.json"
    zero, = evaluate([genome], corridor, steps=300, noise=False)
    hold, = evaluate([genome], corridor, steps=300, noise=False, no_rule="hold")
    assert zero.collisions == 0 and hold.collisions > 0
    assert hold.distance_cm > zero.distance_cm


def test_run_setting_is_checked_and_kept(tmp_path):
    cfg = RunConfig(worlds=(str(ROOT / "worlds" / "corridor.json"),), population=4, generations=1,
                    steps=50, seed=3)
    with pytest.raises(ConfigError, match="no_rule"):
        evolve(replace(cfg, no_rule="sometimes"), tmp_path / "bad", workers=1, log=None)
    evolve(replace(cfg, no_rule="hold"), tmp_path / "hold", workers=1, log=None)
    assert Checkpoint.load(tmp_path / "hold").config.no_rule == "hold"
    # best.json says how its controller was evolved, so that it loads to drive so
    assert load_controller(tmp_path / "hold" / "best.json").no_rule == "hold"
