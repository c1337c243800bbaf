"""The fuzzy controllers: one rule base for one robot (`FuzzyController`) or N rule bases
for N robots at once (`FuzzyPopulation`), with the ``no_rule`` setting; the exact
inference they run is `controllers.inference` (numpy) and `controllers.engine_kernel`
(compiled, bit-identical).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from khepsim import kernel
from khepsim.kernel import register_warm_up

from .inference import METHODS, Inference
from .rulebase import N_INPUTS, N_OUTPUTS, NO_RULE, Rule, RuleBase

__all__ = ["METHODS", "NO_RULE", "FuzzyController", "FuzzyPopulation"]


def _readings(readings: object, shape_hint: str) -> np.ndarray:
    x = np.asarray(readings, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != N_INPUTS:
        raise ValueError(f"readings must have shape {shape_hint}, got {x.shape}")
    return x


class _NoRule:
    """The ``no_rule`` setting, shared by the single and the population controller."""

    def _set_no_rule(self, no_rule: str, n: int) -> None:
        if no_rule not in NO_RULE:
            raise ValueError(f"no_rule: expected one of {NO_RULE}, got {no_rule!r}")
        self.no_rule = no_rule
        self._last = np.zeros((n, 2))

    def reset(self) -> None:
        """Forget the held commands; the simulator calls this when an episode starts."""
        self._last[:] = 0.0

    def _apply_no_rule(self, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Commands (n, 2) given firing strengths (n, R): held where no rule fired."""
        if self.no_rule == "hold":
            quiet = ~(w > 0).any(axis=1)
            v = np.where(quiet[:, None], self._last, v)
            self._last = v.copy()
        return v


class FuzzyController(_NoRule):
    """Single-robot controller: readings (8,) of d0..d7 in [0, 1023] -> (v0, v1).

    v0 is the LEFT wheel, v1 the RIGHT, in Khepera speed units [-10, 10]. Also accepts a
    batch (T, 8) -> (T, 2) of readings for the same rule base, taken as T consecutive
    steps. method: "auto" (closed form if both outputs have eq. (4) terms, else the
    general level-set method), "partition" or "general". no_rule: see `NO_RULE`; None
    (the default) takes the rule base's own ``rulebase.no_rule``.
    """

    def __init__(self, rulebase: RuleBase, method: str = "auto",
                 no_rule: str | None = None) -> None:
        self.rulebase = rulebase
        self._engine = Inference([rulebase], method)
        self._set_no_rule(rulebase.no_rule if no_rule is None else no_rule, 1)

    @property
    def method(self) -> str:
        """The centroid method in use: "partition" or "general"."""
        return self._engine.method

    @property
    def n_rules(self) -> int:
        """Number of rules R."""
        return self.rulebase.n_rules

    def evaluate(self, readings: object) -> tuple[np.ndarray, np.ndarray]:
        """Commands and firing strengths in one pass.

        readings (8,) -> ((2,), (R,)); readings (T, 8) -> ((T, 2), (T, R)).
        """
        x = np.asarray(readings, dtype=np.float64)
        single = x.ndim == 1
        x = _readings(x[None, :] if single else x, "(8,) or (T, 8)")
        e = self._engine
        w = e.firing(x, broadcast=True)
        v = e.defuzz(e.cuts(w))
        w = w[: self.n_rules].T
        return (v[0], w[0]) if single else (v, w)

    def __call__(self, readings: object) -> np.ndarray:
        """Wheel commands: (8,) -> (2,) or (T, 8) -> (T, 2), speed units."""
        v, w = self.evaluate(readings)
        if v.ndim == 1:
            return self._apply_no_rule(v[None], w[None])[0]
        return np.concatenate([self._apply_no_rule(v[t:t + 1], w[t:t + 1])
                               for t in range(len(v))]) if self.no_rule == "hold" else v

    def firing_strength(self, readings: object) -> np.ndarray:
        """Firing strength of each rule in [0, 1]: (8,) -> (R,) or (T, 8) -> (T, R)."""
        return self.evaluate(readings)[1]

    def step_labels(self, trace: object) -> list[str]:
        """Per-step state of a run ("rules 2+7 / turn right"), shown by animations."""
        from .analysis.state_model import trace_labels

        return trace_labels(self, trace)


class FuzzyPopulation(_NoRule):
    """N rule bases at once: readings (N, 8) -> commands (N, 2), row n for rule base n.

    Commands are (v0 LEFT, v1 RIGHT) in speed units [-10, 10]; readings in [0, 1023].
    no_rule: see `NO_RULE` (held commands are kept per row); None (the default) takes the
    rule bases' own setting, which must then be one for all of them.
    """

    def __init__(self, rulebases: Sequence[RuleBase], method: str = "auto",
                 no_rule: str | None = None) -> None:
        self.rulebases = tuple(rulebases)
        self._engine = Inference(self.rulebases, method)
        if no_rule is None:
            own = sorted({rb.no_rule for rb in self.rulebases}) or ["zero"]
            if len(own) > 1:
                raise ValueError(f"no_rule: the rule bases say {' and '.join(own)}; expected "
                                 f"one setting for the population (pass no_rule=)")
            no_rule = own[0]
        self._set_no_rule(no_rule, len(self.rulebases))

    @classmethod
    def from_genomes(cls, bits: object, method: str = "auto") -> FuzzyPopulation:
        """Population decoded from genomes, bits of shape (N, 350) with 0/1 values."""
        from .genome import decode_genome

        arr = np.asarray(bits)
        if arr.ndim != 2:
            raise ValueError(f"genomes must have shape (N, 350), got {arr.shape}")
        return cls([decode_genome(g) for g in arr], method)

    def __len__(self) -> int:
        return self._engine.n

    @property
    def method(self) -> str:
        """The centroid method in use: "partition" or "general"."""
        return self._engine.method

    @property
    def n_rules(self) -> np.ndarray:
        """Rules per rule base, int array (N,)."""
        return self._engine.n_rules.copy()

    def evaluate(self, readings: object) -> tuple[np.ndarray, np.ndarray]:
        """(commands (N, 2), firing strengths (N, R_max)) for readings (N, 8).

        Firing strengths of rules a rule base does not have are 0.
        """
        e = self._engine
        x = np.asarray(readings, dtype=np.float64)
        if x.shape != (e.n, N_INPUTS):  # the message formatted only when it is raised
            raise ValueError(f"readings must have shape ({e.n}, 8), got {x.shape}")
        if e.method == "partition" and kernel.enabled():
            return e.infer_compiled(x)
        w = e.firing(x, broadcast=False)
        return e.defuzz(e.cuts(w)), w[: e.r_max].T

    def __call__(self, readings: object) -> np.ndarray:
        """Wheel commands (N, 2) for readings (N, 8)."""
        return self._apply_no_rule(*self.evaluate(readings))

    def firing_strength(self, readings: object) -> np.ndarray:
        """Firing strengths (N, R_max) for readings (N, 8); 0 for missing rules."""
        return self.evaluate(readings)[1]


def _one_inference() -> None:
    """One population step of a one-rule base through the compiled path, so that
    `khepsim.kernel.warm_up` compiles `engine_kernel.infer_partition` with the argument
    types real calls use (before worker processes fork, each of which would compile it
    again)."""
    rb = RuleBase.from_breakpoints([(341.0, 682.0)] * N_INPUTS, [(-4.0, 4.0)] * N_OUTPUTS,
                                   [Rule(((4, 0),), (3, 2))])  # IF d4 is VF THEN FH, F
    FuzzyPopulation([rb, rb]).evaluate(np.zeros((2, N_INPUTS)))


register_warm_up(_one_inference, "controllers.engine_kernel")
