"""The Khepera I robot: body, wheels, IR sensors and their noise, as settings.

Frames: the robot frame has x forward and y to the left (mm); headings are degrees,
counter-clockwise positive. Placement and numbering follow the K-Team manual
(docs/model.md, "Body and sensor placement"): 0-5 left to right across the front,
6 back-right, 7 back-left.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: One Khepera speed unit is one encoder pulse per 10 ms = 8 mm/s.
MM_S_PER_SPEED_UNIT = 8.0
#: Motor commands live in U_v = [-10, +10].
MAX_COMMAND = 10.0
#: Reflected-light readings live in U_d = [0, 1023].
MAX_READING = 1023.0
#: The Khepera I's body radius (diameter 55 mm): the one definition of the default, which
#: `Khepera`, the world checks (start clearance) and the world drawings use.
KHEPERA_RADIUS_MM = 27.5

#: (x mm, y mm, direction deg) of sensors 0..7 in the robot frame.
KHEPERA_SENSORS = (
    (9.5, 23.0, 90.0),
    (18.0, 17.5, 45.0),
    (24.5, 5.5, 0.0),
    (24.5, -5.5, 0.0),
    (18.0, -17.5, -45.0),
    (9.5, -23.0, -90.0),
    (-23.0, -9.5, 180.0),
    (-23.0, 9.5, 180.0),
)


@dataclass(frozen=True)
class SensorModel:
    """How one IR sensor turns distances into a reading in [0, 1023].

    Each sensor casts ``len(ray_angles_deg)`` rays; ray k sees the nearest wall at
    distance d_k (mm, capped at ``range_mm``) and responds ``response(d_k)``. The
    reading is the weighted mean of the ray responses. The response is a logistic
    curve rescaled so that response(0) = 1023 and response(range_mm) = 0: flat near
    1023 within about 10 mm, falling smoothly to 0 at 50 mm (real Khepera I range).

    Noise (on by default in simulation, seeded): the reading is multiplied by
    (1 + relative_sd * N(0, 1)) and ``absolute_sd * N(0, 1)`` is added, then it is
    clipped to [0, 1023] and, if ``integer``, rounded as on the robot.
    """

    range_mm: float = 50.0
    half_mm: float = 25.0
    width_mm: float = 5.0
    ray_angles_deg: tuple[float, ...] = (-15.0, 0.0, 15.0)
    ray_weights: tuple[float, ...] = (0.5, 1.0, 0.5)
    relative_sd: float = 0.05
    absolute_sd: float = 10.0
    integer: bool = True

    def __post_init__(self) -> None:
        if len(self.ray_angles_deg) != len(self.ray_weights):
            raise ValueError("ray_angles_deg and ray_weights must have the same length")
        if not 0 < self.half_mm < self.range_mm or self.width_mm <= 0:
            raise ValueError("need 0 < half_mm < range_mm and width_mm > 0")

    def response(self, distance_mm: np.ndarray | float) -> np.ndarray:
        """Noise-free response to a wall at ``distance_mm`` along a ray (any shape)."""
        d = np.clip(np.asarray(distance_mm, dtype=float), 0.0, self.range_mm)
        lo, hi = self._logistic(self.range_mm), self._logistic(0.0)
        return MAX_READING * (self._logistic(d) - lo) / (hi - lo)

    def combine(self, ray_distance_mm: np.ndarray) -> np.ndarray:
        """Readings from ray distances of shape (..., 8, rays) -> (..., 8), noise-free."""
        w = np.asarray(self.ray_weights, dtype=float)
        return self.response(ray_distance_mm) @ (w / w.sum())

    def _logistic(self, d: np.ndarray | float) -> np.ndarray:
        return 1.0 / (1.0 + np.exp((np.asarray(d) - self.half_mm) / self.width_mm))


@dataclass(frozen=True)
class Khepera:
    """A Khepera I: round body, differential drive in speed mode, eight IR sensors.

    ``motor_relative_sd``: with noise on, each wheel's speed is multiplied by
    (1 + motor_relative_sd * N(0, 1)) every control step.
    """

    radius_mm: float = KHEPERA_RADIUS_MM
    wheel_base_mm: float = 53.0
    sensors: tuple[tuple[float, float, float], ...] = KHEPERA_SENSORS
    sensor_model: SensorModel = field(default_factory=SensorModel)
    motor_relative_sd: float = 0.05

    def ray_geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """Ray origins (8*K, 2) mm and directions (8*K,) rad in the robot frame.

        Rays are ordered sensor-major: rays 0..K-1 belong to sensor 0, and so on.
        """
        angles = np.radians(self.sensor_model.ray_angles_deg)
        s = np.asarray(self.sensors, dtype=float)
        origins = np.repeat(s[:, :2], len(angles), axis=0)
        directions = (np.radians(s[:, 2])[:, None] + angles[None, :]).ravel()
        return origins, directions

    def wheel_speeds_mm_s(self, commands: np.ndarray) -> np.ndarray:
        """Commands (N, 2) in speed units -> wheel speeds (N, 2) in mm/s, clipped to +-10."""
        return np.clip(commands, -MAX_COMMAND, MAX_COMMAND) * MM_S_PER_SPEED_UNIT
