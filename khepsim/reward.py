"""The episode terms of the paper's fitness, eq. (18), and their weights.

Three of eq. (18)'s five terms are measured by the simulator in every episode (the totals
of a `khepsim.Trace`): collision steps, path length of the centre in centimetres, and
checkpoints crossed in order, the goal included. The other two (rules and fuzzy sets) are
properties of a fuzzy controller and belong to `controllers.fitness`, since khepsim knows
nothing of fuzzy logic.

The paper's weights of the episode terms are defined here, once, as `RewardWeights`'
defaults: `controllers.fitness.FitnessWeights` takes them as its own defaults, and the
Gymnasium environment (`khepsim.env`) rewards with them (docs/model.md, "Fitness").
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the episode terms of eq. (18); the defaults are the paper's.

    collisions: per control step in which the body touches a wall (alpha = -3).
    distance: per centimetre of path of the robot's centre (beta = 1).
    checkpoints: per gate crossed in order, the goal included (epsilon = 500).
    """

    collisions: float = -3.0
    distance: float = 1.0
    checkpoints: float = 500.0

    def __post_init__(self) -> None:
        # a NaN weight makes every reward NaN, silently; a complex one is no weight
        for name in ("collisions", "distance", "checkpoints"):
            value = getattr(self, name)
            try:
                finite = not isinstance(value, complex) and math.isfinite(value)
            except TypeError:
                finite = False
            if not finite:
                raise ValueError(f"reward_weights.{name}: expected a finite number, got "
                                 f"{value!r:.40}")

    def total(self, collisions: float, distance_cm: float, checkpoints: float) -> float:
        """The weighted sum of the three terms."""
        return (self.collisions * collisions + self.distance * distance_cm
                + self.checkpoints * checkpoints)


#: The paper's weights of the episode terms (eq. 18).
PAPER_REWARD_WEIGHTS = RewardWeights()
