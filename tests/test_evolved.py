"""The shipped evolved controllers still do what the reproduction measured.

If a change to the simulator breaks this, the model changed: re-run
scripts/reproduce.py and ship the new controllers with the new numbers.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from controllers import FuzzyPopulation, load_controller, load_rulebase
from khepsim import load_world, simulate_population

ROOT = Path(__file__).resolve().parents[1]
EVOLVED = ROOT / "controllers" / "evolved"


@pytest.mark.parametrize("seed", [0, 2])
def test_evolved_controller_reaches_the_goal_in_training_and_unseen_worlds(seed):
    rb = load_rulebase(EVOLVED / f"paper_seed{seed}.rules")
    assert load_controller(EVOLVED / f"paper_seed{seed}.genome.json").rulebase == rb
    for world_name in ("training", "new2"):
        world = load_world(ROOT / "worlds" / f"{world_name}.json")
        traces = simulate_population(world, FuzzyPopulation([rb] * 4), [0, 1, 2, 3], 5000)
        reached = sum(t.reached_goal for t in traces)
        assert reached >= 3, f"seed{seed} reached the goal of {world_name} {reached}/4 times"
