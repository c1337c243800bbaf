"""Rule bases in fuzzylite's FuzzyLite Language (FLL), written and read without fuzzylite.

FLL (https://fuzzylite.github.io/language) is line-oriented: a block header
``Engine: name``, ``InputVariable: name``, ``OutputVariable: name`` or ``RuleBlock: name``
starts a block, indented ``key: value`` lines set its properties, ``#`` starts a comment.
``to_fll`` writes the controller of paper section III so that fuzzylite computes what
``controllers.engine`` computes: AND = Minimum, Minimum implication, Maximum aggregation,
Centroid defuzzification, ``default: 0.000`` (the command when no rule fires, docs/model.md)
and ``lock-previous`` for the controller's ``no_rule`` setting: ``false`` for "zero",
``true`` for "hold" (fuzzylite then repeats the last value; ``default`` still gives 0
before the first one, as the engine does after ``reset()``).

Terms. A triangle a < b < c is written as fuzzylite's ``Triangle a b c``, the same
formula. A shoulder is not a fuzzylite Triangle: the engine gives the left shoulder
(b, b, c) membership 1 for every x <= b, fuzzylite's ``Triangle b b c`` gives 0 below b.
Where the corner b lies inside the universe (the avoider's ``VF 40 40 200``) that changes
the commands on almost every reading, by up to 10.6 speed units. So shoulders are written
as Trapezoids flat from the range's edge to the corner: (b, b, c) as
``Trapezoid lo lo b c`` and (a, b, b) as ``Trapezoid a b hi hi``. Those are 0 outside
[lo, hi], which the engine never sees (it clips readings into the universe); the inputs
get ``lock-range: true`` so that fuzzylite clips them the same way.

fuzzylite's Centroid integrates numerically (the midpoint rule on ``resolution`` samples)
where the engine is exact, so fuzzylite's commands differ from ours by the integration
error: at the default 1000 typically 1e-4 speed units on the shipped rule sets, up to
about 5e-3 where only rules of tiny firing strength fire (the aggregate is then a thin
block whose ends the samples place within half a spacing). Outputs, whose ranges bound
the centroid anyway, keep ``lock-range: false``.

Numbers are written with three decimals when that is exact and with the shortest
round-trip digits otherwise, so ``parse_fll(to_fll(rb)) == rb`` holds bit for bit.
"""

from __future__ import annotations

import math
import re
import unicodedata
from pathlib import Path

import numpy as np

from khepsim.atomic import write_text_atomic

from .engine import NO_RULE
from .rulebase import (
    INPUT_NAMES,
    INPUT_TERMS,
    INPUT_UNIVERSE,
    OUTPUT_NAMES,
    OUTPUT_TERMS,
    OUTPUT_UNIVERSE,
    Rule,
    RuleBase,
)
from .ruletext import read_text

DEFAULT_RESOLUTION = 1000
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_SCALAR = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|nan|[-+]?inf")
_HEDGES = {"not", "any", "very", "somewhat", "extremely", "seldom"}
_SENSORS = ("left side", "front left (45 deg)", "front, left of centre",
            "front, right of centre", "front right (45 deg)", "right side",
            "back right", "back left")


class FllError(ValueError):
    """An FLL text this project cannot read, at source:line."""

    def __init__(self, message: str, source: str, line: int) -> None:
        self.message, self.source, self.line = message, source, line
        super().__init__(f"{source}:{line}: {message}")


def format_number(x: float) -> str:
    """Three decimals when exact (``0.000``, ``1023.000``), else the shortest exact digits."""
    x = float(x) + 0.0  # no "-0.000"
    fixed = f"{x:.3f}"
    if float(fixed) == x:
        return fixed
    return np.format_float_positional(x, unique=True, trim="0")


def engine_name(text: str) -> str:
    """An FLL engine name (letters, digits, _; not starting with a digit) from ``text``.

    For names taken from file names: ``"my-rules"`` -> ``"my_rules"``, ``"2024 run"`` ->
    ``"_2024_run"``, accents dropped (``"règles"`` -> ``"regles"``); ``"khepera"`` when
    nothing usable is left (``""``, ``"規則"``).
    """
    ascii_text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode()
    name = re.sub(r"[^A-Za-z0-9_]+", "_", ascii_text).strip("_")
    if not name:
        return "khepera"
    return "_" + name if name[0].isdigit() else name


def _term_line(name: str, abc: np.ndarray, lo: float, hi: float) -> str:
    """One ``term:`` line that fuzzylite evaluates as the engine does on [lo, hi].

    A shoulder becomes a Trapezoid reaching the universe's edge, because fuzzylite's
    Triangle is 0 below a left shoulder's corner (above a right one's) where the engine
    gives 1.
    """
    a, b, c = (float(v) for v in abc)
    if a == b:
        shape, corners = "Trapezoid", (lo, lo, b, c)
    elif b == c:
        shape, corners = "Trapezoid", (a, b, hi, hi)
    else:
        shape, corners = "Triangle", (a, b, c)
    return f"  term: {name} {shape} {' '.join(format_number(v) for v in corners)}"


def _terms(names: tuple[str, ...], terms: np.ndarray, universe: tuple[float, float]
           ) -> list[str]:
    return [_term_line(n, abc, *universe) for n, abc in zip(names, terms, strict=True)]


def to_fll(rulebase: RuleBase, name: str = "khepera", *,
           resolution: int = DEFAULT_RESOLUTION, no_rule: str | None = None) -> str:
    """The rule base as FLL text (ends with a newline).

    Inputs d0..d7 in reading units [0, 1023] with terms VF, F, C, VC; outputs v0 (left
    wheel) and v1 (right wheel) in speed units [-10, 10] with terms BH, B, F, FH; one
    rule block "rules" with the rules in order. ``resolution``: samples of fuzzylite's
    Centroid defuzzifier. ``no_rule``: the controller's setting (``NO_RULE``; None: the
    rule base's own ``rulebase.no_rule``), written as ``lock-previous`` of both outputs.
    """
    no_rule = rulebase.no_rule if no_rule is None else no_rule
    if not _IDENTIFIER.fullmatch(name):
        raise ValueError(f"engine name must be an identifier (letters, digits, _), got {name!r}"
                         f"; engine_name() makes one")
    if int(resolution) < 1:
        raise ValueError(f"resolution must be at least 1, got {resolution}")
    if no_rule not in NO_RULE:
        raise ValueError(f"no_rule: expected one of {NO_RULE}, got {no_rule!r}")
    lo, hi = (format_number(v) for v in INPUT_UNIVERSE)
    vlo, vhi = (format_number(v) for v in OUTPUT_UNIVERSE)
    lock_previous = "true" if no_rule == "hold" else "false"
    out = [
        "# Lee & Cho fuzzy sensory-motor controller of a Khepera I (written by controllers.fll)",
        "# Shoulder terms are Trapezoids from the range's edge: membership 1 up to the corner",
        f"Engine: {name}",
        "description: IR readings d0..d7 to wheel commands v0 (left) and v1 (right)",
    ]
    for i, var in enumerate(INPUT_NAMES):
        # lock-range: fuzzylite clips readings into the range, as the engine does
        out += [f"InputVariable: {var}",
                f"  description: IR reading of sensor {i}, {_SENSORS[i]}; 0 = nothing seen",
                "  enabled: true", f"  range: {lo} {hi}", "  lock-range: true"]
        out += _terms(INPUT_TERMS, rulebase.input_terms[i], INPUT_UNIVERSE)
    for o, var in enumerate(OUTPUT_NAMES):
        side = ("left", "right")[o]
        out += [f"OutputVariable: {var}",
                f"  description: {side} wheel command in Khepera speed units (1 = 8 mm/s)",
                "  enabled: true", f"  range: {vlo} {vhi}", "  lock-range: false",
                "  aggregation: Maximum", f"  defuzzifier: Centroid {int(resolution)}",
                "  default: 0.000", f"  lock-previous: {lock_previous}"]
        out += _terms(OUTPUT_TERMS, rulebase.output_terms[o], OUTPUT_UNIVERSE)
    out += ["RuleBlock: rules", "  description: Mamdani min-max inference, rules in order",
            "  enabled: true", "  conjunction: Minimum", "  disjunction: Maximum",
            "  implication: Minimum", "  activation: General"]
    out += ["  rule: " + rule.text("{var} is {term}", "if", "then") for rule in rulebase.rules]
    return "\n".join(out) + "\n"


def save_fll(rulebase: RuleBase, path: str | Path, name: str | None = None, *,
             resolution: int = DEFAULT_RESOLUTION, no_rule: str | None = None) -> Path:
    """Write ``to_fll`` text to ``path`` atomically (temporary file, then rename).

    ``name``: the engine name; by default ``engine_name`` of the file name's stem.
    """
    if name is None:
        name = engine_name(Path(path).stem)
    return write_text_atomic(path, to_fll(rulebase, name, resolution=resolution,
                                          no_rule=no_rule))


def load_fll(path: str | Path) -> RuleBase:
    """``parse_fll`` of a file, read as rule-set files are (`ruletext.read_text`: UTF-8,
    a leading byte-order mark dropped, as Windows editors write one; regular files of
    bounded size only)."""
    path = Path(path)
    return parse_fll(read_text(path), source=str(path))


class _Reader:
    """The state of one parse: which variables and terms are declared, and where."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.inputs: dict[int, np.ndarray] = {}
        self.outputs: dict[int, np.ndarray] = {}
        self.term_lines: dict[tuple[str, int, int], int] = {}
        self.var_lines: dict[tuple[str, int], int] = {}
        self.rules: list[Rule] = []
        self.block: str | None = None  # "Engine", "InputVariable", ...
        self.var: int = -1
        self.seen: set[str] = set()  # properties set in the current block
        self.lock_previous: dict[int, tuple[bool, int]] = {}  # output: (value, line)

    def error(self, message: str, line: int) -> FllError:
        return FllError(message, self.source, line)

    def number(self, text: str, line: int, finite: bool = True) -> float:
        if not _SCALAR.fullmatch(text):
            raise self.error(f"expected a number, got {text!r}", line)
        value = float(text)
        if finite and not math.isfinite(value):
            raise self.error(f"expected a finite number, got {text!r}", line)
        return value

    def boolean(self, text: str, line: int) -> bool:
        if text not in ("true", "false"):
            raise self.error(f"expected true or false, got {text!r}", line)
        return text == "true"

    def require(self, key: str, value: str, expected: str, line: int, why: str) -> None:
        if value != expected:
            raise self.error(f"{key}: expected {expected!r} ({why}), got {value!r}", line)


_BLOCK_KEYS = {
    "Engine": {"description"},
    "InputVariable": {"description", "enabled", "range", "lock-range", "term"},
    "OutputVariable": {"description", "enabled", "range", "lock-range", "aggregation",
                       "defuzzifier", "default", "lock-previous", "term"},
    "RuleBlock": {"description", "enabled", "conjunction", "disjunction", "implication",
                  "activation", "rule"},
}


def _start_block(r: _Reader, key: str, value: str, n: int) -> None:
    if key == "Engine":
        if r.block is not None:
            raise r.error("a second 'Engine:' (one engine per text)", n)
    elif r.block is None:
        raise r.error(f"expected 'Engine: name' before '{key}:'", n)
    r.block, r.seen = key, set()
    if key in ("InputVariable", "OutputVariable"):
        names, table = ((INPUT_NAMES, r.inputs) if key == "InputVariable"
                        else (OUTPUT_NAMES, r.outputs))
        if value not in names:
            raise r.error(f"{key}: expected one of {', '.join(names)}, got {value!r}", n)
        r.var = names.index(value)
        if r.var in table:
            raise r.error(f"{key} {value} is declared twice", n)
        table[r.var] = np.full((4, 3), np.nan)
        r.var_lines[("input" if key == "InputVariable" else "output", r.var)] = n


_SHAPES = {"Triangle": 3, "Trapezoid": 4}  # term shape: number of vertices


def _as_triangle(shape: str, v: tuple[float, ...], lo: float, hi: float) -> tuple[float, ...]:
    """The engine's (a, b, c) that the fuzzylite term evaluates as on [lo, hi].

    Raises ValueError (a message) for shapes the engine has no term for.
    """
    if list(v) != sorted(v) or not v[0] < v[-1]:
        raise ValueError("vertices must be ascending and not all equal")
    if v[0] < lo or v[-1] > hi:
        raise ValueError(f"vertices must lie in the range {lo:g} {hi:g}")
    if shape == "Triangle":
        a, b, c = v
        # fuzzylite's Triangle is 0 below a (above c); a shoulder is 1 there
        if a == b != lo:
            raise ValueError(f"'Triangle a a c' is 0 below a; the left shoulder that is 1 "
                             f"there is 'Trapezoid {lo:g} {lo:g} a c'")
        if b == c != hi:
            raise ValueError(f"'Triangle a c c' is 0 above c; the right shoulder that is 1 "
                             f"there is 'Trapezoid a c {hi:g} {hi:g}'")
        return a, b, c
    a, b, c, d = v
    left, right = a == b == lo, c == d == hi
    if left and right:
        raise ValueError("a Trapezoid that is 1 on the whole range is no controller term")
    if left and c < d:  # 1 from the range's edge to c: the left shoulder (c, c, d)
        return c, c, d
    if right and a < b:  # 1 from b to the range's edge: the right shoulder (a, b, b)
        return a, b, b
    if a < b == c < d:  # a Trapezoid with one top vertex is the Triangle (a, b, d)
        return a, b, d
    raise ValueError(f"a Trapezoid must be a shoulder ('Trapezoid {lo:g} {lo:g} b c' or "
                     f"'Trapezoid a b {hi:g} {hi:g}') or a triangle (b == c)")


def _term(r: _Reader, value: str, n: int) -> None:
    is_input = r.block == "InputVariable"
    names, table = (INPUT_TERMS, r.inputs) if is_input else (OUTPUT_TERMS, r.outputs)
    parts = value.split()
    if len(parts) < 2:
        raise r.error(f"term: expected 'name Triangle a b c' or 'name Trapezoid a b c d', "
                      f"got {value!r}", n)
    term, shape = parts[:2]
    if term not in names:
        raise r.error(f"term: expected a term name in {', '.join(names)}, got {term!r}", n)
    if shape not in _SHAPES:
        raise r.error(f"term {term}: only Triangle and Trapezoid terms are supported, got "
                      f"{shape!r}", n)
    if len(parts) != 2 + _SHAPES[shape]:
        raise r.error(f"term {term}: {shape} takes {_SHAPES[shape]} numbers, got "
                      f"{len(parts) - 2}", n)
    t = names.index(term)
    kind = "input" if is_input else "output"
    if (kind, r.var, t) in r.term_lines:
        raise r.error(f"term {term} is declared twice", n)
    r.term_lines[(kind, r.var, t)] = n
    vertices = tuple(r.number(p, n) for p in parts[2:])
    try:
        table[r.var][t] = _as_triangle(shape, vertices, *(INPUT_UNIVERSE if is_input
                                                          else OUTPUT_UNIVERSE))
    except ValueError as exc:
        raise r.error(f"term {term} {shape} {' '.join(parts[2:])}: {exc}", n) from None


def _rule(r: _Reader, text: str, n: int) -> None:
    words = text.split()
    if len(words) < 8 or words[0] != "if" or "then" not in words:
        raise r.error(f"rule: expected 'if d_i is TERM [and ...] then v0 is TERM and v1 is "
                      f"TERM', got {text!r}", n)
    then = words.index("then")
    antecedent, consequent = words[1:then], words[then + 1:]
    if "with" in consequent:
        k = consequent.index("with")
        if len(consequent) != k + 2 or r.number(consequent[k + 1], n) != 1.0:
            raise r.error("rule: only the weight 'with 1.0' is supported", n)
        consequent = consequent[:k]

    def clauses(tokens: list[str], names: tuple[str, ...], terms: tuple[str, ...],
                part: str) -> list[tuple[int, int]]:
        out = []
        for k in range(0, len(tokens), 4):
            clause = tokens[k:k + 3]
            if k > 0 and tokens[k - 1] != "and":
                raise r.error(f"rule: only 'and' joins clauses, got {tokens[k - 1]!r}", n)
            if len(clause) != 3 or clause[1] != "is":
                raise r.error(f"rule {part}: expected 'variable is TERM', got "
                              f"{' '.join(clause)!r}", n)
            var, _, term = clause
            if term in _HEDGES:
                raise r.error(f"rule {part}: hedges such as {term!r} are not supported", n)
            if var not in names:
                raise r.error(f"rule {part}: expected a variable in {', '.join(names)}, "
                              f"got {var!r}", n)
            if term not in terms:
                raise r.error(f"rule {part}: expected a term of {var} in {', '.join(terms)}, "
                              f"got {term!r}", n)
            out.append((names.index(var), terms.index(term)))
        if len(tokens) % 4 != 3:
            raise r.error(f"rule {part}: incomplete clause in {' '.join(tokens)!r}", n)
        return out

    conds = clauses(antecedent, INPUT_NAMES, INPUT_TERMS, "antecedent")
    outs = dict(clauses(consequent, OUTPUT_NAMES, OUTPUT_TERMS, "consequent"))
    if len(outs) != 2 or len(consequent) != 7:
        raise r.error("rule consequent: expected exactly 'v0 is TERM and v1 is TERM'", n)
    try:
        r.rules.append(Rule(tuple(conds), (outs[0], outs[1])))
    except ValueError as exc:
        raise r.error(f"rule: {exc}", n) from None


def _property(r: _Reader, key: str, value: str, n: int) -> None:
    if r.block is None:
        raise r.error(f"expected 'Engine: name' before '{key}:'", n)
    if key not in _BLOCK_KEYS[r.block]:
        raise r.error(f"'{key}' is not a property of {r.block}", n)
    if key in r.seen and key not in ("term", "rule"):
        raise r.error(f"'{key}' is set twice in this {r.block}", n)
    r.seen.add(key)
    if key == "description":
        return
    if key == "term":
        return _term(r, value, n)
    if key == "rule":
        return _rule(r, value, n)
    if key == "enabled":
        if not r.boolean(value, n):
            raise r.error(f"enabled: false is not supported (a disabled {r.block} changes "
                          f"the controller)", n)
    elif key == "lock-range":
        r.boolean(value, n)  # clamping to the range never changes in-range values
    elif key == "range":
        parts = value.split()
        if len(parts) != 2:
            raise r.error(f"range: expected two numbers, got {value!r}", n)
        got = tuple(r.number(p, n) for p in parts)
        want = INPUT_UNIVERSE if r.block == "InputVariable" else OUTPUT_UNIVERSE
        if got != want:
            raise r.error(f"range: expected {want[0]:g} {want[1]:g} (the universe), got "
                          f"{value!r}", n)
    elif key == "aggregation":
        r.require(key, value, "Maximum", n, "max aggregation")
    elif key == "defuzzifier":
        parts = value.split()
        if not parts or parts[0] != "Centroid" or len(parts) > 2:
            raise r.error(f"defuzzifier: expected 'Centroid [resolution]', got {value!r}", n)
        if len(parts) == 2 and not parts[1].isdigit():
            raise r.error(f"defuzzifier: resolution must be an integer, got {parts[1]!r}", n)
    elif key == "default":
        if r.number(value, n, finite=False) != 0.0:
            raise r.error(f"default: expected 0 (a wheel gets 0 when no rule fires, or "
                          f"before the first command it holds), got {value!r}", n)
    elif key == "lock-previous":
        r.lock_previous[r.var] = (r.boolean(value, n), n)
    elif key in ("conjunction", "implication"):
        r.require(key, value, "Minimum", n, "AND = min, Mamdani min implication")
    elif key == "activation":
        r.require(key, value, "General", n, "every rule takes part")
    # disjunction: rules never use 'or' (they are rejected), so any S-norm is fine


def parse_fll(text: str, source: str = "<string>") -> RuleBase:
    """Read FLL text written by ``to_fll`` (or by hand, within what the controller is).

    Accepted: comments, blank lines, any indentation and block order, descriptions,
    ``lock-range`` either way, any Centroid resolution, any disjunction, several rule
    blocks (their rules in file order), ``with 1.0`` rule weights, Triangles a < b < c
    and shoulders as written by ``to_fll`` (also ``Triangle lo lo c`` and
    ``Triangle a b hi``, the same functions), ``lock-previous`` either way (see
    ``parse_fll_controller``). Rejected with ``FllError`` (source:line): anything the
    controller cannot represent, such as another term shape, a Triangle shoulder whose
    corner is inside the range (fuzzylite makes it 0 beyond the corner), a norm,
    defuzzifier or default other than ours, hedges, ``or``, a missing variable or term,
    or a range other than the universe.
    """
    return parse_fll_controller(text, source)[0]


def parse_fll_controller(text: str, source: str = "<string>") -> tuple[RuleBase, str]:
    """``parse_fll`` and the controller's ``no_rule`` setting: "hold" where the outputs
    have ``lock-previous: true``, "zero" where false or absent (both outputs must agree:
    the controller holds both wheels or neither)."""
    r = _read(text, source)
    inputs = np.array([r.inputs[i] for i in range(len(INPUT_NAMES))])
    outputs = np.array([r.outputs[o] for o in range(len(OUTPUT_NAMES))])
    no_rule = _no_rule(r)
    try:
        rulebase = RuleBase(inputs, outputs, tuple(r.rules), no_rule)
    except ValueError as exc:  # the terms were checked line by line; this is a safety net
        raise r.error(str(exc), len(text.splitlines())) from None
    return rulebase, no_rule


def _no_rule(r: _Reader) -> str:
    locks = [r.lock_previous.get(o, (False, r.var_lines[("output", o)]))
             for o in range(len(OUTPUT_NAMES))]
    if len({lock for lock, _ in locks}) > 1:
        raise r.error(f"lock-previous: {OUTPUT_NAMES[0]} and {OUTPUT_NAMES[1]} must agree "
                      f"(the controller holds both wheels or neither)", locks[1][1])
    return "hold" if locks[0][0] else "zero"


def _read(text: str, source: str) -> _Reader:
    """Parse every line and check that every variable and term is declared."""
    r = _Reader(source)
    n = 0
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        key, colon, value = line.partition(":")
        key, value = key.strip(), value.strip()
        if not colon:
            raise r.error(f"expected 'key: value', got {line!r}", n)
        if key in _BLOCK_KEYS:
            _start_block(r, key, value, n)
        else:
            _property(r, key, value, n)
    if r.block is None:
        raise r.error("no 'Engine:' found: not an FLL text", max(n, 1))
    for kind, names, terms, table in (("input", INPUT_NAMES, INPUT_TERMS, r.inputs),
                                      ("output", OUTPUT_NAMES, OUTPUT_TERMS, r.outputs)):
        for v, var in enumerate(names):
            if v not in table:
                raise r.error(f"{kind} variable {var} is not declared", n)
            for t, term in enumerate(terms):
                if (kind, v, t) not in r.term_lines:
                    raise r.error(f"{kind} variable {var} has no term {term}",
                                  r.var_lines[(kind, v)])
    return r
