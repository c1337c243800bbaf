"""Box2D physics for N Khepera robots sharing one maze.

Robots collide with walls and never with each other. Each robot has a Box2D world of
its own holding the same static walls: a population starts from one pose, and in a
shared world Box2D's broadphase would pair every overlapping robot with every other
before the collision filter rejects the pair (measured: 0.79 ms per step for 200
robots in one world, 0.31 ms in 200 worlds). Separate worlds also make a robot's
motion exactly what it would be alone, bit for bit. Box2D's tolerances assume objects
of 0.1-10 units, so the arena works in centimetres internally (1 unit = 10 mm);
everything public is in millimetres.
"""

from __future__ import annotations

import math

import Box2D
import numpy as np

from .robot import Khepera
from .world import World

MM_PER_UNIT = 10.0
_WALL_BITS = 0x0001
_ROBOT_BITS = 0x0002


class _TouchCounter(Box2D.b2ContactListener):
    """Counts one robot's wall contacts; remembers any contact begun during a control step."""

    def __init__(self) -> None:
        super().__init__()
        self.count = 0
        self.touched = False

    def BeginContact(self, contact: Box2D.b2Contact) -> None:  # noqa: N802 (Box2D API)
        self.count += 1
        self.touched = True

    def EndContact(self, contact: Box2D.b2Contact) -> None:  # noqa: N802 (Box2D API)
        self.count -= 1


class _ClosestWall(Box2D.b2RayCastCallback):
    def __init__(self) -> None:
        super().__init__()
        self.fraction = 1.0

    def ReportFixture(self, fixture, point, normal, fraction):  # noqa: N802 (Box2D API)
        if fixture.filterData.categoryBits != _WALL_BITS:
            return -1.0  # robots are transparent to IR here: ignore and go on
        self.fraction = fraction
        return fraction


class Arena:
    """Box2D worlds for N robot bodies in speed mode, each among the maze's walls.

    An Arena serves one episode: Box2D keeps contacts, warm-starting impulses and
    broadphase ids across a teleport, so a reused world would make an episode depend
    on the one before it. Building 200 worlds of the training maze takes about 0.2 s.

    Args:
        world: the maze.
        poses: (N, 3) start poses (x mm, y mm, heading deg), one per robot.
        robot: body dimensions.
        substeps: physics steps per control step (the motors re-impose the wheel
            speeds at each one). Free motion is integrated exactly along the arc,
            so one is enough; more refine sliding along walls.
    """

    def __init__(self, world: World, poses: np.ndarray, robot: Khepera,
                 substeps: int = 1) -> None:
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        n_robots = len(poses)
        if n_robots < 1:
            raise ValueError("need at least one robot pose")
        if substeps < 1:
            raise ValueError("substeps must be at least 1")
        self.n = n_robots
        self.robot = robot
        self.substeps = substeps
        self._worlds, self._bodies, self._touch = [], [], []
        for x, y, h in poses:
            b2 = Box2D.b2World(gravity=(0, 0), doSleep=False)
            walls = b2.CreateStaticBody()
            for (x0, y0), (x1, y1) in world.walls / MM_PER_UNIT:
                walls.CreateEdgeFixture(vertices=[(x0, y0), (x1, y1)],
                                        categoryBits=_WALL_BITS, maskBits=_ROBOT_BITS)
            body = b2.CreateDynamicBody(position=(x / MM_PER_UNIT, y / MM_PER_UNIT),
                                        angle=math.radians(h), allowSleep=False)
            body.CreateCircleFixture(
                radius=robot.radius_mm / MM_PER_UNIT, density=1.0, friction=0.0,
                restitution=0.0, categoryBits=_ROBOT_BITS, maskBits=_WALL_BITS,
            )
            touch = _TouchCounter()
            b2.contactListener = touch
            self._worlds.append(b2)
            self._bodies.append(body)
            self._touch.append(touch)

    def poses(self) -> np.ndarray:
        """Current poses (N, 3): x mm, y mm, heading deg in (-180, 180]."""
        out = np.empty((self.n, 3))
        for i, body in enumerate(self._bodies):
            p = body.position
            out[i] = p.x, p.y, body.angle
        out[:, :2] *= MM_PER_UNIT
        # Box2D's angle grows without bound as the robot spins.
        out[:, 2] = -((180.0 - np.degrees(out[:, 2])) % 360.0 - 180.0)
        return out

    def step(self, wheel_mm_s: np.ndarray, dt_s: float) -> np.ndarray:
        """Drive every robot with wheel speeds (N, 2) (left, right; mm/s) for dt_s seconds.

        Returns (N,) bool: whether each body touched a wall during the step.
        """
        h = dt_s / self.substeps
        v = wheel_mm_s.sum(axis=1) / (2.0 * MM_PER_UNIT)  # units/s
        omega = (wheel_mm_s[:, 1] - wheel_mm_s[:, 0]) / self.robot.wheel_base_mm  # rad/s
        # Aim along the chord of the arc and shorten to its length: free motion then
        # ends each substep exactly where the differential drive would.
        half_turn = 0.5 * omega * h
        chord_speed = v * np.sinc(half_turn / np.pi)
        touched = np.zeros(self.n, dtype=bool)
        items = zip(self._worlds, self._bodies, self._touch,
                    chord_speed.tolist(), omega.tolist(), half_turn.tolist(), strict=True)
        for i, (b2, body, touch, vi, wi, hi) in enumerate(items):
            touch.touched = touch.count > 0
            for _ in range(self.substeps):
                a = body.angle + hi
                body.linearVelocity = (vi * math.cos(a), vi * math.sin(a))
                body.angularVelocity = wi
                b2.Step(h, 8, 3)
                touch.touched |= touch.count > 0
            touched[i] = touch.touched
        return touched

    def ray_distances_box2d(self, poses: np.ndarray) -> np.ndarray:
        """Reference IR geometry with Box2D's ray cast: poses (N, 3) -> distances (N, M) mm.

        Box2D computes in float32, so these agree with `RayCaster` to about 1e-3 mm.
        """
        origins, angles = self.robot.ray_geometry()
        rng = self.robot.sensor_model.range_mm
        out = np.empty((len(poses), len(angles)))
        cb = _ClosestWall()
        b2 = self._worlds[0]
        for n, (x, y, h) in enumerate(np.asarray(poses, dtype=float)):
            th = math.radians(h)
            c, s = math.cos(th), math.sin(th)
            for m, ((ox, oy), a) in enumerate(zip(origins, angles, strict=True)):
                px, py = x + c * ox - s * oy, y + s * ox + c * oy
                qx, qy = px + rng * math.cos(th + a), py + rng * math.sin(th + a)
                cb.fraction = 1.0
                b2.RayCast(cb, (px / MM_PER_UNIT, py / MM_PER_UNIT),
                           (qx / MM_PER_UNIT, qy / MM_PER_UNIT))
                out[n, m] = cb.fraction * rng
        return out
