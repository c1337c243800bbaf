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
        wall_defs = _wall_fixture_defs(world)
        for x, y, h in poses:
            b2 = Box2D.b2World(gravity=(0, 0), doSleep=False)
            walls = b2.CreateStaticBody()
            for fd in wall_defs:  # Box2D copies the shape into each world
                walls.CreateFixture(fd)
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

    def step(self, wheel_mm_s: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Drive every robot with wheel speeds (N, 2) (left, right; mm/s) for dt_s seconds.

        Returns touched (N,) bool, whether each body touched a wall during the step,
        and the poses (N, 3) after it: x mm, y mm, heading deg in (-180, 180].
        """
        h = dt_s / self.substeps
        v = wheel_mm_s.sum(axis=1) / (2.0 * MM_PER_UNIT)  # units/s
        omega = (wheel_mm_s[:, 1] - wheel_mm_s[:, 0]) / self.robot.wheel_base_mm  # rad/s
        # Aim along the chord of the arc and shorten to its length: free motion then
        # ends each substep exactly where the differential drive would.
        half_turn = 0.5 * omega * h
        chord_speed = v * np.sinc(half_turn / np.pi)
        touched = np.zeros(self.n, dtype=bool)
        pose = np.empty((self.n, 3))
        items = zip(self._worlds, self._bodies, self._touch,
                    chord_speed.tolist(), omega.tolist(), half_turn.tolist(), strict=True)
        for i, (b2, body, touch, vi, wi, hi) in enumerate(items):
            touched_now = touch.count > 0
            touch.touched = False
            for _ in range(self.substeps):
                a = body.angle + hi
                body.linearVelocity = (vi * math.cos(a), vi * math.sin(a))
                body.angularVelocity = wi
                b2.Step(h, 8, 3)
                touched_now |= touch.count > 0
            touched[i] = touched_now or touch.touched
            p = body.position
            pose[i] = p.x, p.y, body.angle
        pose[:, :2] *= MM_PER_UNIT
        # Box2D's angle grows without bound as the robot spins.
        pose[:, 2] = -((180.0 - np.degrees(pose[:, 2])) % 360.0 - 180.0)
        return touched, pose


def _wall_fixture_defs(world: World) -> list[Box2D.b2FixtureDef]:
    """One fixture definition per wall segment, in Box2D units, walls' collision bits."""
    defs = []
    for (x0, y0), (x1, y1) in world.walls / MM_PER_UNIT:
        fd = Box2D.b2FixtureDef(shape=Box2D.b2EdgeShape(vertices=[(x0, y0), (x1, y1)]))
        fd.filter.categoryBits, fd.filter.maskBits = _WALL_BITS, _ROBOT_BITS
        defs.append(fd)
    return defs


class Box2DRayCaster:
    """The reference IR geometry: Box2D's own ray cast, one ray at a time.

    Same interface as `khepsim.sensors.RayCaster`, for tests and for the naive
    baseline of the speed benchmark. Box2D computes in float32, so the distances agree
    with RayCaster's float64 ones to about 1e-2 mm at worst (rays grazing a wall).
    """

    def __init__(self, world: World, robot: Khepera) -> None:
        self._origins, self._angles = robot.ray_geometry()
        self.n_rays = len(self._angles)
        self.range_mm = robot.sensor_model.range_mm
        self._b2 = Box2D.b2World(gravity=(0, 0), doSleep=False)
        walls = self._b2.CreateStaticBody()
        for fd in _wall_fixture_defs(world):
            walls.CreateFixture(fd)
        self._cb = _ClosestWall()

    def ray_distances(self, poses: np.ndarray) -> np.ndarray:
        """Poses (N, 3) as (x mm, y mm, heading deg) -> distances (N, M) mm, capped at range."""
        rng, cb = self.range_mm, self._cb
        out = np.empty((len(poses), self.n_rays))
        for n, (x, y, h) in enumerate(np.asarray(poses, dtype=float)):
            th = math.radians(h)
            c, s = math.cos(th), math.sin(th)
            for m, ((ox, oy), a) in enumerate(zip(self._origins, self._angles, strict=True)):
                px, py = x + c * ox - s * oy, y + s * ox + c * oy
                qx, qy = px + rng * math.cos(th + a), py + rng * math.sin(th + a)
                cb.fraction = 1.0
                self._b2.RayCast(cb, (px / MM_PER_UNIT, py / MM_PER_UNIT),
                                 (qx / MM_PER_UNIT, qy / MM_PER_UNIT))
                out[n, m] = cb.fraction * rng
        return out
