"""The rule base as a scikit-fuzzy ControlSystem: the specification and the oracle.

``to_skfuzzy`` builds Antecedents d0..d7 (only those some rule uses end up in the system),
Consequents v0, v1 with centroid defuzzification, and one skfuzzy Rule per rule (AND =
np.fmin, max accumulation, Mamdani min implication, all skfuzzy defaults).

Exactness. skfuzzy 0.5 evaluates every membership function by linear interpolation on
its universe, and before defuzzifying adds, per term, the points where that term crosses
its own cut level (``CrispValueCalculator.find_memberships``); its centroid is exact for
a function that is linear between the points. So the universes hold every term corner
(inputs and outputs) and, for the outputs, every pairwise intersection of the lines
through the term edges. That is not yet enough: the aggregate max_u min(cut_u, mu_u) also
kinks where a term's edge reaches *another* term's cut level (mu_S(x) = cut_T), which
depends on the inputs and is not a point skfuzzy adds. With ``exact=True`` (default)
every rule therefore also concludes auxiliary terms ``aux_S_T`` = min(mu_S, mu_T) on the
same output, one for each pair of overlapping concluded terms S != T, T the rule's own
term (such a kink needs mu_S = cut_T > 0 where mu_T >= cut_T, so inside both supports).
An auxiliary term gets cut level cut_T, so skfuzzy adds its crossings at cut_T, which
include the kink; and min(cut_T, mu_S, mu_T) <= min(cut_T, mu_T), so it never changes the
aggregate. ``exact=False`` leaves them out; on these sparse universes the centroid is
then off by up to ~0.3 speed units (measured on random genomes).

Performance. Stock ``ControlSystem.rules`` returns a new generator that recomputes the
rule order with networkx on every ``compute()`` (about 85 % of its time). With
``cache_rule_order=True`` a subclass caches that order per graph; the numbers computed
are the same. scikit-fuzzy keeps every object it ever saw alive (skfuzzy issue #245), so
these systems are for the oracle and for reference runs only, not for the GA.
"""

from __future__ import annotations

import warnings
from functools import lru_cache

import numpy as np

from .rulebase import (
    INPUT_NAMES,
    INPUT_TERMS,
    INPUT_UNIVERSE,
    N_OUTPUTS,
    OUTPUT_NAMES,
    OUTPUT_TERMS,
    OUTPUT_UNIVERSE,
    RuleBase,
)


@lru_cache(maxsize=1)
def _cached_control_system_class() -> type:
    from skfuzzy import control as ctrl

    class CachedOrderControlSystem(ctrl.ControlSystem):
        """ControlSystem that skips work which cannot change any computed number.

        In these systems every rule reads only Antecedent terms and writes only
        Consequent terms, so skfuzzy's RuleOrderGenerator always yields the rules in
        graph order (``_can_calc_rule`` is true for each); compute that order once per
        graph instead of on every compute(). ``add_rule_n`` only builds a graph for
        ``view_n()`` and is skipped.
        """

        @property
        def rules(self):  # type: ignore[override]
            graph = self.graph
            if getattr(self, "_order_graph", None) is not graph:
                self._order = [n for n in graph.nodes() if isinstance(n, ctrl.Rule)]
                self._order_graph = graph
            return iter(self._order)

        def add_rule_n(self, rule) -> None:  # type: ignore[override]
            pass

    return CachedOrderControlSystem


def _edge_lines(terms: np.ndarray) -> list[tuple[float, float]]:
    """(slope, intercept) of every edge and of the level 1 of a (4, 3) term array."""
    lines = [(0.0, 1.0)]
    for a, b, c in terms:
        if a < b:
            lines.append((1.0 / (b - a), -a / (b - a)))
        if b < c:
            lines.append((-1.0 / (c - b), c / (c - b)))
    return lines


def universe_points(terms: np.ndarray, lo: float, hi: float, intersections: bool) -> np.ndarray:
    """Sorted universe: lo, hi, all corners and, if asked, edge-line intersections."""
    pts = [lo, hi, *np.asarray(terms, dtype=np.float64).ravel()]
    if intersections:
        lines = _edge_lines(terms)
        for k, (m1, q1) in enumerate(lines):
            for m2, q2 in lines[k + 1:]:
                if m1 != m2:
                    x = (q2 - q1) / (m1 - m2)
                    if lo <= x <= hi:
                        pts.append(x)
    return np.unique(np.asarray(pts, dtype=np.float64))


def term_mf(universe: np.ndarray, abc: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """skfuzzy membership array of a term: trimf, or trapmf for a shoulder inside the
    universe (a == b > lo is 1 down to lo; b == c < hi is 1 up to hi)."""
    import skfuzzy as fuzz

    a, b, c = (float(v) for v in abc)
    if a == b and a > lo:
        return fuzz.trapmf(universe, [lo, lo, b, c])
    if b == c and c < hi:
        return fuzz.trapmf(universe, [a, b, hi, hi])
    return fuzz.trimf(universe, [a, b, c])


def to_skfuzzy(rulebase: RuleBase, exact: bool = True, cache_rule_order: bool = True):
    """Build the skfuzzy ``ControlSystem`` of a rule base (see the module docstring).

    Returns a ``skfuzzy.control.ControlSystem`` (a caching subclass if cache_rule_order).
    A rule base without rules gives a system without rules.
    """
    from skfuzzy import control as ctrl

    antecedents = []
    for i, name in enumerate(INPUT_NAMES):
        terms = rulebase.input_terms[i]
        u = universe_points(terms, *INPUT_UNIVERSE, intersections=False)
        ant = ctrl.Antecedent(u, name)
        for t, label in enumerate(INPUT_TERMS):
            ant[label] = term_mf(u, terms[t], *INPUT_UNIVERSE)
        antecedents.append(ant)
    consequents, aux = [], []
    for o, name in enumerate(OUTPUT_NAMES):
        terms = rulebase.output_terms[o]
        u = universe_points(terms, *OUTPUT_UNIVERSE, intersections=True)
        con = ctrl.Consequent(u, name, defuzzify_method="centroid")
        mfs = [term_mf(u, terms[t], *OUTPUT_UNIVERSE) for t in range(len(OUTPUT_TERMS))]
        for t, label in enumerate(OUTPUT_TERMS):
            con[label] = mfs[t]
        pairs: dict[int, list[str]] = {}
        if exact:
            used = rulebase.used_output_terms(o)
            for t in used:
                pairs[t] = []
                for s in used:
                    both = np.fmin(mfs[s], mfs[t])
                    # terms that do not overlap cannot kink each other: skip, for speed
                    if s != t and both.max() > 0:
                        label = f"aux_{OUTPUT_TERMS[s]}_{OUTPUT_TERMS[t]}"
                        con[label] = both
                        pairs[t].append(label)
        consequents.append(con)
        aux.append(pairs)
    rules = []
    for k, rule in enumerate(rulebase.rules, start=1):
        antecedent = None
        for i, t in rule.conditions:
            term = antecedents[i][INPUT_TERMS[t]]
            antecedent = term if antecedent is None else antecedent & term
        consequent = [consequents[o][OUTPUT_TERMS[t]] for o, t in enumerate(rule.outputs)]
        for o, t in enumerate(rule.outputs):
            consequent += [consequents[o][label] for label in aux[o].get(t, [])]
        rules.append(ctrl.Rule(antecedent, consequent, label=f"rule{k}", and_func=np.fmin))
    cls = _cached_control_system_class() if cache_rule_order else ctrl.ControlSystem
    return cls(rules) if rules else cls()


class SkfuzzyController:
    """Single-robot controller computed by scikit-fuzzy (oracle and reference runs).

    readings (8,) of d0..d7 in [0, 1023] -> np.ndarray (2,) = (v0 LEFT, v1 RIGHT) in speed
    units. Where no rule fires, skfuzzy (lenient) produces no output; that wheel gets 0.
    """

    _RESET_EVERY = 500  # skfuzzy caches every distinct input; bound the memory

    def __init__(self, rulebase: RuleBase, exact: bool = True,
                 cache_rule_order: bool = True) -> None:
        from skfuzzy import control as ctrl

        self.rulebase = rulebase
        self.system = to_skfuzzy(rulebase, exact=exact, cache_rule_order=cache_rule_order)
        # never let skfuzzy flush mid-call; reset() ourselves between calls instead
        self.simulation = ctrl.ControlSystemSimulation(
            self.system, clip_to_bounds=True, cache=True, flush_after_run=2**62, lenient=True
        )
        self._inputs = [int(a.label[1:]) for a in self.system.antecedents]
        self._rules = {r.label: r for r in self.system.rules}
        self._calls = 0

    def evaluate(self, readings: object) -> tuple[np.ndarray, np.ndarray]:
        """(commands (2,), firing strengths (R,)) for readings (8,), via skfuzzy."""
        x = np.asarray(readings, dtype=np.float64)
        if x.shape != (8,):
            raise ValueError(f"readings must have shape (8,), got {x.shape}")
        n = self.rulebase.n_rules
        if n == 0:
            return np.zeros(N_OUTPUTS), np.zeros(0)
        sim = self.simulation
        self._calls += 1
        if self._calls % self._RESET_EVERY == 0:
            sim.reset()
        for i in self._inputs:
            sim.input[INPUT_NAMES[i]] = float(x[i])
        with warnings.catch_warnings():
            # skfuzzy 0.5 calls np.maximum(a, b, out) positionally, deprecated in numpy 2.4
            warnings.filterwarnings("ignore", "Passing more than 2 positional",
                                    DeprecationWarning)
            sim.compute()
        out = np.array([float(sim.output.get(name, 0.0)) for name in OUTPUT_NAMES])
        w = np.array([
            float(self._rules[f"rule{k}"].aggregate_firing[sim]) for k in range(1, n + 1)
        ])
        return out, w

    def __call__(self, readings: object) -> np.ndarray:
        """Wheel commands (2,) for readings (8,)."""
        return self.evaluate(readings)[0]

    def close(self) -> None:
        """Drop the state skfuzzy keeps for this system in class-level dictionaries.

        skfuzzy stores per-object state in ``StatefulProperty.data``, a dict on the
        class keyed by the object, so no Term, Rule or variable is ever freed (skfuzzy
        issue #245). This removes this system's entries; the controller is unusable
        afterwards.
        """
        from skfuzzy.control.antecedent_consequent import Antecedent, Consequent
        from skfuzzy.control.rule import Rule as SkRule
        from skfuzzy.control.term import Term, WeightedTerm

        owners: list[object] = []
        for var in [*self.system.antecedents, *self.system.consequents]:
            owners += [var, *var.terms.values()]
        for rule in self._rules.values():
            owners += [rule, *rule.consequent]
        for cls in (Term, WeightedTerm, SkRule, Antecedent, Consequent):
            for prop in vars(cls).values():
                data = getattr(prop, "data", None)
                if isinstance(data, dict):
                    for obj in owners:
                        data.pop(obj, None)
        self._rules = {}
        self.system = self.simulation = None  # type: ignore[assignment]

    def firing_strength(self, readings: object) -> np.ndarray:
        """Firing strengths (R,) that skfuzzy computed for readings (8,)."""
        return self.evaluate(readings)[1]
