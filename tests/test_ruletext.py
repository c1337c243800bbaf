"""The rule-set text format, the shipped rule sets and load_controller."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import controllers
from controllers import (
    NO_RULE,
    FuzzyController,
    Rule,
    RuleBase,
    RuleSyntaxError,
    decode_genome,
    encode_genome,
    load_controller,
    load_rules,
    parse_rules,
    random_genome,
    save_rules,
)
from controllers.genome import genome_to_str
from controllers.ruletext import format_rules

EXAMPLE = """\
# Table II of Lee & Cho
input d4: VF 0 0 300; F 0 300 600; C 300 600 1023; VC 600 1023 1023
output v0: BH -10 -10 -4; B -10 -4 4; F -4 4 10; FH 4 10 10
output v1: partition -4 4
IF d4 is VF THEN v0 is FH and v1 is F
"""

TABLE2 = """\
Rule 1 : IF (d2 = C) and (d5 = VF) and (d7 = VC) THEN (v0 = BH) and (v1 = B)
Rule 2 : IF (d4 = VF) THEN (v0 = FH) and (v1 = F)
Rule 3 : IF (d1 = VC) and (d2 = F) and (d4 = C) and (d7 = VC) THEN (v0 = BH) and (v1 = B)
Rule 4 : IF (d2 = F) and (d3 = F) and (d6 = VC) THEN (v0 = F) and (v1 = FH)
Rule 5 : IF (d4 = VC) THEN (v0 = BH) and (v1 = F)
Rule 6 : IF (d2 = VF) and (d4 = F) and (d6 = VC) THEN (v0 = F) and (v1 = FH)
Rule 7 : IF (d0 = VF) and (d4 = F) and (d5 = C) THEN (v0 = BH) and (v1 = F)"""


def test_parse_example():
    rb = parse_rules(EXAMPLE)
    assert rb.rules == (Rule(((4, 0),), (3, 2)),)
    np.testing.assert_array_equal(
        rb.input_terms[4], [[0, 0, 300], [0, 300, 600], [300, 600, 1023], [600, 1023, 1023]]
    )
    np.testing.assert_array_equal(rb.output_terms[0], rb.output_terms[1])
    # undeclared, unused inputs get the default partition 341, 682
    np.testing.assert_array_equal(rb.input_terms[0, :, 1], [0, 341, 682, 1023])
    assert str(rb) == "Rule 1 : IF (d4 = VF) THEN (v0 = FH) and (v1 = F)"


def test_table2_wording_parses_and_prints_back():
    rb = parse_rules("input d0, d1, d2, d3, d4, d5, d6, d7: partition 341 682\n"
                     "output v0, v1: partition -5 5\n" + TABLE2)
    assert str(rb) == TABLE2


def test_case_insensitive_and_comments():
    text = ("INPUT D4: vf 0 0 300; f 0 300 600; c 300 600 1023; vc 600 1023 1023 # x\n"
            "Output V0, v1: Partition -4 4;\n\n   # only a comment\n"
            "if D4 = vf then V1 is f AND v0 = fh  # outputs in any order\n")
    assert parse_rules(text) == parse_rules(EXAMPLE)


def test_shipped_table2_is_the_papers_table():
    rb = load_rules(controllers.RULESETS_DIR / "table2.rules")
    assert str(rb) == TABLE2
    assert rb.is_partition()
    assert decode_genome(encode_genome(rb)) == rb  # also a genome
    # table2_assumed: the same rules on the earlier assumed membership functions
    assert controllers.rulesets() == ("avoider", "table2", "table2_assumed", "wall_follower")


@pytest.mark.parametrize("name", ["table2", "avoider", "wall_follower"])
def test_shipped_rule_sets_roundtrip(name, tmp_path):
    rb = load_rules(controllers.RULESETS_DIR / f"{name}.rules")
    save_rules(rb, tmp_path / "x.rules")
    assert load_rules(tmp_path / "x.rules") == rb


def _readings(**values: float) -> np.ndarray:
    x = np.zeros(8)
    for k, v in values.items():
        x[int(k[1:])] = v
    return x


def test_avoider_behaviour():
    c = load_controller("avoider")
    v0, v1 = c(_readings())
    assert v0 > 7 and v1 > 7 and v0 == pytest.approx(v1)  # clear: straight on, fast
    v0, v1 = c(_readings(d0=600, d1=500))
    assert v0 > v1  # obstacle on the left: turn right
    v0, v1 = c(_readings(d4=500, d5=600))
    assert v1 > v0  # obstacle on the right: turn left
    v0, v1 = c(_readings(d1=400, d2=900, d3=500, d4=100))
    assert v0 > 0 > v1  # wall ahead, nearer on the left: spin right
    v0, v1 = c(_readings(d1=100, d2=500, d3=900, d4=400))
    assert v0 < 0 < v1  # nearer on the right: spin left
    v0, v1 = c(_readings(d2=1023, d3=1023))
    assert v0 < 0 < v1  # tie-break: spin left


def test_wall_follower_behaviour():
    c = load_controller("wall_follower")
    v0, v1 = c(_readings(d5=300))
    assert v0 > 7 and v0 == pytest.approx(v1)  # wall at the right distance: straight
    v0, v1 = c(_readings(d5=550))
    assert v1 > v0 > 0  # too near: steer left
    v0, v1 = c(_readings(d5=150))
    assert v0 > v1 > 0  # too far: steer right
    v0, v1 = c(_readings())
    assert v0 > v1 > 0  # lost: arc right
    v0, v1 = c(_readings(d2=500, d3=500, d4=400, d5=300))
    assert v0 < 0 < v1  # inside corner: turn left


# -- errors ----------------------------------------------------------------------

DECL = ("input d4: VF 0 0 300; F 0 300 600; C 300 600 1023; VC 600 1023 1023\n"
        "output v0, v1: partition -4 4\n")


@pytest.mark.parametrize(
    ("text", "line", "col", "fragment"),
    [
        (DECL + "IF d9 is VF THEN v0 is F and v1 is F", 3, 4,
         "unknown variable 'd9', expected d0, d1, d2, d3, d4, d5, d6 or d7"),
        (DECL + "IF d4 is XX THEN v0 is F and v1 is F", 3, 10,
         "unknown term 'XX', expected VF, F, C or VC"),
        (DECL + "IF d4 is VF v0 is F and v1 is F", 3, 13, "expected 'and' or 'THEN'"),
        (DECL + "IF d4 is VF", 3, 12, "expected 'and' or 'THEN', found 'end of line'"),
        (DECL + "IF d4 is VF and d2 is C THEN v0 is F and v1 is F", 3, 17,
         "term C of d2 is used but not defined"),
        ("input d1: VF 0 0 300; F 0 600 300; C 300 600 1023; VC 600 1023 1023", 1, 31,
         "breakpoints out of order: expected a <= b <= c"),
        ("input d1: partition 600 300", 1, 25, "breakpoints out of order"),
        ("output v0: BH -10 -10 -4; B -10 -4 4; F -4 4 12; FH 4 10 10", 1, 46,
         "outside the universe"),
        ("input d1: VF 0 0 300; F 0 300 600; VC 600 1023 1023", 1, 52,
         "missing C"),
        (DECL + "IF d4 is VF THEN v0 is F", 3, 25, "expected a value for v1"),
        (DECL + "IF d4 is VF THEN v0 is F and v0 is B", 3, 30, "v0 is set twice"),
        (DECL + "IF d4 is VF and d4 is C THEN v0 is F and v1 is F", 3, 17,
         "d4 appears twice"),
        (DECL + "IF d4 is VF THEN v0 is Q and v1 is F", 3, 24,
         "unknown term 'Q', expected BH, B, F or FH"),
        (DECL + "input d4: partition 100 200", 3, 7, "d4 is already declared on line 1"),
        ("move forward", 1, 1, "expected 'input', 'output', 'IF', 'Rule N :' or 'no_rule'"),
        (DECL + "no_rule: sometimes", 3, 10, "expected zero or hold, found 'sometimes'"),
        (DECL + "no_rule hold", 3, 9, "expected ':'"),
        (DECL + "no_rule: hold zero", 3, 15, "expected end of line, found 'zero'"),
        ("no_rule: hold\n" + DECL + "NO_RULE: zero", 4, 1, "no_rule is already set on line 1"),
        ("input d4: partition 1 2 $", 1, 25, "unexpected character '$'"),
        ("IF d0 is VF THEN v0 is F and v1 is F", 1, 4, "term VF of d0 is used but not"),
    ],
)
def test_syntax_errors(text, line, col, fragment):
    with pytest.raises(RuleSyntaxError) as info:
        parse_rules(text, source="test.rules")
    err = info.value
    assert isinstance(err, ValueError)
    assert fragment in err.message, err.message
    assert (err.source, err.line, err.column) == ("test.rules", line, col), str(err)
    assert str(err).startswith(f"test.rules:{line}:{col}: ")
    again = pickle.loads(pickle.dumps(err))
    assert str(again) == str(err) and again.column == col


def test_no_rule_directive_reaches_the_controller(tmp_path):
    text = DECL + "IF d4 is VF THEN v0 is F and v1 is F\n"
    assert parse_rules(text).no_rule == "zero"  # no line: the default
    held = parse_rules(text + "No_Rule : HOLD   # keep the last command\n")
    assert held.no_rule == "hold" and held != parse_rules(text)
    assert held.with_no_rule("zero") == parse_rules(text)
    path = save_rules(held, tmp_path / "held.rules", header="evolved with hold")
    assert "\nno_rule: hold\n" in path.read_text()
    assert load_rules(path) == held
    assert load_controller(path).no_rule == "hold"
    assert load_controller(path, no_rule="zero").no_rule == "zero"  # an explicit choice wins
    assert FuzzyController(load_rules(path)).no_rule == "hold"
    assert "no_rule" not in format_rules(held.with_no_rule("zero"))


def test_load_rules_reports_the_file(tmp_path):
    p = tmp_path / "bad.rules"
    p.write_text(DECL + "IF d4 is VF THEN v0 is F and v1 is F\nIF d2 is VF\n")
    with pytest.raises(RuleSyntaxError, match=r"bad\.rules:4:12: expected 'and' or 'THEN'"):
        load_rules(p)


# -- saving ------------------------------------------------------------------------

floats = st.floats(0, 1, allow_nan=False, allow_infinity=False)


@st.composite
def any_rulebase(draw) -> RuleBase:
    def terms(lo: float, hi: float) -> np.ndarray:
        out = np.empty((4, 4, 3))
        for v in range(out.shape[0]):
            for t in range(4):
                a, b, c = sorted(lo + (hi - lo) * draw(floats) for _ in range(3))
                if a == c:
                    a, c = lo, hi
                out[v, t] = (a, b, c)
        return out

    ins = np.concatenate([terms(0, 1023), terms(0, 1023)])
    outs = terms(-10, 10)[:2]
    rules = draw(st.lists(st.builds(
        Rule,
        st.dictionaries(st.integers(0, 7), st.integers(0, 3), min_size=1).map(
            lambda d: tuple(d.items())),
        st.tuples(st.integers(0, 3), st.integers(0, 3))), max_size=14))
    return RuleBase(ins, outs, rules, draw(st.sampled_from(NO_RULE)))


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(any_rulebase())
def test_save_load_is_lossless(rb):
    assert parse_rules(format_rules(rb)) == rb


@settings(max_examples=50, deadline=None)
@given(st.binary(min_size=44, max_size=44))
def test_decoded_genomes_save_exactly(data):
    rb = decode_genome(np.unpackbits(np.frombuffer(data, dtype=np.uint8))[:350])
    text = format_rules(rb)
    assert parse_rules(text) == rb
    assert "partition" in text


def test_save_is_atomic(tmp_path, monkeypatch):
    rb = load_rules(controllers.RULESETS_DIR / "avoider.rules")
    p = tmp_path / "a.rules"
    p.write_text("old")
    save_rules(rb, p, header="saved by a test\nsecond line")
    text = p.read_text()
    assert text.startswith("# saved by a test\n# second line\n")
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.rules"]  # no temp file left

    import khepsim.atomic as atomic

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(atomic.os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        save_rules(decode_genome(random_genome(0)), p)
    assert p.read_text() == text  # the old file is intact
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.rules"]


# -- load_controller ---------------------------------------------------------------


def test_load_controller_accepts_names_rules_and_genomes(tmp_path):
    g = random_genome(42)
    rb = decode_genome(g)
    (tmp_path / "g.json").write_text(json.dumps({"genome": genome_to_str(g), "fitness": 1}))
    (tmp_path / "g.txt").write_text(genome_to_str(g)[:100] + "\n" + genome_to_str(g)[100:])
    save_rules(rb, tmp_path / "g.rules")
    x = np.random.default_rng(0).uniform(0, 1023, (5, 8))
    ref = FuzzyController(rb)(x)
    for path in ("g.json", "g.txt", "g.rules"):
        ctrl = load_controller(tmp_path / path)
        assert ctrl.rulebase == rb
        np.testing.assert_array_equal(ctrl(x), ref)
    assert load_controller("table2").rulebase.n_rules == 7
    assert load_controller(str(controllers.RULESETS_DIR / "avoider.rules")).n_rules > 0
    with pytest.raises(FileNotFoundError, match="shipped rule set"):
        load_controller("no_such_rules")
    (tmp_path / "bad.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="'genome'"):
        load_controller(tmp_path / "bad.json")


def test_import_is_light():
    import subprocess
    import sys

    code = ("import sys, controllers\n"
            "assert 'skfuzzy' not in sys.modules and 'matplotlib' not in sys.modules\n"
            "controllers.to_skfuzzy(controllers.load_rulebase('table2'))\n"
            "assert 'skfuzzy' in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], check=True,
                   cwd=str(Path(__file__).resolve().parents[1]))


@pytest.mark.parametrize("kind", ["directory", "fifo", "device", "too large"])
def test_only_regular_files_of_bounded_size_are_read(tmp_path, kind, monkeypatch):
    """A FIFO would block the read until someone writes, /dev/zero would never end it:
    each is one error naming the file, from its stat, before anything is read."""
    import os

    import controllers.ruletext as ruletext
    from controllers.fll import load_fll

    path = {"directory": tmp_path, "device": "/dev/zero"}.get(kind, tmp_path / "x.rules")
    if kind == "fifo":
        os.mkfifo(path)
    if kind == "too large":
        path.write_text("# padding\n" * 20)
        monkeypatch.setattr(ruletext, "MAX_RULE_FILE_BYTES", 100)
    for load in (load_rules, load_controller, load_fll):
        with pytest.raises(ValueError, match=str(path)):
            load(path)
