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
Reading (`parse_fll`, `load_fll`, `FllError`) lives in `controllers.fll_read`.
"""

from __future__ import annotations

import re
import unicodedata
from pathlib import Path

import numpy as np

from khepsim.atomic import write_text_atomic

from .engine import NO_RULE
from .fll_read import FllError, load_fll, parse_fll, parse_fll_controller
from .rulebase import (
    INPUT_NAMES,
    INPUT_TERMS,
    INPUT_UNIVERSE,
    OUTPUT_NAMES,
    OUTPUT_TERMS,
    OUTPUT_UNIVERSE,
    RuleBase,
)

DEFAULT_RESOLUTION = 1000
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_SENSORS = ("left side", "front left (45 deg)", "front, left of centre",
            "front, right of centre", "front right (45 deg)", "right side",
            "back right", "back left")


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


__all__ = ["DEFAULT_RESOLUTION", "FllError", "engine_name", "format_number", "load_fll",
           "parse_fll", "parse_fll_controller", "save_fll", "to_fll"]
