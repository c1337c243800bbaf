"""Fuzzy rule bases of the Lee & Cho controller (paper section III).

A :class:`RuleBase` holds, for each input d0..d7, four triangular terms VF, F, C, VC on
U_d = [0, 1023] (sensor reading units), for each output v0 (LEFT wheel) and v1 (RIGHT
wheel) four terms BH, B, F, FH on U_v = [-10, 10] (Khepera speed units), and the rules.

Triangle semantics (eq. 3, extended to shoulders): a term (a, b, c) with a <= b <= c and
a < c has membership ``max(min(L(x), R(x)), 0)`` clipped to [0, 1], where
``L = (x - a) / (b - a)`` and ``R = (c - x) / (c - b)``. A *shoulder* a == b means L == 1
(membership 1 for every x <= b), b == c means R == 1 (1 for every x >= b). For all shapes
of eq. (4) this is exactly ``skfuzzy.trimf`` on the universe. Corners must lie inside the
variable's universe.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

INPUT_TERMS: tuple[str, ...] = ("VF", "F", "C", "VC")
OUTPUT_TERMS: tuple[str, ...] = ("BH", "B", "F", "FH")
INPUT_NAMES: tuple[str, ...] = tuple(f"d{i}" for i in range(8))
OUTPUT_NAMES: tuple[str, ...] = ("v0", "v1")
N_INPUTS = 8
N_OUTPUTS = 2
N_TERMS = 4
INPUT_UNIVERSE: tuple[float, float] = (0.0, 1023.0)
#: What a controller commands at a step where none of its rules fire: "zero" (both
#: wheels 0, the default of docs/model.md) or "hold" (the last command it gave).
NO_RULE: tuple[str, ...] = ("zero", "hold")
OUTPUT_UNIVERSE: tuple[float, float] = (-10.0, 10.0)


def grid_points(lo: float, hi: float) -> np.ndarray:
    """The ten evenly spaced points b^k = lo + k (hi - lo) / 9, k = 0..9, shape (10,).

    The genome places the two free breakpoints of a variable on points k = 1..8; every
    module computes them with this one expression so that floats compare exactly.
    """
    return np.array([lo + k * (hi - lo) / 9 for k in range(10)], dtype=np.float64)


def partition_terms(lo: float, hi: float, p: float, q: float) -> np.ndarray:
    """The four terms of eq. (4) for breakpoints lo < p < q < hi, shape (4, 3).

    Rows are (a, b, c) of tri(lo, lo, p), tri(lo, p, q), tri(p, q, hi), tri(q, hi, hi).
    """
    if not lo < p < q < hi:
        raise ValueError(f"partition breakpoints need {lo} < p < q < {hi}, got p={p}, q={q}")
    return np.array([[lo, lo, p], [lo, p, q], [p, q, hi], [q, hi, hi]], dtype=np.float64)


def is_partition(terms: np.ndarray, lo: float, hi: float) -> bool:
    """Whether a (4, 3) term array has the eq. (4) shape on [lo, hi] (any p < q)."""
    t = np.asarray(terms, dtype=np.float64)
    p, q = t[0, 2], t[3, 0]
    if not lo < p < q < hi:
        return False
    return bool(np.array_equal(t, partition_terms(lo, hi, p, q)))


def membership(x: np.ndarray | float, abc: Sequence[float]) -> np.ndarray:
    """Membership of x in the triangle (a, b, c), with the shoulder rule of this module.

    x: any shape, in the variable's units; returns float64 of x's shape, in [0, 1].
    This is the readable reference; the engine uses an equivalent vectorised form.
    """
    a, b, c = (float(v) for v in abc)
    x = np.asarray(x, dtype=np.float64)
    left = np.ones_like(x) if a == b else (x - a) / (b - a)
    right = np.ones_like(x) if b == c else (c - x) / (c - b)
    return np.clip(np.minimum(left, right), 0.0, 1.0)


def _validate_terms(terms: np.ndarray, names: Sequence[str], term_names: Sequence[str],
                    lo: float, hi: float) -> None:
    a, b, c = terms[..., 0], terms[..., 1], terms[..., 2]
    # all checks at once first (NaN fails them); the loop below names the first problem
    if (np.isfinite(terms).all() and (a <= b).all() and (b <= c).all() and (a < c).all()
            and (a >= lo).all() and (c <= hi).all()):
        return
    for v, name in enumerate(names):
        for t, term in enumerate(term_names):
            a, b, c = terms[v, t]
            where = f"{name} term {term} ({a!r}, {b!r}, {c!r})"
            if not np.all(np.isfinite(terms[v, t])):
                raise ValueError(f"{where}: corners must be finite")
            if not a <= b <= c:
                raise ValueError(f"{where}: corners must satisfy a <= b <= c")
            if not a < c:
                raise ValueError(f"{where}: a zero-width term (a == c) is not allowed")
            if a < lo or c > hi:
                raise ValueError(f"{where}: corners must lie in the universe [{lo}, {hi}]")


@dataclass(frozen=True)
class Rule:
    """One fuzzy rule: IF (d_i = term) and ... THEN (v0 = term) and (v1 = term).

    conditions: (input_index 0..7, term_index 0..3 into INPUT_TERMS) pairs, at least one,
    each input at most once; stored sorted by input index, so two rules that differ only
    in the order of their conditions are equal. outputs: (v0 term, v1 term), indices into
    OUTPUT_TERMS.
    """

    conditions: tuple[tuple[int, int], ...]
    outputs: tuple[int, int]

    def __post_init__(self) -> None:
        conds = tuple(sorted((int(i), int(t)) for i, t in self.conditions))
        if not conds:
            raise ValueError("a rule needs at least one condition")
        inputs = [i for i, _ in conds]
        if len(set(inputs)) != len(inputs):
            raise ValueError(f"a rule may use each input once, got inputs {inputs}")
        for i, t in conds:
            if not 0 <= i < N_INPUTS:
                raise ValueError(f"input index {i} out of range 0..{N_INPUTS - 1}")
            if not 0 <= t < N_TERMS:
                raise ValueError(f"input term index {t} out of range 0..{N_TERMS - 1}")
        outs = tuple(int(o) for o in self.outputs)
        if len(outs) != N_OUTPUTS or not all(0 <= o < N_TERMS for o in outs):
            raise ValueError(f"outputs must be two term indices 0..3, got {self.outputs!r}")
        object.__setattr__(self, "conditions", conds)
        object.__setattr__(self, "outputs", outs)

    @property
    def inputs(self) -> tuple[int, ...]:
        """Input indices that take part in the condition, ascending."""
        return tuple(i for i, _ in self.conditions)

    def text(self, clause: str = "({var} = {term})", if_: str = "IF", then: str = "THEN") -> str:
        """The rule in words; ``clause`` formats each ``var``/``term`` pair.

        The default is the paper's Table II style; the rule-set text and FLL writers
        pass their own grammar's clause and keywords.
        """
        ifs = " and ".join(clause.format(var=INPUT_NAMES[i], term=INPUT_TERMS[t])
                           for i, t in self.conditions)
        thens = " and ".join(clause.format(var=OUTPUT_NAMES[o], term=OUTPUT_TERMS[t])
                             for o, t in enumerate(self.outputs))
        return f"{if_} {ifs} {then} {thens}"

    def __str__(self) -> str:
        return self.text()


def _frozen_terms(terms: object, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.array(terms, dtype=np.float64)  # copies, so the caller's array stays theirs
    if arr.shape != shape:
        raise ValueError(f"term array must have shape {shape}, got {arr.shape}")
    arr += 0.0  # -0.0 -> 0.0, so that equal rule bases hash equally
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class RuleBase:
    """An immutable Mamdani rule base.

    input_terms: (8, 4, 3) float64, input_terms[i, t] = (a, b, c) of term INPUT_TERMS[t]
    of d_i, in reading units [0, 1023]. output_terms: (2, 4, 3) float64, the same for v0,
    v1 in speed units [-10, 10]. rules: the rules in order; "Rule 1" is rules[0].
    no_rule: what the wheels get at a step where no rule fires (`NO_RULE`): the rule
    base's author says so, because a controller evolved with "hold" drives differently
    with "zero"; it travels with the rule base through rule-set text and FLL files, is
    not in the 350-bit genome, and is what a `FuzzyController` uses unless told otherwise.
    Arrays are read-only copies. Equality compares all numbers exactly, and no_rule.
    """

    input_terms: np.ndarray
    output_terms: np.ndarray
    rules: tuple[Rule, ...] = ()
    no_rule: str = "zero"

    def __post_init__(self) -> None:
        inp = _frozen_terms(self.input_terms, (N_INPUTS, N_TERMS, 3))
        out = _frozen_terms(self.output_terms, (N_OUTPUTS, N_TERMS, 3))
        _validate_terms(inp, INPUT_NAMES, INPUT_TERMS, *INPUT_UNIVERSE)
        _validate_terms(out, OUTPUT_NAMES, OUTPUT_TERMS, *OUTPUT_UNIVERSE)
        rules = tuple(self.rules)
        for r in rules:
            if not isinstance(r, Rule):
                raise TypeError(f"rules must be Rule objects, got {type(r).__name__}")
        if self.no_rule not in NO_RULE:
            raise ValueError(f"no_rule: expected one of {NO_RULE}, got {self.no_rule!r}")
        object.__setattr__(self, "input_terms", inp)
        object.__setattr__(self, "output_terms", out)
        object.__setattr__(self, "rules", rules)

    @classmethod
    def from_breakpoints(cls, input_breaks: Iterable[Sequence[float]],
                         output_breaks: Iterable[Sequence[float]],
                         rules: Iterable[Rule] = ()) -> RuleBase:
        """Rule base with eq. (4) terms: input_breaks (8, 2) as (a_i, b_i) in reading units,
        output_breaks (2, 2) as (c_i, d_i) in speed units."""
        inp = [partition_terms(*INPUT_UNIVERSE, p, q) for p, q in input_breaks]
        out = [partition_terms(*OUTPUT_UNIVERSE, p, q) for p, q in output_breaks]
        return cls(np.array(inp), np.array(out), tuple(rules))

    @property
    def n_rules(self) -> int:
        """Number of rules (each has at least one condition, so all count for eq. 18)."""
        return len(self.rules)

    @property
    def n_fuzzy_sets(self) -> int:
        """Antecedent conditions summed over the rules (eq. 18's default count)."""
        return sum(len(r.conditions) for r in self.rules)

    def distinct_fuzzy_sets(self) -> tuple[tuple[int, int], ...]:
        """The distinct (input_index, term_index) pairs used by any rule, sorted."""
        return tuple(sorted({c for r in self.rules for c in r.conditions}))

    def count_fuzzy_sets(self, distinct: bool = False) -> int:
        """Fuzzy-set count for eq. (18): conditions summed over rules, or distinct pairs."""
        return len(self.distinct_fuzzy_sets()) if distinct else self.n_fuzzy_sets

    @property
    def used_inputs(self) -> tuple[int, ...]:
        """Input indices that appear in at least one rule, ascending."""
        return tuple(sorted({i for r in self.rules for i in r.inputs}))

    def used_output_terms(self, output: int) -> tuple[int, ...]:
        """Term indices of output 0 (v0) or 1 (v1) that some rule concludes, ascending."""
        return tuple(sorted({r.outputs[output] for r in self.rules}))

    def is_partition(self) -> bool:
        """Whether every variable has eq. (4) terms (as decoded genomes do)."""
        return all(is_partition(t, *INPUT_UNIVERSE) for t in self.input_terms) and all(
            is_partition(t, *OUTPUT_UNIVERSE) for t in self.output_terms
        )

    def outputs_are_partition(self) -> bool:
        """Whether v0 and v1 both have eq. (4) terms (enables the engine's closed form)."""
        return all(is_partition(t, *OUTPUT_UNIVERSE) for t in self.output_terms)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RuleBase):
            return NotImplemented
        return (
            self.rules == other.rules
            and self.no_rule == other.no_rule
            and np.array_equal(self.input_terms, other.input_terms)
            and np.array_equal(self.output_terms, other.output_terms)
        )

    def __hash__(self) -> int:
        return hash((self.input_terms.tobytes(), self.output_terms.tobytes(), self.rules,
                     self.no_rule))

    def __reduce__(self):  # rebuild through __init__: validated, arrays read-only again
        return type(self), (self.input_terms, self.output_terms, self.rules, self.no_rule)

    def with_no_rule(self, no_rule: str) -> RuleBase:
        """The same rule base with another `NO_RULE` setting."""
        return RuleBase(self.input_terms, self.output_terms, self.rules, no_rule)

    def __str__(self) -> str:
        if not self.rules:
            return "(no rules)"
        return "\n".join(f"Rule {k} : {r}" for k, r in enumerate(self.rules, start=1))

    def __repr__(self) -> str:
        return (
            f"RuleBase(n_rules={self.n_rules}, n_fuzzy_sets={self.n_fuzzy_sets}, "
            f"used_inputs={self.used_inputs}"
            + (f", no_rule={self.no_rule!r})" if self.no_rule != "zero" else ")")
        )
