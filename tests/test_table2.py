"""The shipped Table II rule set: the recovered membership functions do what docs/table2.md
says (the part (a) statements it claims, the goal in three worlds, the state model and the
rule-7 knock-out). Kept short: 3 noise seeds where the docs report 10."""

from __future__ import annotations

import numpy as np
import pytest

import controllers
from controllers import FuzzyController, FuzzyPopulation, RuleBase, load_rules
from controllers.analysis import StateModel, StateNames, drop_rule, rule_alone_speeds
from khepsim import load_world, simulate, simulate_population

RULESETS = controllers.RULESETS_DIR


@pytest.fixture(scope="module")
def table2() -> RuleBase:
    return load_rules(RULESETS / "table2.rules")


def test_same_rules_as_the_assumed_version(table2):
    assumed = load_rules(RULESETS / "table2_assumed.rules")
    assert assumed.rules == table2.rules and str(assumed) == str(table2)
    assert not np.array_equal(assumed.input_terms, table2.input_terms)


def nearest(v: np.ndarray) -> np.ndarray:
    return np.floor(v + 0.5)


def test_part_a_statements_it_claims(table2):
    alphas = np.round(np.arange(0.025, 0.42501, 0.001), 3)
    v = rule_alone_speeds(table2, 2, alphas)
    left, right = nearest(v[:, 0]), nearest(v[:, 1])
    mid = (alphas > 0.23) & (alphas <= 0.35)
    assert np.all(left[mid] == right[mid])  # equal speeds for 0.23 < alpha <= 0.35
    assert (left[-1], right[-1]) == (5, 4)  # alpha = 0.425: left 5, right 4
    # unrounded: turns left at the bottom of the paper's range and right at the top, by
    # at least the analyser's 0.5 units (Fig. 18's two substates)
    assert v[0, 1] - v[0, 0] >= 0.5 and v[-1, 0] - v[-1, 1] >= 0.5
    assert np.all(np.diff(v[:, 0]) > 0)  # the left wheel speeds up with rule 2
    # rule 5 alone turns the robot left at every activation (Fig. 20)
    v5 = rule_alone_speeds(table2, 5, np.linspace(0.01, 1.0, 100))
    assert np.all(nearest(v5[:, 1]) > nearest(v5[:, 0]))


def test_part_a_statements_it_cannot_meet(table2):
    """What docs/table2.md says is not met: the right wheel never rounds to 5 under rule 2
    alone, so neither 'right 5 while turning left' nor 'left 2, right 5' holds."""
    v = rule_alone_speeds(table2, 2, np.round(np.arange(0.025, 0.42501, 0.001), 3))
    assert nearest(v[:, 1]).max() == 4
    assert not np.any((nearest(v[:, 0]) == 2) & (nearest(v[:, 1]) == 5))


@pytest.mark.parametrize("world", ["training", "new1", "new2"])
def test_reaches_the_goal(table2, world):
    seeds = [0, 1, 2]
    traces = simulate_population(load_world(world), FuzzyPopulation([table2] * len(seeds)),
                                 seeds, 5000, record=False)
    assert all(t.reached_goal for t in traces), [t.checkpoints for t in traces]
    assert sum(t.collision_steps for t in traces) <= 3


def test_state_model_in_training(table2):
    ctl = FuzzyController(table2)
    tr = simulate(load_world("training"), ctl, 5000, seed=0)
    assert tr.reached_goal
    fire = ctl.firing_strength(tr.readings)
    names = StateNames.load(RULESETS / "table2_states.json")
    states = StateModel.from_trace(fire, tr.commands, names, detail="rules")
    share = {s.label: s.share for s in states.states}
    carried = ("Corridor Passing", "Wall Following", "Collision Avoidance")
    assert all(share.get(k, 0) > 0.005 for k in carried), share
    assert sum(share.get(k, 0) for k in carried) >= 0.95, share
    # rules 1, 3, 4 and 6 take part in under 2% of the steps
    assert (fire[:, [0, 2, 3, 5]] > 0).any(axis=1).mean() < 0.02
    # Corridor Passing has both substates of Fig. 18 and switches between them
    sub = StateModel.from_trace(fire, tr.commands, names)
    left, right = "Corridor Passing / turn left", "Corridor Passing / turn right"
    assert {left, right} <= {s.label for s in sub.states}
    assert any({t.source, t.target} == {left, right} for t in sub.transitions)


def test_corridor_passing_toggles_with_both_walls_in_sight(table2):
    """Section VI-A in a corridor narrow enough for d0 and d5 to see both walls: rule 7 is
    off, Corridor Passing carries the run, rule 2's activation oscillates inside the
    paper's 0.025-0.425 across its 0.23 threshold, and the robot toggles between turning
    left and turning right (Fig. 18)."""
    seeds = [0, 1, 2]
    ctl = FuzzyController(table2)
    names = StateNames.load(RULESETS / "table2_states.json")
    left, right = "Corridor Passing / turn left", "Corridor Passing / turn right"
    traces = simulate_population(load_world("corridor_narrow"),
                                 FuzzyPopulation([table2] * len(seeds)), seeds, 2000)
    for t in traces:
        assert t.reached_goal and t.collision_steps == 0
        fire = ctl.firing_strength(t.readings)
        labels = np.asarray(StateModel.from_trace(fire, t.commands, names).labels)
        cp = np.char.startswith(labels.astype(str), "Corridor Passing / ")
        assert cp.mean() >= 0.95 and not (fire[:, 6] > 0).any()
        lo, hi = np.percentile(fire[cp, 1], [5, 95])
        assert 0.025 <= lo < 0.23 < hi <= 0.425
        turns = labels[(labels == left) | (labels == right)]
        assert min((turns == left).sum(), (turns == right).sum()) >= 0.03 * len(labels)
        assert (turns[1:] != turns[:-1]).sum() >= 10  # left <-> right, forward between


def test_cornering_with_both_walls_in_sight(table2):
    """Figs. 22-25 in a 90 mm corridor: Corridor Passing up to the corner, Wall Following
    (rule 7 joining rule 2) where the left wall opens, Corridor Passing again after it;
    without rule 7 most robots do not get round."""
    ctl = FuzzyController(table2)
    names = StateNames.load(RULESETS / "table2_states.json")
    tr = simulate(load_world("corner_narrow"), ctl, 1500, seed=0)
    assert tr.reached_goal and tr.collision_steps == 0
    labels = StateModel.from_trace(ctl.firing_strength(tr.readings), tr.commands, names,
                                   detail="rules").labels
    visits = [k for i, k in enumerate(labels) if i == 0 or labels[i - 1] != k]
    cp, wf = "Corridor Passing", "Wall Following"
    assert visits[0] == cp and visits[-1] == cp and wf in visits
    assert labels.count(cp) >= 0.7 * len(labels)
    seeds = list(range(10))
    traces = simulate_population(load_world("corner_narrow"),
                                 FuzzyPopulation([table2] * 10 + [drop_rule(table2, 7)] * 10),
                                 seeds * 2, 1500, record=False)
    assert all(t.reached_goal for t in traces[:10])
    assert sum(t.reached_goal for t in traces[10:]) <= 7


def test_without_rule_7_the_corner_fails(table2):
    seeds = [0, 1, 2]
    variants = [table2, drop_rule(table2, 7)]
    traces = simulate_population(load_world("training"),
                                 FuzzyPopulation([rb for rb in variants for _ in seeds]),
                                 seeds * 2, 3000, record=False)
    full, no7 = traces[:3], traces[3:]
    assert all(t.reached_goal for t in full)
    assert not any(t.reached_goal for t in no7)
    # it does not get past the first corner, which the full controller takes
    assert max(t.checkpoints for t in no7) < min(t.checkpoints for t in full)
