"""The 350-bit genome (paper Fig. 8-10, docs/model.md "Genome")."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import controllers.genome as layout
from controllers import (
    GENOME_BITS,
    Rule,
    RuleBase,
    decode_genome,
    encode_genome,
    random_genome,
)
from controllers.genome import MAX_RULES, RULE_BITS, RULES_OFFSET, decode_breakpoints
from controllers.rulebase import INPUT_UNIVERSE, OUTPUT_UNIVERSE, grid_points

# Fig. 10's rule as the text describes it: per input two term bits then the toggle bit,
# then v0 and v1 two bits each, then the active bit. Inputs d2..d5 do not take part
# (toggle 0); their term bits are not given by the text, here 00.
FIG10_RULE = (
    "00" "1"  # d0 = VF
    "01" "1"  # d1 = F
    "00" "0"  # d2 off
    "00" "0"  # d3 off
    "00" "0"  # d4 off
    "00" "0"  # d5 off
    "10" "1"  # d6 = C
    "11" "1"  # d7 = VC
    "01"  # v0 = B
    "11"  # v1 = FH
    "1"  # the rule takes part in inference
)
FIG10_TEXT = "IF (d0 = VF) and (d1 = F) and (d6 = C) and (d7 = VC) THEN (v0 = B) and (v1 = FH)"


def genome_with_rules(*rules: str, mf: str = "000001" * 10) -> str:
    body = "".join(rules)
    return mf + body + "0" * (GENOME_BITS - len(mf) - len(body))


def test_layout_constants():
    assert GENOME_BITS == 350
    assert RULES_OFFSET == 60 and RULE_BITS == 29 and MAX_RULES == 10
    assert RULES_OFFSET + MAX_RULES * RULE_BITS == GENOME_BITS
    assert len(FIG10_RULE) == RULE_BITS
    # the named offsets are Fig. 9-10's numbers (docs/genome.md)
    assert (layout.BREAKPOINT_BITS, layout.MF_BITS, layout.GRID_FIRST, layout.GRID_LAST) == (
        3, 6, 1, 8)
    assert (layout.TERM_BITS, layout.INPUT_FIELD_BITS, layout.TOGGLE_BIT) == (2, 3, 2)
    assert (layout.V0_OFFSET, layout.V1_OFFSET, layout.ACTIVE_BIT) == (24, 26, 28)
    assert layout.rule_start(9) == 60 + 9 * 29
    assert layout.toggle_position(1, 7) == 60 + 29 + 3 * 7 + 2


def test_fig10_example_decodes_as_in_the_paper():
    rb = decode_genome(genome_with_rules(FIG10_RULE))
    assert rb.n_rules == 1
    assert str(rb.rules[0]) == FIG10_TEXT
    assert rb.rules[0] == Rule(((0, 0), (1, 1), (6, 2), (7, 3)), (1, 3))
    assert str(rb) == "Rule 1 : " + FIG10_TEXT


def test_term_bits_of_inputs_not_in_the_condition_do_not_matter():
    rule = list(FIG10_RULE)
    for i in (2, 3, 4, 5):  # d2..d5 are toggled off
        rule[3 * i], rule[3 * i + 1] = "1", "1"
    assert decode_genome(genome_with_rules("".join(rule))) == decode_genome(
        genome_with_rules(FIG10_RULE)
    )


def test_inactive_rules_and_rules_without_condition_are_ignored():
    inactive = FIG10_RULE[:-1] + "0"
    no_condition = "000" * 8 + "0111" + "1"
    rb = decode_genome(genome_with_rules(inactive, no_condition, FIG10_RULE))
    assert rb.n_rules == 1 and str(rb.rules[0]) == FIG10_TEXT
    assert decode_genome("0" * GENOME_BITS).n_rules == 0


def test_rules_keep_slot_order():
    second = "11" "1" + "000" * 7 + "00" "10" "1"  # IF d0 = VC THEN v0 = BH, v1 = F
    rb = decode_genome(genome_with_rules(second, FIG10_RULE))
    assert [r.outputs for r in rb.rules] == [(0, 2), (1, 3)]


@pytest.mark.parametrize(
    ("bits", "expected"),
    [
        ("000001", (1, 2)),  # indices 0, 1 -> k = 1, 2
        ("101101", (6, 7)),  # equal (k = 6): the larger moves up
        ("000000", (1, 2)),  # equal at the bottom
        ("111111", (7, 8)),  # equal at the top: moves down
        ("011001", (2, 4)),  # sorted
        ("111000", (1, 8)),
    ],
)
def test_breakpoint_indices(bits, expected):
    assert decode_breakpoints(np.array([int(b) for b in bits])) == expected


def test_membership_functions_follow_eq4_on_the_grid():
    mf = "000111" + "010011" * 7 + "001101" + "110110"  # d0: k 1, 8; d1..d7: k 3, 4
    rb = decode_genome(genome_with_rules(mf=mf))
    gd, gv = grid_points(*INPUT_UNIVERSE), grid_points(*OUTPUT_UNIVERSE)
    assert gd[3] == 341.0 and gd[6] == 682.0
    a, b = gd[1], gd[8]
    np.testing.assert_array_equal(
        rb.input_terms[0], [[0, 0, a], [0, a, b], [a, b, 1023], [b, 1023, 1023]]
    )
    a, b = gd[3], gd[4]
    np.testing.assert_array_equal(rb.input_terms[5][1], [0, a, b])
    c, d = gv[2], gv[6]  # v0: indices 1, 5 -> k = 2, 6
    np.testing.assert_array_equal(
        rb.output_terms[0], [[-10, -10, c], [-10, c, d], [c, d, 10], [d, 10, 10]]
    )
    c, d = gv[7], gv[8]  # v1: indices 6 and 6 -> k = 7, 7 -> 7, 8
    np.testing.assert_array_equal(rb.output_terms[1][2], [c, d, 10])


def test_bad_genomes_raise_saying_which():
    with pytest.raises(ValueError, match="349 bits, expected 350"):
        decode_genome(np.zeros(349, dtype=int))
    g = np.zeros(GENOME_BITS, dtype=int)
    g[17] = 2
    with pytest.raises(ValueError, match="bit 17 is 2"):
        decode_genome(g)
    with pytest.raises(ValueError, match="character 3 is 'x'"):
        decode_genome("000x" + "0" * 346)
    with pytest.raises(ValueError, match="one-dimensional"):
        decode_genome(np.zeros((2, GENOME_BITS)))
    g = np.zeros(GENOME_BITS)
    g[5] = 0.5
    with pytest.raises(ValueError, match="bit 5"):
        decode_genome(g)


def test_accepts_bool_int_float_and_str():
    g = random_genome(3)
    rb = decode_genome(g)
    assert decode_genome(g.astype(bool)) == rb
    assert decode_genome(g.astype(float)) == rb
    assert decode_genome(list(g)) == rb
    assert decode_genome("".join(map(str, g))) == rb


def test_random_genome():
    g = random_genome(np.random.default_rng(0))
    assert g.shape == (GENOME_BITS,) and g.dtype == np.uint8 and set(np.unique(g)) <= {0, 1}
    np.testing.assert_array_equal(random_genome(7), random_genome(7))
    pop = random_genome(1, n=5)
    assert pop.shape == (5, GENOME_BITS)


def test_encode_rejects_what_the_genome_cannot_hold():
    rb = decode_genome(genome_with_rules(FIG10_RULE))
    off_grid = rb.input_terms.copy()
    off_grid[2] = [[0, 0, 300], [0, 300, 600], [300, 600, 1023], [600, 1023, 1023]]
    with pytest.raises(ValueError, match="d2 breakpoint 300.0 is not one of the genome grid"):
        encode_genome(RuleBase(off_grid, rb.output_terms, rb.rules))
    not_eq4 = rb.output_terms.copy()
    not_eq4[1, 0] = [-10, -10, -4]
    with pytest.raises(ValueError, match="v1 membership functions are not of the eq. \\(4\\)"):
        encode_genome(RuleBase(rb.input_terms, not_eq4, rb.rules))
    with pytest.raises(ValueError, match="11 rules do not fit"):
        encode_genome(RuleBase(rb.input_terms, rb.output_terms, rb.rules * 11))


def test_encode_fig10():
    g = genome_with_rules(FIG10_RULE)
    assert "".join(map(str, encode_genome(decode_genome(g)))) == g


# -- hypothesis properties --------------------------------------------------------

genomes = st.binary(min_size=44, max_size=44).map(
    lambda b: np.unpackbits(np.frombuffer(b, dtype=np.uint8))[:GENOME_BITS]
)


@st.composite
def representable_rulebases(draw) -> RuleBase:
    gd, gv = grid_points(*INPUT_UNIVERSE), grid_points(*OUTPUT_UNIVERSE)
    pair = st.integers(1, 7).flatmap(lambda a: st.tuples(st.just(a), st.integers(a + 1, 8)))
    ins = [tuple(gd[list(draw(pair))]) for _ in range(8)]
    outs = [tuple(gv[list(draw(pair))]) for _ in range(2)]
    rule = st.builds(
        Rule,
        st.dictionaries(st.integers(0, 7), st.integers(0, 3), min_size=1).map(
            lambda d: tuple(d.items())
        ),
        st.tuples(st.integers(0, 3), st.integers(0, 3)),
    )
    rules = draw(st.lists(rule, max_size=MAX_RULES))
    return RuleBase.from_breakpoints(ins, outs, rules)


@settings(max_examples=200, deadline=None)
@given(representable_rulebases())
def test_roundtrip_decode_encode(rb):
    g = encode_genome(rb)
    assert g.shape == (GENOME_BITS,) and g.dtype == np.uint8
    assert decode_genome(g) == rb


@settings(max_examples=200, deadline=None)
@given(genomes)
def test_encode_of_decode_differs_only_in_bits_that_do_not_matter(g):
    rb = decode_genome(g)
    assert decode_genome(encode_genome(rb)) == rb
    assert rb.is_partition()
    for terms in rb.input_terms:
        assert 0 < terms[0, 2] < terms[3, 0] < 1023


@settings(max_examples=100, deadline=None)
@given(genomes)
def test_counts(g):
    rb = decode_genome(g)
    active = [
        g[RULES_OFFSET + RULE_BITS * s: RULES_OFFSET + RULE_BITS * (s + 1)]
        for s in range(MAX_RULES)
    ]
    counted = [r for r in active if r[28] and r[2:24:3].any()]
    assert rb.n_rules == len(counted)
    assert rb.n_fuzzy_sets == sum(int(r[2:24:3].sum()) for r in counted)
    assert rb.count_fuzzy_sets(distinct=True) <= rb.n_fuzzy_sets
    assert set(rb.used_inputs) == {i for r in counted for i in range(8) if r[3 * i + 2]}
