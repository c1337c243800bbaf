"""FLL export: the text follows fuzzylite's documented grammar and reads back exactly."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import controllers
from controllers.engine import FuzzyController
from controllers.fll import (
    FllError,
    engine_name,
    format_number,
    load_fll,
    parse_fll,
    parse_fll_controller,
    save_fll,
    to_fll,
)
from controllers.genome import GENOME_BITS, decode_genome
from controllers.rulebase import (
    INPUT_NAMES,
    INPUT_TERMS,
    INPUT_UNIVERSE,
    OUTPUT_NAMES,
    OUTPUT_TERMS,
    OUTPUT_UNIVERSE,
    Rule,
    RuleBase,
    membership,
)

# --- an independent checker of the grammar at https://fuzzylite.github.io/language ---------
NUM = r"-?\d+\.\d+"  # what we promise to write: positional decimals, no exponent
IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
BOOL = r"(true|false)"
TERM = rf"{IDENT} (Triangle {NUM} {NUM} {NUM}|Trapezoid {NUM} {NUM} {NUM} {NUM})"
# per block, the documented properties in the documented order, with their value syntax
GRAMMAR = {
    "InputVariable": [("description", r".*"), ("enabled", BOOL), ("range", f"{NUM} {NUM}"),
                      ("lock-range", BOOL), ("term", TERM)],
    "OutputVariable": [("description", r".*"), ("enabled", BOOL), ("range", f"{NUM} {NUM}"),
                       ("lock-range", BOOL), ("aggregation", IDENT),
                       ("defuzzifier", rf"{IDENT}( \d+)?"), ("default", NUM),
                       ("lock-previous", BOOL),
                       ("term", TERM)],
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


VF0 = "Trapezoid 0.000 0.000 0.000 341.000"  # table2()'s terms as written: shoulders
VC0 = "Trapezoid 682.000 1023.000 1023.000 1023.000"


@pytest.mark.parametrize("old, new, line, words", [
    ("conjunction: Minimum", "conjunction: AlgebraicProduct", None, "conjunction"),
    ("implication: Minimum", "implication: Maximum", None, "implication"),
    ("aggregation: Maximum", "aggregation: Sum", None, "aggregation"),
    ("defuzzifier: Centroid 1000", "defuzzifier: Bisector 1000", None, "Centroid"),
    ("default: 0.000", "default: nan", None, "default"),
    ("lock-previous: false", "lock-previous: true", None, "must agree"),
    ("activation: General", "activation: Highest 2", None, "activation"),
    ("then v0 is FH and v1 is F", "then v0 is FH or v1 is F", None, "and"),
    ("if d4 is VF then", "if d4 is very VF then", None, "hedges"),
    ("if d4 is VF then", "if d4 is XX then", None, "term of d4"),
    ("if d4 is VF then", "if d9 is VF then", None, "variable"),
    ("then v0 is FH and v1 is F", "then v0 is FH", None, "v1"),
    ("then v0 is FH and v1 is F", "then v0 is FH and v1 is F with 0.5", None, "weight"),
    (f"term: VF {VF0}", "term: VF Gaussian 0.000 0.000 0.000 341.000", 10,
     "Triangle and Trapezoid"),
    (f"term: VF {VF0}", "term: VF Triangle 0.000 0.000 0.000 341.000", 10, "takes 3"),
    (f"term: VF {VF0}", "term: VF Trapezoid 600.000 0.000 0.000 341.000", 10, "ascending"),
    (f"term: VF {VF0}", "term: VF Trapezoid 0.000 0.000 x 341.000", 10, "number"),
    (f"term: VF {VF0}", "term: VF Trapezoid -1.000 -1.000 0.000 341.000", 10, "range"),
    # fuzzylite's Triangle is 0 beyond a shoulder's inner corner: not the engine's shoulder
    (f"term: VF {VF0}", "term: VF Triangle 40.000 40.000 341.000", 10,
     "'Trapezoid 0 0 a c'"),
    (f"term: VC {VC0}", "term: VC Triangle 682.000 900.000 900.000", 13, "0 above c"),
    (f"term: VF {VF0}", "term: VF Trapezoid 0.000 40.000 200.000 341.000", 10,
     "must be a shoulder"),
    (f"term: VF {VF0}", "term: VF Trapezoid 0.000 0.000 1023.000 1023.000", 10,
     "whole range"),
    (f"term: VF {VF0}", "term: VF Trapezoid 0.000 0.000 341.000 341.000", 10,
     "must be a shoulder"),
    ("range: 0.000 1023.000", "range: 0.000 4095.000", 8, "universe"),
    ("InputVariable: d3", "InputVariable: d2", None, "twice"),
    ("enabled: true", "enabled: false", 7, "enabled"),
    ("  enabled: true", "  enabled: true\n  bogus: 1", 8, "bogus"),
    ("  range: 0.000 1023.000", "  range 0.000 1023.000", 8, "key: value"),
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


# --- fuzzylite's evaluation, written out (no fuzzylite needed) -------------------------------
# The formulas of pyfuzzylite 8.0 (fuzzylite/term.py Triangle and Trapezoid .membership,
# defuzzifier.py Centroid, library.py Op.midpoints, variable.py OutputVariable.defuzzify and
# Variable.value, rule.py, activation.py General). fuzzylite 7 (C++) computes the same, up to
# its 1e-6 tolerance in comparisons.
def fl_triangle(x, a, b, c):
    """0 outside [a, c]; 1 at b (and beyond an infinite a or c); linear in between."""
    with np.errstate(divide="ignore", invalid="ignore"):
        top = (x == b) | ((a == -np.inf) & (x < b)) | ((c == np.inf) & (x > b))
        return np.where((x < a) | (x > c), 0.0, np.where(
            top, 1.0, np.where(x < b, (x - a) / (b - a), (c - x) / (c - b))))


def fl_trapezoid(x, a, b, c, d):
    """0 outside [a, d]; 1 on [b, c] (and beyond an infinite a or d); linear in between."""
    with np.errstate(divide="ignore", invalid="ignore"):
        top = ((b <= x) & (x <= c)) | ((a == -np.inf) & (x < b)) | ((d == np.inf) & (x > c))
        return np.where((x < a) | (x > d), 0.0, np.where(
            top, 1.0, np.where(x < b, (x - a) / (b - a),
                               np.where(x > c, (d - x) / (d - c), np.nan))))


FL_TERMS = {"Triangle": fl_triangle, "Trapezoid": fl_trapezoid}


def fl_membership(term: tuple[str, tuple[float, ...]], x: np.ndarray) -> np.ndarray:
    shape, vertices = term
    return FL_TERMS[shape](np.asarray(x, dtype=float), *vertices)


def fl_variables(text: str) -> tuple[dict[str, dict], list[tuple[list, list]], dict[str, str]]:
    """(variables by name, rules as (antecedent, consequent) (variable, term) lists, the
    rule block's properties), read from FLL text with a reader of this test's own."""
    variables, rules, block = {}, [], {}
    var = None
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        key, _, value = (part.strip() for part in line.partition(":"))
        if key in ("InputVariable", "OutputVariable"):
            var = variables[value] = {"output": key == "OutputVariable", "terms": {},
                                      "lock-range": "false", "lock-previous": "false",
                                      "default": "nan", "resolution": 1000}
        elif key == "RuleBlock":
            var = None
        elif key == "term":
            name, shape, *vertices = value.split()
            var["terms"][name] = (shape, tuple(float(v) for v in vertices))
        elif key == "range":
            var["range"] = tuple(float(v) for v in value.split())
        elif key == "defuzzifier":
            assert value.split()[0] == "Centroid"
            var["resolution"] = int(value.split()[1]) if " " in value else 1000
        elif key == "rule":
            ante, cons = value.removeprefix("if ").split(" then ")
            rules.append(tuple([tuple(c.split(" is ")) for c in part.split(" and ")]
                               for part in (ante, cons)))
        elif var is not None:
            var[key] = value
        else:
            block[key] = value
    return variables, rules, block


def fuzzylite_process(text: str, readings: np.ndarray) -> np.ndarray:
    """fuzzylite's Mamdani inference of the FLL text on readings (T, 8), taken as T
    consecutive steps of a fresh engine: commands (T, 2), columns v0, v1."""
    variables, rules, block = fl_variables(text)
    assert (block["conjunction"], block["implication"], block["activation"]) == (
        "Minimum", "Minimum", "General")  # what this function models
    mu = {}
    for i in range(8):
        var = variables[f"d{i}"]
        x = readings[:, i]
        if var["lock-range"] == "true":  # Variable.value: clipped into the range
            x = np.clip(x, *var["range"])
        mu[f"d{i}"] = {t: fl_membership(term, x) for t, term in var["terms"].items()}
    # Minimum conjunction: activation degree of each rule, (R, T)
    degree = np.array([np.min([mu[v][t] for v, t in ante], axis=0) for ante, _ in rules])
    out = []
    for name in ("v0", "v1"):
        var = variables[name]
        assert var["aggregation"] == "Maximum"
        lo, hi = var["range"]
        n = var["resolution"]
        x = lo + (np.arange(n) + 0.5) * ((hi - lo) / n)  # Op.midpoints
        y = np.zeros((len(readings), n))  # Maximum aggregation of the activated terms
        for (_, cons), w in zip(rules, degree, strict=True):
            term = var["terms"][dict(cons)[name]]
            y = np.maximum(y, np.minimum(w[:, None], fl_membership(term, x)))  # Minimum impl.
        with np.errstate(invalid="ignore"):
            value = (x * y).sum(axis=1) / y.sum(axis=1)  # Centroid: nan where y == 0
        out.append(_lock_previous_and_default(value, var))
    return np.stack(out, axis=1)


def _lock_previous_and_default(value: np.ndarray, var: dict) -> np.ndarray:
    """OutputVariable.defuzzify: nan -> the previous value (lock-previous), then default."""
    value, previous = value.copy(), np.nan
    default = float(var["default"])
    for k in range(len(value)):
        if np.isnan(value[k]) and var["lock-previous"] == "true":
            value[k] = previous
        if np.isnan(value[k]) and not np.isnan(default):
            value[k] = default
        previous = value[k]
    return value


def random_readings(seed: int, n: int = 200) -> np.ndarray:
    """Readings (n, 8): half anywhere on [0, 1023], half below 300 (where most terms
    change), one in 20 outside the universe (the engine clips those)."""
    rng = np.random.default_rng(seed)
    x = np.where(rng.random((n, 8)) < 0.5, rng.uniform(0, 1023, (n, 8)),
                 rng.uniform(0, 300, (n, 8)))
    outside = rng.random((n, 8)) < 0.05
    return np.where(outside, rng.choice([-50.0, 1100.0], (n, 8)), x)


# fuzzylite's Centroid is the midpoint rule on 1000 samples of [-10, 10] (spacing 0.02), the
# engine's is exact. The aggregate is piecewise linear, so only cells with a kink err:
# ~1e-4 speed units on these readings. The worst case is a single rule firing at a tiny
# strength: the aggregate is then nearly a flat block whose ends the samples place within
# half a spacing, which moves its centroid by up to half a spacing (measured 4.7e-3 over
# 30000 readings). Tolerance: that bound, 0.01 speed units.
CENTROID_TOL = 0.01


def term_grid(lo: float, hi: float, corners: np.ndarray) -> np.ndarray:
    """A dense grid on [lo, hi] with every corner and its float neighbours."""
    pts = np.concatenate([np.linspace(lo, hi, 20001), corners,
                          np.nextafter(corners, -np.inf), np.nextafter(corners, np.inf)])
    return np.unique(np.clip(pts, lo, hi))


def assert_terms_match(rb: RuleBase) -> None:
    """Every written term, evaluated as fuzzylite does, is the engine's membership."""
    variables, _, _ = fl_variables(to_fll(rb))
    groups = ((INPUT_NAMES, INPUT_TERMS, rb.input_terms, INPUT_UNIVERSE),
              (OUTPUT_NAMES, OUTPUT_TERMS, rb.output_terms, OUTPUT_UNIVERSE))
    for names, terms, arrays, (lo, hi) in groups:
        x = term_grid(lo, hi, arrays.ravel())
        for name, arr in zip(names, arrays, strict=True):
            for t, abc in zip(terms, arr, strict=True):
                got = fl_membership(variables[name]["terms"][t], x)
                want = membership(x, abc)
                assert np.array_equal(got, want), (name, t, abc, np.abs(got - want).max())


@pytest.mark.parametrize("name", shipped())
def test_written_terms_are_the_engines_memberships(name):
    assert_terms_match(controllers.load_rulebase(name))


@st.composite
def shoulder_terms(draw, lo, hi):
    """(4, 3) terms: left and right shoulders with corners anywhere, and a triangle."""
    def corners(k):
        return sorted(draw(st.lists(st.floats(lo, hi, allow_subnormal=False), min_size=k,
                                    max_size=k, unique=True)))
    b, c = corners(2)
    a, e = corners(2)
    p, q, r = corners(3)
    return [[b, b, c], [lo, lo, c], [a, e, e], [p, q, r]]


@settings(max_examples=40, deadline=None)
@given(st.lists(shoulder_terms(0.0, 1023.0), min_size=8, max_size=8),
       st.lists(shoulder_terms(-10.0, 10.0), min_size=2, max_size=2))
def test_shoulders_anywhere_are_written_exactly(inputs, outputs):
    rb = RuleBase(np.array(inputs), np.array(outputs), table2().rules)
    assert_terms_match(rb)
    assert parse_fll(to_fll(rb)) == rb


def test_shoulder_forms():
    rb = controllers.load_rulebase("wall_follower")
    lines = to_fll(rb).splitlines()
    d4 = lines[lines.index("InputVariable: d4"):][:9]
    assert "  term: VF Trapezoid 0.000 0.000 40.000 150.000" in d4  # VF 40 40 150
    assert "  term: F Triangle 40.000 150.000 400.000" in d4
    assert "  term: VC Trapezoid 400.000 800.000 1023.000 1023.000" in d4  # VC 400 800 800
    # equivalent spellings of the same functions read back to the same terms
    text = to_fll(table2())
    for old, new in [("VF Trapezoid 0.000 0.000 0.000 ", "VF Triangle 0.000 0.000 "),
                     ("VC Trapezoid 682.000 1023.000 1023.000 1023.000",
                      "VC Triangle 682.000 1023.000 1023.000"),
                     ("F Triangle 0.000 341.000 682.000",
                      "F Trapezoid 0.000 341.000 341.000 682.000")]:
        assert old in text
        assert parse_fll(text.replace(old, new)) == table2()


@pytest.mark.parametrize("name", shipped())
def test_fuzzylite_inference_matches_the_engine(name):
    rb = controllers.load_rulebase(name)
    readings = random_readings(seed=sum(map(ord, name)))
    want = FuzzyController(rb)(readings)
    got = fuzzylite_process(to_fll(rb), readings)
    assert np.abs(want).max() > 1  # the readings make the controller move
    np.testing.assert_allclose(got, want, rtol=0, atol=CENTROID_TOL)


@pytest.mark.parametrize("no_rule, lock", [("zero", "false"), ("hold", "true")])
def test_no_rule_is_lock_previous(no_rule, lock):
    rb = table2()
    text = to_fll(rb, no_rule=no_rule)
    assert text.count(f"  lock-previous: {lock}\n") == 2
    assert text.count("  default: 0.000\n") == 2  # before a first command, 0 either way
    assert parse_fll_controller(text) == (rb.with_no_rule(no_rule), no_rule)
    assert to_fll(rb.with_no_rule(no_rule)) == text  # the rule base's own setting
    readings = random_readings(seed=7)
    ctl = FuzzyController(rb, no_rule=no_rule)
    quiet = ~(ctl.firing_strength(readings) > 0).any(axis=1)
    assert 10 < quiet.sum() < 190  # steps where no rule fires, and commands to hold
    want = ctl(readings)
    np.testing.assert_allclose(fuzzylite_process(text, readings), want, rtol=0,
                               atol=CENTROID_TOL)
    if no_rule == "hold":
        assert np.abs(want[quiet]).max() > 1  # held commands, not zeros


def test_no_rule_errors():
    with pytest.raises(ValueError, match="no_rule"):
        to_fll(table2(), no_rule="stop")
    text = to_fll(table2(), no_rule="hold")
    assert parse_fll_controller(text.replace("lock-previous: true", "", 1)
                                .replace("lock-previous: true", "lock-previous: false"))[1] \
        == "zero"  # absent means false


@pytest.mark.parametrize("stem, name", [("my-rules", "my_rules"), ("table2", "table2"),
                                        ("2024 run", "_2024_run"), ("", "khepera"),
                                        ("règles.v2", "regles_v2"), ("規則", "khepera"),
                                        ("--x--", "x"), ("_", "khepera")])
def test_engine_name(stem, name):
    assert engine_name(stem) == name
    to_fll(table2(), name=name)  # a valid engine name


def test_file_names_become_engine_names(tmp_path):
    from controllers import save_rules

    path = save_rules(table2(), tmp_path / "my-rules.fll", format="fll")
    assert "\nEngine: my_rules\n" in path.read_text()
    assert load_fll(path) == table2()
    path = save_fll(table2(), tmp_path / "3rd try.fll", no_rule="hold")
    assert "\nEngine: _3rd_try\n" in path.read_text()
    assert parse_fll_controller(path.read_text()) == (table2().with_no_rule("hold"), "hold")
    held = save_rules(table2().with_no_rule("hold"), tmp_path / "held.fll", format="fll")
    assert load_fll(held) == table2().with_no_rule("hold")


def test_a_byte_order_mark_is_dropped_as_rule_files_drop_it(tmp_path):
    path = tmp_path / "bom.fll"
    path.write_bytes(b"\xef\xbb\xbf" + to_fll(table2()).encode("utf-8"))
    assert load_fll(path) == table2()


def test_an_fll_file_is_a_controller_wherever_one_is_named(tmp_path):
    """save_rules(..., format="fll") writes what --controller and load_controller read
    back, its no_rule setting (lock-previous) included."""
    from controllers import load_controller, load_rulebase, save_rules
    from khepsim.run import main as run_main

    path = save_rules(table2().with_no_rule("hold"), tmp_path / "ctl.fll", format="fll")
    assert load_rulebase(path) == table2().with_no_rule("hold")
    assert load_controller(path).no_rule == "hold"
    corridor = Path(__file__).resolve().parents[1] / "worlds" / "corridor.json"
    assert run_main(["--world", str(corridor), "--controller", str(path),
                     "--steps", "20", "--out", str(tmp_path / "run.png")]) == 0
