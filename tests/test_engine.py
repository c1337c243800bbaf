"""The fast engine: firing strengths, batches, populations, properties."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import skfuzzy as fuzz
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import (
    FuzzyController,
    FuzzyPopulation,
    Rule,
    RuleBase,
    decode_genome,
    random_genome,
)
from controllers.rulebase import membership

genomes = st.binary(min_size=44, max_size=44).map(
    lambda b: np.unpackbits(np.frombuffer(b, dtype=np.uint8))[:350]
)
# tiny readings give tiny cut levels (exact in both methods), but below ~1e-300 they
# become subnormal floats, which carry fewer digits: keep them out
readings = st.lists(st.one_of(st.just(0.0), st.floats(1e-200, 1023)), min_size=8,
                    max_size=8).map(np.array)


def aimed_readings(rb: RuleBase, rng: np.random.Generator, n: int) -> np.ndarray:
    """Readings inside the supports of random rules, so that rules fire."""
    x = rng.uniform(0, 1023, (n, 8))
    for k in range(n):
        for r in rng.choice(rb.n_rules, size=min(2, rb.n_rules), replace=False):
            for i, t in rb.rules[r].conditions:
                lo, _, hi = rb.input_terms[i, t]
                x[k, i] = rng.uniform(lo, hi)
    return x


def trimf_firing(rb: RuleBase, x: np.ndarray) -> np.ndarray:
    """Firing strengths by skfuzzy.trimf and min, independent of the engine."""
    return np.array([
        min(fuzz.trimf(np.array([x[i]]), rb.input_terms[i, t])[0] for i, t in r.conditions)
        for r in rb.rules
    ])


def test_firing_strength_is_min_of_trimf_memberships():
    rng = np.random.default_rng(0)
    for _ in range(100):
        rb = decode_genome(random_genome(rng))
        if not rb.rules:
            continue
        x = np.vstack([aimed_readings(rb, rng, 5), rb.input_terms[:, :, 1].T])
        ctrl = FuzzyController(rb)
        for row in x:
            np.testing.assert_allclose(ctrl.firing_strength(row), trimf_firing(rb, row),
                                       rtol=0, atol=1e-13)


def test_firing_strength_shapes():
    rb = decode_genome(random_genome(1))
    ctrl = FuzzyController(rb)
    assert ctrl.firing_strength(np.zeros(8)).shape == (rb.n_rules,)
    assert ctrl.firing_strength(np.zeros((7, 8))).shape == (7, rb.n_rules)
    assert ctrl(np.zeros(8)).shape == (2,)
    assert ctrl(np.zeros((7, 8))).shape == (7, 2)


def test_batch_equals_single():
    rng = np.random.default_rng(1)
    for _ in range(30):
        rb = decode_genome(random_genome(rng))
        x = aimed_readings(rb, rng, 12) if rb.rules else rng.uniform(0, 1023, (12, 8))
        for method in ("partition", "general"):
            ctrl = FuzzyController(rb, method=method)
            v, w = ctrl.evaluate(x)
            for k in range(len(x)):
                vk, wk = ctrl.evaluate(x[k])
                np.testing.assert_array_equal(vk, v[k])
                np.testing.assert_array_equal(wk, w[k])


def test_population_equals_single_controllers():
    rng = np.random.default_rng(2)
    g = random_genome(rng, n=40)
    pop = FuzzyPopulation.from_genomes(g)
    rbs = pop.rulebases
    x = np.array([aimed_readings(rb, rng, 1)[0] if rb.rules else rng.uniform(0, 1023, 8)
                  for rb in rbs])
    v, w = pop.evaluate(x)
    assert v.shape == (40, 2) and w.shape == (40, max(rb.n_rules for rb in rbs))
    for k, rb in enumerate(rbs):
        vk, wk = FuzzyController(rb).evaluate(x[k])
        np.testing.assert_array_equal(vk, v[k])
        np.testing.assert_array_equal(wk, w[k, : rb.n_rules])
        assert np.all(w[k, rb.n_rules:] == 0)
    np.testing.assert_array_equal(pop(x), v)
    np.testing.assert_array_equal(pop.firing_strength(x), w)
    np.testing.assert_array_equal(pop.n_rules, [rb.n_rules for rb in rbs])
    assert len(pop) == 40 and pop.method == "partition"


def test_general_population_with_mixed_rule_bases():
    rng = np.random.default_rng(3)
    rbs = [decode_genome(random_genome(rng)) for _ in range(6)]
    odd = rbs[0].output_terms.copy()
    odd[0, 1] = [-9, -2, 1]  # no longer eq. (4): the population needs the general method
    rbs[0] = RuleBase(rbs[0].input_terms, odd, rbs[0].rules)
    pop = FuzzyPopulation(rbs)
    assert pop.method == "general"
    x = rng.uniform(0, 1023, (6, 8))
    v = pop(x)
    for k, rb in enumerate(rbs):
        np.testing.assert_allclose(v[k], FuzzyController(rb, method="general")(x[k]),
                                   rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="partition"):
        FuzzyPopulation(rbs, method="partition")


def test_empty_rule_base_and_empty_population():
    rb = decode_genome("0" * 350)
    ctrl = FuzzyController(rb)
    np.testing.assert_array_equal(ctrl(np.full(8, 500.0)), [0.0, 0.0])
    assert ctrl.firing_strength(np.zeros(8)).shape == (0,)
    pop = FuzzyPopulation([rb, rb])
    assert pop.firing_strength(np.zeros((2, 8))).shape == (2, 0)
    assert FuzzyPopulation([])(np.zeros((0, 8))).shape == (0, 2)


def test_bad_shapes_raise():
    ctrl = FuzzyController(decode_genome(random_genome(0)))
    with pytest.raises(ValueError, match="shape"):
        ctrl(np.zeros(7))
    pop = FuzzyPopulation.from_genomes(random_genome(0, n=3))
    with pytest.raises(ValueError, match=r"\(3, 8\)"):
        pop(np.zeros((2, 8)))
    with pytest.raises(ValueError, match="method"):
        FuzzyController(ctrl.rulebase, method="grid")


def test_single_rule_gives_the_centroid_of_the_clipped_term():
    rb0 = decode_genome(random_genome(4))
    rb = RuleBase(rb0.input_terms, rb0.output_terms, (Rule(((2, 1),), (0, 2)),))
    a, p, c = rb.input_terms[2, 1]
    x = np.zeros(8)
    x[2] = a + 0.37 * (p - a)  # F membership 0.37
    grid = np.linspace(-10, 10, 2_000_001)
    for o, t in enumerate((0, 2)):
        mf = np.minimum(membership(grid, rb.output_terms[o, t]), 0.37)
        ref = (grid * mf).sum() / mf.sum()
        assert abs(FuzzyController(rb)(x)[o] - ref) < 1e-5


def test_tiny_cut_levels_are_exact():
    """A cut of ~1e-60 still has the whole base of its term: centroid = base midpoint."""
    rb0 = decode_genome(random_genome(4))
    rb = RuleBase(rb0.input_terms, rb0.output_terms, (Rule(((3, 1),), (1, 2)),))
    x = np.zeros(8)
    x[3] = 1e-58  # F membership ~1e-60
    lo, _, hi = rb.output_terms[0, 1]
    lo1, _, hi1 = rb.output_terms[1, 2]
    for method in ("partition", "general"):
        v = FuzzyController(rb, method=method)(x)
        np.testing.assert_allclose(v, [(lo + hi) / 2, (lo1 + hi1) / 2], rtol=0, atol=1e-12)


def test_readings_are_clipped_like_skfuzzy():
    rb = decode_genome(random_genome(6))
    ctrl = FuzzyController(rb)
    x = np.array([-50, 2000, 500, 1023, 0, 1e6, -1e6, 300.0])
    np.testing.assert_array_equal(ctrl(x), ctrl(np.clip(x, 0, 1023)))


def test_engine_creates_no_skfuzzy_object():
    code = (
        "import sys, numpy as np, controllers as c\n"
        "pop = c.FuzzyPopulation.from_genomes(c.random_genome(0, n=4))\n"
        "pop(np.zeros((4, 8)))\n"
        "c.load_controller('table2')(np.zeros(8))\n"
        "assert 'skfuzzy' not in sys.modules and 'matplotlib' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=_repo_root())


def _repo_root() -> str:
    from pathlib import Path

    return str(Path(__file__).resolve().parents[1])


# -- hypothesis properties --------------------------------------------------------


@settings(max_examples=150, deadline=None)
@given(genomes, st.lists(readings, min_size=1, max_size=4))
def test_commands_in_range_and_methods_agree(g, xs):
    rb = decode_genome(g)
    x = np.array(xs)
    v, w = FuzzyController(rb).evaluate(x)
    assert np.all(np.isfinite(v)) and np.all(np.abs(v) <= 10)
    assert np.all((w >= 0) & (w <= 1))
    np.testing.assert_allclose(FuzzyController(rb, method="general")(x), v, rtol=0, atol=1e-9)
    fires = w.max(axis=1, initial=0) > 0
    assert np.all(v[~fires] == 0)


@settings(max_examples=100, deadline=None)
@given(genomes, readings, st.randoms(use_true_random=False))
def test_rule_order_and_duplicates_do_not_matter(g, x, rnd):
    rb = decode_genome(g)
    rules = list(rb.rules)
    rnd.shuffle(rules)
    shuffled = RuleBase(rb.input_terms, rb.output_terms, tuple(rules + rules[:2]))
    np.testing.assert_allclose(FuzzyController(shuffled)(x), FuzzyController(rb)(x),
                               rtol=0, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(genomes, readings)
def test_mirrored_rule_base_mirrors_commands(g, x):
    """Swapping v0 and v1 in every rule (and their terms) swaps the commands."""
    rb = decode_genome(g)
    swapped = RuleBase(rb.input_terms, rb.output_terms[::-1],
                       tuple(Rule(r.conditions, r.outputs[::-1]) for r in rb.rules))
    np.testing.assert_allclose(FuzzyController(swapped)(x), FuzzyController(rb)(x)[::-1],
                               rtol=0, atol=1e-12)
