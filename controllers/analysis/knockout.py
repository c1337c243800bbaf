"""Rule knock-out: which rules matter for reaching the goal?

The controller runs with all rules and with each rule removed in turn, over S noise seeds.
All (R + 1) x S robots run in one batch (``simulate_population`` + ``FuzzyPopulation``),
and robot i of every variant uses the same seed, so variants meet the same noise (common
random numbers) and differences come from the missing rule. Each variant is scored with
the paper's eq. (18) (``controllers.fitness``), counting its own rules and fuzzy sets, so a
knocked-out rule also saves its 100 + 10 x conditions fitness penalty.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np

from khepsim import simulate_population

from ..engine import FuzzyPopulation
from ..fitness import FitnessWeights, score_episode
from ..rulebase import RuleBase


def drop_rule(rulebase: RuleBase, rule: int) -> RuleBase:
    """The rule base without rule `rule` (1-based, as printed); the others keep their
    order (and are renumbered by position)."""
    if not 1 <= rule <= rulebase.n_rules:
        raise ValueError(f"rule {rule} does not exist (the rule base has "
                         f"{rulebase.n_rules} rules)")
    return replace(rulebase, rules=rulebase.rules[: rule - 1] + rulebase.rules[rule:])


@dataclass(frozen=True)
class KnockoutRow:
    """One variant over S seeds: mean and standard deviation (ddof 0) of each measure.

    knocked_out: the removed rule (1-based), None for the full controller. goal_share:
    share of seeds that reached the goal; goal_step_mean over those (None if none did).
    """

    knocked_out: int | None
    rule_text: str
    seeds: int
    checkpoints_mean: float
    checkpoints_std: float
    goal_share: float
    goal_step_mean: float | None
    collisions_mean: float
    collisions_std: float
    distance_mean: float
    distance_std: float
    fitness_mean: float
    fitness_std: float

    @property
    def variant(self) -> str:
        return "all rules" if self.knocked_out is None else f"without rule {self.knocked_out}"


def knockout(world, rulebase: RuleBase, seeds: Sequence[int] = tuple(range(10)),
             steps: int = 2000, noise: bool = True, weights: FitnessWeights | None = None,
             robot=None, no_rule: str = "zero") -> list[KnockoutRow]:
    """Run the full controller and every single-rule knock-out over `seeds`.

    no_rule: what a wheel gets where no rule fires (see `FuzzyController`).

    Returns R + 1 rows: the full controller first, then rule 1 removed, rule 2, ...
    steps: control steps (100 ms) per run; the run of a robot ends at the goal.
    """
    weights = weights or FitnessWeights()
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("knock-out needs at least one seed")
    variants: list[tuple[int | None, RuleBase]] = [(None, rulebase)]
    variants += [(k, drop_rule(rulebase, k)) for k in range(1, rulebase.n_rules + 1)]
    pop = FuzzyPopulation([rb for _, rb in variants for _ in seeds], no_rule=no_rule)
    kwargs = {"robot": robot} if robot is not None else {}
    traces = simulate_population(world, pop, seeds * len(variants), steps, noise,
                                 record=False, **kwargs)
    rows = []
    for v, (k, rb) in enumerate(variants):
        runs = traces[v * len(seeds):(v + 1) * len(seeds)]
        ev = [score_episode(weights, t, rb) for t in runs]
        goal_steps = [e.goal_step for e in ev if e.goal_step is not None]

        def ms(values):
            a = np.asarray(values, dtype=float)
            return float(a.mean()), float(a.std())

        cp, col, dist, fit = (ms([getattr(e, f) for e in ev])
                              for f in ("checkpoints", "collisions", "distance_cm", "fitness"))
        rows.append(KnockoutRow(
            k, "" if k is None else str(rulebase.rules[k - 1]), len(seeds), *cp,
            len(goal_steps) / len(seeds),
            float(np.mean(goal_steps)) if goal_steps else None, *col, *dist, *fit))
    return rows


def knockout_markdown(rows: Sequence[KnockoutRow]) -> str:
    """A Markdown table of the rows, with the fitness change against the full controller."""
    base = rows[0].fitness_mean if rows else 0.0
    out = ["| variant | checkpoints | goal reached | goal step | collisions | distance (cm) "
           "| fitness (eq. 18) | change |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        goal_step = "-" if r.goal_step_mean is None else f"{r.goal_step_mean:.0f}"
        change = "" if r.knocked_out is None else f"{r.fitness_mean - base:+.0f}"
        out.append(
            f"| {r.variant} | {r.checkpoints_mean:.1f} ± {r.checkpoints_std:.1f} "
            f"| {100 * r.goal_share:.0f}% | {goal_step} "
            f"| {r.collisions_mean:.1f} ± {r.collisions_std:.1f} "
            f"| {r.distance_mean:.0f} ± {r.distance_std:.0f} "
            f"| {r.fitness_mean:.0f} ± {r.fitness_std:.0f} | {change} |")
    return "\n".join(out) + "\n"


def knockout_dicts(rows: Sequence[KnockoutRow]) -> list[dict]:
    """The rows as plain dicts (JSON-ready), with the variant name."""
    return [{"variant": r.variant, **asdict(r)} for r in rows]
