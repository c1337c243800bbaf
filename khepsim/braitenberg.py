"""A Braitenberg vehicle: the obstacle avoider that ships with the Khepera.

Each wheel's command is a weighted sum of how *free* each sensor is,
``1 - reading / half_range``: free sensors push forward, a sensor that sees a wall
pulls its own side's wheel forward and the other side's back, turning away.
The coefficients are K-Team's Khepera demo weights (as in the Webots Khepera example).
"""

from __future__ import annotations

import numpy as np

#: (8, 2): sensor j's weight on the left (v0) and right (v1) wheel.
KHEPERA_DEMO_WEIGHTS = np.array([
    [-2.0, 4.0], [-3.0, 5.0], [-7.0, 7.0], [7.0, -6.0],
    [5.0, -4.0], [4.0, -2.0], [-0.5, -0.5], [-0.5, -0.5],
])


class Braitenberg:
    """Obstacle avoidance by a fixed linear map from readings to wheel commands.

    Args:
        weights: (8, 2) sensor-to-wheel weights.
        half_range: the reading at which a sensor's contribution changes sign.
        gain: scales the commands (the demo weights give 3 = 24 mm/s in open space).
    """

    batched = True  # takes readings (N, 8) as well as (8,)

    def __init__(self, weights: np.ndarray = KHEPERA_DEMO_WEIGHTS,
                 half_range: float = 512.0, gain: float = 1.0) -> None:
        self.weights = np.asarray(weights, dtype=float).reshape(8, 2)
        self.half_range = half_range
        self.gain = gain

    def __call__(self, readings: np.ndarray) -> np.ndarray:
        """Readings (8,) or (N, 8) in 0..1023 -> commands (2,) or (N, 2) in [-10, 10]."""
        free = 1.0 - np.asarray(readings, dtype=float) / self.half_range
        return np.clip(self.gain * free @ self.weights, -10.0, 10.0)
