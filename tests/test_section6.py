"""controllers.analysis.section6: the numbers docs/section6.md reports are measured right."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import controllers
from controllers import RuleBase, load_rules
from controllers.analysis import section6
from controllers.rulebase import Rule


@pytest.fixture(scope="module")
def ms():
    return section6


@pytest.fixture(scope="module")
def table2() -> RuleBase:
    return load_rules(controllers.RULESETS_DIR / "table2.rules")


def test_rule_alone_fires_at_the_asked_activation_with_two_conditions(ms, table2) -> None:
    # rule 7 has three conditions (d0 = VF, d4 = F, d5 = C), so min() of three flanks
    alphas = np.array([0.05, 0.3, 0.8, 1.0])
    v = ms.rule_alone_speeds(table2, 7, alphas)
    assert v.shape == (4, 2) and np.all(v[:, 1] > v[:, 0])  # BH left, F right: turns left


def test_thresholds_of_rule_2_match_its_speeds(ms, table2) -> None:
    th = ms.rule_thresholds(table2, 2)
    assert 0 < th.left < th.equal < th.right < 1
    below, at, right, left = ms.rule_alone_speeds(
        table2, 2, [th.equal - 0.001, th.equal, th.right, th.left])
    assert below[1] > below[0] and at[0] >= at[1]
    assert right[0] - right[1] >= 0.5 and left[1] - left[0] >= 0.5
    after = ms.rule_alone_speeds(table2, 2, [th.left + 0.001, th.right - 0.001])
    assert after[0, 1] - after[0, 0] < 0.5 and after[1, 0] - after[1, 1] < 0.5


def test_thresholds_when_the_wheels_never_cross(ms, table2) -> None:
    rule5 = ms.rule_thresholds(table2, 5)  # BH / F: a left spin at every activation
    assert rule5.equal is None and rule5.right is None and rule5.left == 1.0
    same = Rule(((4, 0),), (2, 2))  # v0 = v1 = F: both wheels the same term
    rb = RuleBase(table2.input_terms, np.stack([table2.output_terms[1]] * 2), (same,))
    th = ms.rule_thresholds(rb, 1)
    assert th.equal == pytest.approx(0.0005) and th.right is None and th.left is None


def test_best_window(ms) -> None:
    mask = np.zeros(50, dtype=bool)
    mask[[3, 20, 21, 22, 23, 30]] = True
    assert ms.best_window(mask, 5) == 19  # the earliest window holding 20-23
    assert ms.best_window(mask[:4], 10) == 0


def test_shares_runs_and_switches(ms) -> None:
    labels = list("AAABAACCCA")
    assert ms.shares(labels, 0, 9) == {"A": 0.6, "C": 0.3, "B": 0.1}
    assert ms.visit_runs(labels, 0, 9) == [("A", 0, 2), ("B", 3, 3), ("A", 4, 5),
                                           ("C", 6, 8), ("A", 9, 9)]
    # a one-step visit joins the one before, and then equal neighbours merge
    assert ms.visit_runs(labels, 0, 9, min_steps=2) == [("A", 0, 5), ("C", 6, 9)]
    assert ms.switches(labels, "A", "B") == 2 and ms.switches(labels, "B", "C") == 0
    assert ms.only_after(labels, 0, 8, "C") == 6 and ms.only_after(labels, 0, 9, "C") is None


def test_alternations_skip_other_labels_and_paper_bands(ms) -> None:
    labels = list("LFFRRFLRFF")  # L R L R, with forward steps between
    assert ms.alternations(labels, "L", "R") == 3
    assert ms.switches(labels, "L", "R") == 1  # only 6-7 is direct
    assert ms.alternations(list("LLFL"), "L", "R") == 0
    # section VI-A: left at or below 0.23, right above 0.35, forward between
    bands = ms.paper_bands(np.array([0.025, 0.23, 0.2301, 0.35, 0.3501, 0.9]))
    assert bands.tolist() == ["turn left", "turn left", "forward", "forward", "turn right",
                              "turn right"]
    assert ms.band_shares_text(bands[1:]) == "turn left 20.0%, forward 40.0%, turn right 40.0%"


def test_bands_and_speeds_near(ms) -> None:
    act = np.array([0.1, 0.2, 0.4, 0.43, 0.9, 0.41])
    motion = ["turn left", "turn left", "turn right", "turn right", "turn right", "forward"]
    mask = np.array([True, True, True, True, True, False])
    assert ms.bands(act, motion, mask) == {"turn left": (2, 0.1, 0.2),
                                           "turn right": (3, 0.4, 0.9)}
    cmd = np.array([[0, 0], [0, 0], [5, 4], [4, 4], [9, 9], [7, 7]], dtype=float)
    assert ms.mean_speeds_near(act, cmd, mask, 0.425) == (2, 4.5, 4.0)
    assert ms.mean_speeds_near(act, cmd, mask, 0.7) is None


def test_turned_deg_unwraps_and_turn_outcome(ms) -> None:
    h = np.array([170.0, -170.0, -100.0])  # +20 across the wrap, then +70 more
    pose = np.column_stack([np.zeros(3), np.zeros(3), h])
    assert ms.turned_deg(pose) == pytest.approx(90.0)
    runs = [SimpleNamespace(pose=pose, distance_cm=10.0, collision_steps=2),
            SimpleNamespace(pose=pose[:1], distance_cm=0.0, collision_steps=0)]
    out = ms.turn_outcome(runs, direction=+1)
    assert out.robots == 2 and out.share_round == 0.5 and out.turned_mean == 45.0
    assert ms.turn_outcome(runs, direction=-1).share_round == 0.0
    assert out.distance_cm == 5.0 and out.collision_steps == 1.0
