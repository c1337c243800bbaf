"""The paper's fitness, eq. (18), and one evaluated individual.

f = alpha * collisions + beta * distance + gamma * rules + delta * fuzzy_sets
    + epsilon * checkpoints,
with the paper's alpha = -3, beta = 1, gamma = -100, delta = -10, epsilon = 500
(docs/model.md, "Fitness"). The weights of the three episode terms (alpha, beta,
epsilon) are defined once, in `khepsim.reward` (the simulator measures those terms and
its Gymnasium environment rewards with them); gamma and delta, which weigh properties of
a fuzzy rule base, are defined here.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

from khepsim.reward import PAPER_REWARD_WEIGHTS, RewardWeights

if TYPE_CHECKING:
    from .rulebase import RuleBase

#: The paper's weights of the two rule-base terms of eq. (18) (gamma, delta).
PAPER_RULES_WEIGHT = -100.0
PAPER_FUZZY_SETS_WEIGHT = -10.0


@dataclass(frozen=True)
class FitnessWeights:
    """The five weights of eq. (18); the defaults are the paper's.

    ``fuzzy_sets`` counts antecedent conditions summed over the active rules
    (the default, docs/model.md "Fitness"); ``distinct_sets=True`` counts distinct
    (input, term) pairs. Distance is the path length of the robot's centre in
    centimetres. The defaults of ``collisions``, ``distance`` and ``checkpoints`` are
    `khepsim.reward.RewardWeights`' (one definition for the fitness and the reward).
    """

    collisions: float = PAPER_REWARD_WEIGHTS.collisions
    distance: float = PAPER_REWARD_WEIGHTS.distance
    rules: float = PAPER_RULES_WEIGHT
    fuzzy_sets: float = PAPER_FUZZY_SETS_WEIGHT
    checkpoints: float = PAPER_REWARD_WEIGHTS.checkpoints
    distinct_sets: bool = False

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if name == "distinct_sets":
                if not isinstance(value, bool):
                    raise ValueError(f"fitness setting distinct_sets must be true or false, "
                                     f"got {value!r}")
            elif (isinstance(value, bool) or not isinstance(value, (int, float))
                  or not math.isfinite(value)):
                raise ValueError(f"fitness weight {name}: expected a finite number, "
                                 f"got {value!r}")


    def reward_weights(self) -> RewardWeights:
        """The weights of the three episode terms, as the Gymnasium environment takes them."""
        return RewardWeights(self.collisions, self.distance, self.checkpoints)


@dataclass(frozen=True)
class Evaluation:
    """One individual's episode reduced to the fitness and its five terms."""

    fitness: float
    collisions: int
    distance_cm: float
    rules: int
    fuzzy_sets: int
    checkpoints: int
    goal_step: int | None

    @property
    def reached_goal(self) -> bool:
        return self.goal_step is not None


def score(weights: FitnessWeights, collisions: int, distance_cm: float, rules: int,
          fuzzy_sets: int, checkpoints: int, goal_step: int | None) -> Evaluation:
    """Combine the five terms with ``weights`` into an Evaluation."""
    f = (weights.collisions * collisions + weights.distance * distance_cm
         + weights.rules * rules + weights.fuzzy_sets * fuzzy_sets
         + weights.checkpoints * checkpoints)
    return Evaluation(float(f), int(collisions), float(distance_cm), int(rules),
                      int(fuzzy_sets), int(checkpoints), goal_step)


def score_episode(weights: FitnessWeights, trace, rulebase: RuleBase | None) -> Evaluation:
    """Score one episode (a `khepsim.Trace`) of ``rulebase``'s controller by eq. (18).

    A controller that is not a rule base (``rulebase=None``: Braitenberg, your own
    Python controller) has no rules and no fuzzy sets, so those terms are 0.
    """
    rules = rulebase.n_rules if rulebase is not None else 0
    sets = rulebase.count_fuzzy_sets(weights.distinct_sets) if rulebase is not None else 0
    return score(weights, trace.collision_steps, trace.distance_cm, rules, sets,
                 trace.checkpoints, trace.goal_step)
