"""RuleBase and Rule: validation, equality, counts, rendering, membership, plotting."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import skfuzzy as fuzz

from controllers import Rule, RuleBase, decode_genome, load_rules, plot_membership, random_genome
from controllers.rulebase import membership, partition_terms


def base() -> RuleBase:
    return decode_genome(random_genome(0))


def test_rule_normalises_and_validates():
    r = Rule(((7, 3), (2, 2), (5, 0)), (0, 1))
    assert r.conditions == ((2, 2), (5, 0), (7, 3)) and r.inputs == (2, 5, 7)
    assert r == Rule(((5, 0), (2, 2), (7, 3)), (0, 1))
    assert str(r) == "IF (d2 = C) and (d5 = VF) and (d7 = VC) THEN (v0 = BH) and (v1 = B)"
    for bad in [((), (0, 0)), (((1, 0), (1, 2)), (0, 0)), (((8, 0),), (0, 0)),
                (((0, 4),), (0, 0)), (((0, 0),), (0, 4)), (((0, 0),), (0,))]:
        with pytest.raises(ValueError):
            Rule(*bad)
    assert Rule(((np.int64(3), np.uint8(1)),), (np.int8(2), 3)).conditions == ((3, 1),)


def test_rulebase_validates_terms():
    rb = base()
    cases = {
        "a <= b <= c": (0, 1, [0, 500, 400]),
        "zero-width": (0, 1, [300, 300, 300]),
        "universe": (0, 1, [-1, 0, 300]),
        "finite": (0, 1, [0, np.nan, 300]),
    }
    for message, (v, t, abc) in cases.items():
        terms = rb.input_terms.copy()
        terms[v, t] = abc
        with pytest.raises(ValueError, match=message):
            RuleBase(terms, rb.output_terms, rb.rules)
    out = rb.output_terms.copy()
    out[1, 3] = [5, 10, 11]
    with pytest.raises(ValueError, match=r"v1 term FH .* universe \[-10.0, 10.0\]"):
        RuleBase(rb.input_terms, out, rb.rules)
    with pytest.raises(ValueError, match="shape"):
        RuleBase(rb.input_terms[:7], rb.output_terms, rb.rules)
    with pytest.raises(TypeError):
        RuleBase(rb.input_terms, rb.output_terms, ("IF d0 = VF",))


def test_rulebase_is_immutable_equal_and_hashable():
    rb = base()
    terms = rb.input_terms.copy()
    other = RuleBase(terms, rb.output_terms, rb.rules)
    terms[0, 0, 2] = 5.0  # the rule base holds its own copy
    assert other == rb and hash(other) == hash(rb) and len({rb, other}) == 1
    with pytest.raises(ValueError):
        rb.input_terms[0, 0, 0] = 1.0
    with pytest.raises(AttributeError):
        rb.rules = ()  # type: ignore[misc]
    assert rb != RuleBase(rb.input_terms, rb.output_terms, rb.rules[:-1])
    assert "RuleBase(n_rules=" in repr(rb)
    copy = pickle.loads(pickle.dumps(rb))
    assert copy == rb and not copy.input_terms.flags.writeable


def test_counts():
    rb = load_rules(__import__("controllers").RULESETS_DIR / "table2.rules")
    assert rb.n_rules == 7
    assert rb.n_fuzzy_sets == 3 + 1 + 4 + 3 + 1 + 3 + 3
    assert rb.used_inputs == tuple(range(8))
    pairs = rb.distinct_fuzzy_sets()
    assert (4, 1) in pairs and len(pairs) == rb.count_fuzzy_sets(distinct=True) == 14
    assert rb.count_fuzzy_sets() == rb.n_fuzzy_sets
    assert rb.used_output_terms(0) == (0, 2, 3) and rb.used_output_terms(1) == (1, 2, 3)


def test_membership_matches_skfuzzy():
    x = np.linspace(0, 1023, 2047)
    for abc in ([0, 0, 300], [0, 300, 600], [300, 600, 1023], [600, 1023, 1023], [10, 20, 20.5]):
        np.testing.assert_allclose(membership(x, abc), fuzz.trimf(x, abc), atol=1e-12)
    # a shoulder inside the universe reaches the edge, like trapmf, not like trimf
    np.testing.assert_allclose(membership(x, [200, 200, 500]),
                               fuzz.trapmf(x, [0, 0, 200, 500]), atol=1e-12)
    np.testing.assert_allclose(membership(x, [200, 700, 700]),
                               fuzz.trapmf(x, [200, 700, 1023, 1023]), atol=1e-12)


def test_partition_helpers():
    np.testing.assert_array_equal(partition_terms(0, 1023, 341, 682)[2], [341, 682, 1023])
    with pytest.raises(ValueError):
        partition_terms(0, 1023, 682, 341)
    rb = RuleBase.from_breakpoints([(341, 682)] * 8, [(-5, 5)] * 2, [Rule(((0, 0),), (3, 3))])
    assert rb.is_partition() and rb.outputs_are_partition()


def test_plot_membership(tmp_path):
    rb = load_rules(__import__("controllers").RULESETS_DIR / "wall_follower.rules")
    out = plot_membership(rb, tmp_path / "mf.png")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
