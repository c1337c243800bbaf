"""FLL export: the text follows fuzzylite's documented grammar and reads back exactly."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import controllers
from controllers.fll import FllError, format_number, load_fll, parse_fll, save_fll, to_fll
from controllers.genome import GENOME_BITS, decode_genome
from controllers.rulebase import Rule, RuleBase

# --- an independent checker of the grammar at https://fuzzylite.github.io/language ---------
NUM = r"-?\d+\.\d+"  # what we promise to write: positional decimals, no exponent
IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
BOOL = r"(true|false)"
# per block, the documented properties in the documented order, with their value syntax
GRAMMAR = {
    "InputVariable": [("description", r".*"), ("enabled", BOOL), ("range", f"{NUM} {NUM}"),
                      ("lock-range", BOOL), ("term", f"{IDENT} Triangle {NUM} {NUM} {NUM}")],
    "OutputVariable": [("description", r".*"), ("enabled", BOOL), ("range", f"{NUM} {NUM}"),
                       ("lock-range", BOOL), ("aggregation", IDENT),
                       ("defuzzifier", rf"{IDENT}( \d+)?"), ("default", NUM),
                       ("lock-previous", BOOL),
                       ("term", f"{IDENT} Triangle {NUM} {NUM} {NUM}")],
    "RuleBlock": [("description", r".*"), ("enabled", BOOL), ("conjunction", IDENT),
                  ("disjunction", IDENT), ("implication", IDENT), ("activation", IDENT),
                  ("rule", rf"if {IDENT} is {IDENT}( and {IDENT} is {IDENT})* "
                           rf"then {IDENT} is {IDENT}( and {IDENT} is {IDENT})*")],
}
REPEATABLE = {"term", "rule"}


def check_grammar(text: str) -> list[str]:
    """Problems with ``text`` as FLL (with two-space indentation), one per offending line."""
    problems = []
    lines = text.split("\n")
    if lines[-1] == "":
        lines = lines[:-1]
    block, order = None, []
    for n, line in enumerate(lines, start=1):
        if line.startswith("#"):
            continue
        if not line.strip():
            problems.append(f"{n}: blank line")
            continue
        if block is None:
            if not re.fullmatch(rf"Engine: {IDENT}", line):
                problems.append(f"{n}: expected 'Engine: identifier' first, got {line!r}")
            block = "Engine"
            continue
        if block == "Engine" and re.fullmatch(r"description: [^#]*", line):
            continue
        header = re.fullmatch(rf"(InputVariable|OutputVariable|RuleBlock): ({IDENT})", line)
        if header:
            block, order = header.group(1), []
            continue
        m = re.fullmatch(r"  ([a-z-]+): (.*)", line)
        if not m or block not in GRAMMAR:
            problems.append(f"{n}: not an indented property of {block}: {line!r}")
            continue
        key, value = m.groups()
        keys = [k for k, _ in GRAMMAR[block]]
        if key not in keys:
            problems.append(f"{n}: {key!r} is not a property of {block}")
            continue
        if order and keys.index(key) < keys.index(order[-1]):
            problems.append(f"{n}: {key!r} after {order[-1]!r} (documented order: {keys})")
        if key in order and key not in REPEATABLE:
            problems.append(f"{n}: {key!r} twice")
        order.append(key)
        if not re.fullmatch(dict(GRAMMAR[block])[key], value) or "#" in value:
            problems.append(f"{n}: bad value for {key}: {value!r}")
    return problems


def test_checker_catches_mistakes():
    good = to_fll(table2())
    assert check_grammar(good) == []
    assert check_grammar(good.replace("range: 0.000", "range: 0", 1))
    assert check_grammar(good.replace("  enabled: true", "enabled: true", 1))
    assert check_grammar(good.replace(" then ", " than ", 1))
    assert check_grammar(good.replace("lock-previous: false", "lock-previous: no", 1))


# --- rule bases -----------------------------------------------------------------------------
def table2() -> RuleBase:
    """The paper's Table II rules on the default partitions (k = 3, 6)."""
    vf, f, c, vc = range(4)
    bh, b, fw, fh = range(4)
    rules = [
        Rule(((2, c), (5, vf), (7, vc)), (bh, b)),
        Rule(((4, vf),), (fh, fw)),
        Rule(((1, vc), (2, f), (4, c), (7, vc)), (bh, b)),
        Rule(((2, f), (3, f), (6, vc)), (fw, fh)),
        Rule(((4, vc),), (bh, fw)),
        Rule(((2, vf), (4, f), (6, vc)), (fw, fh)),
        Rule(((0, vf), (4, f), (5, c)), (bh, fw)),
    ]
    grid_d, grid_v = np.linspace(0, 1023, 10), np.linspace(-10, 10, 10)
    return RuleBase.from_breakpoints([(grid_d[3], grid_d[6])] * 8,
                                     [(grid_v[3], grid_v[6])] * 2, rules)


def shipped() -> list[str]:
    return list(controllers.rulesets())


@pytest.mark.parametrize("name", shipped())
def test_shipped_rule_sets_round_trip(name):
    rb = controllers.load_rulebase(name)
    text = to_fll(rb, name="shipped")
    assert check_grammar(text) == []
    assert parse_fll(text) == rb


def test_table2_text():
    text = to_fll(table2(), name="table2")
    assert check_grammar(text) == []
    assert "Engine: table2" in text.splitlines()
    assert "  rule: if d4 is VF then v0 is FH and v1 is F" in text.splitlines()
    assert "  rule: if d0 is VF and d4 is F and d5 is C then v0 is BH and v1 is F" in text
    assert text.count("InputVariable: ") == 8 and text.count("OutputVariable: ") == 2
    for line in ("  range: 0.000 1023.000", "  range: -10.000 10.000", "  default: 0.000",
                 "  aggregation: Maximum", "  conjunction: Minimum", "  implication: Minimum",
                 "  activation: General", "  lock-previous: false"):
        assert line in text.splitlines()
    assert parse_fll(text) == table2()


def test_empty_rule_base_round_trips():
    rb = RuleBase(table2().input_terms, table2().output_terms, ())
    text = to_fll(rb)
    assert check_grammar(text) == [] and parse_fll(text) == rb


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 1), min_size=GENOME_BITS, max_size=GENOME_BITS))
def test_random_genomes_round_trip(bits):
    rb = decode_genome(np.array(bits))
    text = to_fll(rb)
    assert check_grammar(text) == []
    assert parse_fll(text) == rb


@st.composite
def triangles(draw, lo, hi):
    """(4, 3) arbitrary triangles inside [lo, hi]: a <= b <= c, a < c."""
    out = []
    for _ in range(4):
        x = sorted(draw(st.lists(st.floats(lo, hi, allow_subnormal=False), min_size=3,
                                 max_size=3)))
        if x[0] == x[2]:
            x = [lo, x[1], hi] if x[1] not in (lo, hi) else [lo, lo, hi]
        out.append(x)
    return out


@settings(max_examples=60, deadline=None)
@given(st.lists(triangles(0.0, 1023.0), min_size=8, max_size=8),
       st.lists(triangles(-10.0, 10.0), min_size=2, max_size=2))
def test_arbitrary_floats_are_written_losslessly(inputs, outputs):
    rb = RuleBase(np.array(inputs), np.array(outputs), table2().rules)
    text = to_fll(rb)
    assert check_grammar(text) == []
    back = parse_fll(text)
    assert back == rb  # exact: RuleBase equality compares every float bit for bit


@pytest.mark.parametrize("x, s", [(0.0, "0.000"), (1023.0, "1023.000"), (-10.0, "-10.000"),
                                  (1023 / 9, "113.66666666666667"), (1e-5, "0.00001"),
                                  (-0.0, "0.000"), (0.125, "0.125")])
def test_number_format(x, s):
    assert format_number(x) == s and float(s) == x


def test_save_and_load(tmp_path):
    path = save_fll(table2(), tmp_path / "t2.fll")
    assert load_fll(path) == table2()
    assert [p.name for p in tmp_path.iterdir()] == ["t2.fll"]  # no temporary left behind


def test_reader_is_lenient_about_layout():
    text = to_fll(table2())
    relaxed = "\n\n".join(line.strip() + "   # comment" for line in text.splitlines())
    relaxed = relaxed.replace("Centroid 1000", "Centroid 200").replace(
        "lock-range: false", "lock-range: true")
    relaxed += "\nRuleBlock: more\nenabled: true\nconjunction: Minimum\nimplication: Minimum\n" \
               "activation: General\nrule: if d3 is C then v1 is B and v0 is F with 1.0\n"
    rb = parse_fll(relaxed)
    assert rb.rules[:-1] == table2().rules
    assert rb.rules[-1] == Rule(((3, 2),), (2, 1))


@pytest.mark.parametrize("old, new, line, words", [
    ("conjunction: Minimum", "conjunction: AlgebraicProduct", None, "conjunction"),
    ("implication: Minimum", "implication: Maximum", None, "implication"),
    ("aggregation: Maximum", "aggregation: Sum", None, "aggregation"),
    ("defuzzifier: Centroid 1000", "defuzzifier: Bisector 1000", None, "Centroid"),
    ("default: 0.000", "default: nan", None, "default"),
    ("lock-previous: false", "lock-previous: true", None, "lock-previous"),
    ("activation: General", "activation: Highest 2", None, "activation"),
    ("then v0 is FH and v1 is F", "then v0 is FH or v1 is F", None, "and"),
    ("if d4 is VF then", "if d4 is very VF then", None, "hedges"),
    ("if d4 is VF then", "if d4 is XX then", None, "term of d4"),
    ("if d4 is VF then", "if d9 is VF then", None, "variable"),
    ("then v0 is FH and v1 is F", "then v0 is FH", None, "v1"),
    ("then v0 is FH and v1 is F", "then v0 is FH and v1 is F with 0.5", None, "weight"),
    ("term: VF Triangle 0.000 0.000", "term: VF Trapezoid 0.000 0.000", 9, "Triangle"),
    ("term: VF Triangle 0.000 0.000", "term: VF Triangle 600.000 0.000", 9, "corners"),
    ("term: VF Triangle 0.000 0.000", "term: VF Triangle 0.000 x", 9, "number"),
    ("range: 0.000 1023.000", "range: 0.000 4095.000", 7, "universe"),
    ("InputVariable: d3", "InputVariable: d2", None, "twice"),
    ("enabled: true", "enabled: false", 6, "enabled"),
    ("  enabled: true", "  enabled: true\n  bogus: 1", 7, "bogus"),
    ("  range: 0.000 1023.000", "  range 0.000 1023.000", 7, "key: value"),
])
def test_errors_name_the_line(old, new, line, words):
    text = to_fll(table2()).replace(old, new, 1)
    with pytest.raises(FllError) as err:
        parse_fll(text, source="t.fll")
    assert err.value.source == "t.fll"
    assert words in str(err.value)
    lines = text.splitlines()
    if line is not None:
        assert err.value.line == line
    assert 1 <= err.value.line <= len(lines)
    assert str(err.value).startswith(f"t.fll:{err.value.line}: ")


def test_missing_term_and_variable():
    text = to_fll(table2())
    without_d7 = re.sub(r"InputVariable: d7\n(  .*\n)+", "", text)
    with pytest.raises(FllError, match="d7 is not declared"):
        parse_fll(without_d7)
    lines = text.splitlines()
    k = next(i for i, x in enumerate(lines) if x.startswith("  term: C ") and i > 40)
    with pytest.raises(FllError, match="has no term C") as err:
        parse_fll("\n".join(lines[:k] + lines[k + 1:]))
    assert lines[err.value.line - 1].startswith("InputVariable: ")


def test_not_fll():
    with pytest.raises(FllError, match="Engine"):
        parse_fll("# nothing\n\n")
    with pytest.raises(ValueError, match="identifier"):
        to_fll(table2(), name="my engine")


def test_save_rules_writes_fll_that_loads_back(tmp_path):
    from controllers import load_rulebase, save_rules
    from controllers.fll import load_fll

    rb = load_rulebase("table2")
    path = save_rules(rb, tmp_path / "table2.fll", format="fll")
    assert "\nEngine: table2\n" in path.read_text()
    assert load_fll(path) == rb
    with pytest.raises(ValueError, match="format"):
        save_rules(rb, tmp_path / "x.txt", format="yaml")
