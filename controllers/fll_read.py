"""Reading fuzzylite's FLL into a rule base: what `controllers.fll` writes, and what a
person writes by hand within what the controller of paper section III is (the accepted
subset is in `parse_fll`'s docstring)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from khepsim.controller_spec import MAX_CONTROLLER_BYTES
from khepsim.textfile import read_text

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

_SCALAR = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|nan|[-+]?inf")
_HEDGES = {"not", "any", "very", "somewhat", "extremely", "seldom"}


class FllError(ValueError):
    """An FLL text this project cannot read, at source:line."""

    def __init__(self, message: str, source: str, line: int) -> None:
        self.message, self.source, self.line = message, source, line
        super().__init__(f"{source}:{line}: {message}")


def load_fll(path: str | Path) -> RuleBase:
    """``parse_fll`` of a file: UTF-8, a leading byte-order mark dropped (as rule-set
    files drop it: Windows editors write one), a regular file of at most the controller
    files' cap (`khepsim.textfile.read_text`; errors name the file)."""
    path = Path(path)
    text = read_text(path, what="an FLL file", max_bytes=MAX_CONTROLLER_BYTES)
    return parse_fll(text, source=str(path))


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
