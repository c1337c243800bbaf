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
from Box2D import _Box2D as _B2  # the SWIG functions behind Box2D's classes

from . import kernel
from .robot import Khepera
from .world import World

MM_PER_UNIT = 10.0
_FREE_MARGIN_MM = 1.0  # Box2D touches within 0.1 mm (edge skin); keep well clear
_EMPTY = np.zeros(0)  # the kernel's "no clearance": every robot is boxed


class _ClosestWall(Box2D.b2RayCastCallback):
    def __init__(self) -> None:
        super().__init__()
        self.fraction = 1.0

    def ReportFixture(self, fixture, point, normal, fraction):  # noqa: N802 (Box2D API)
        self.fraction = fraction  # the world holds only walls
        return fraction


class Arena:
    """Box2D worlds for N robot bodies in speed mode, each among the maze's walls.

    A robot far from every wall (``free``) cannot touch one within the step: its
    differential drive is integrated exactly along the arc in numpy and Box2D is not
    called. Only robots near a wall are stepped by Box2D, after their body is moved
    to where the free motion left it. Random genomes spend about 70 % of their steps
    in free space, good controllers nearly all.

    An Arena serves one episode: Box2D keeps contacts, warm-starting impulses and
    broadphase ids across a teleport, so a reused world would make an episode depend
    on the one before it. A robot's world is built when Box2D first steps it (lazily:
    measured bit-identical to building all at the start, on every shipped world).

    Args:
        world: the maze.
        poses: (N, 3) start poses (x mm, y mm, heading deg), one per robot.
        robot: body dimensions.
        substeps: Box2D steps per control step (the motors re-impose the wheel
            speeds at each one); more refine sliding along walls.
    """

    def __init__(self, world: World, poses: np.ndarray, robot: Khepera,
                 substeps: int = 1) -> None:
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        if len(poses) < 1:
            raise ValueError("need at least one robot pose")
        if substeps < 1:
            raise ValueError("substeps must be at least 1")
        self.n = len(poses)
        self.robot = robot
        self.substeps = substeps
        # A robot's Box2D world is built the first time Box2D steps it, around its body
        # where it then is: a robot that stays in free space never needs one, and
        # building one costs about 1.5 us per wall (0.5 s for 200 robots in a maze of
        # 584 walls, as much as 200,000 robot-steps).
        self._wall_defs = _wall_fixture_defs(world)
        self._worlds: list = [None] * self.n
        self._bodies: list = [None] * self.n
        self._stale = np.ones(self.n, dtype=bool)  # body not where the robot is (or none)
        self._angle = [0.0] * self.n  # each body's angle (rad) after its last Box2D step
        self._position: list = [None] * self.n  # each body's position (b2Vec2, a view)
        self._boxed = np.empty(self.n, dtype=np.intp)  # the kernel's outputs, reused
        self._box_args = np.empty((self.n, 4))
        self._kernel = kernel.enabled()  # fixed for the episode

    def step(self, pose: np.ndarray, wheel_mm_s: np.ndarray, dt_s: float,
             clearance_mm: np.ndarray | None = None) -> np.ndarray:
        """Drive robots at ``pose`` (N, 3) with wheel speeds (N, 2) (left, right; mm/s).

        Args:
            pose: where the robots are (x mm, y mm, heading deg), as last returned.
            clearance_mm: (N,) distance from each centre to the nearest wall, or None
                to step every robot with Box2D.
        Returns the poses (N, 3) after dt_s seconds, heading in (-180, 180].
        """
        if self._kernel:
            return self._step_kernel(pose, wheel_mm_s, dt_s, clearance_mm)
        v = wheel_mm_s.sum(axis=1) / 2.0  # mm/s
        omega = (wheel_mm_s[:, 1] - wheel_mm_s[:, 0]) / self.robot.wheel_base_mm  # rad/s
        new = pose.astype(float, copy=True)
        free = np.zeros(self.n, dtype=bool)
        if clearance_mm is not None:
            reach = np.abs(v) * dt_s + _FREE_MARGIN_MM
            free = clearance_mm - self.robot.radius_mm > reach
            turn = omega[free] * dt_s
            chord = v[free] * dt_s * np.sinc(turn / (2 * np.pi))
            mid = np.radians(pose[free, 2]) + turn / 2
            new[free, 0] += chord * np.cos(mid)
            new[free, 1] += chord * np.sin(mid)
            new[free, 2] += np.degrees(turn)
            self._stale |= free
        boxed = np.flatnonzero(~free)
        if len(boxed):
            # Aim along the chord of the arc and shorten to its length: free motion then
            # ends each substep exactly where the differential drive would.
            half_turn = 0.5 * omega[boxed] * (dt_s / self.substeps)
            chord_speed = v[boxed] * np.sinc(half_turn / np.pi) / MM_PER_UNIT
            args = np.c_[chord_speed, omega[boxed], half_turn, self._stale[boxed]]
            raw = np.array(self._step_box2d(boxed.tolist(), args.tolist(), pose, dt_s))
            raw = raw.reshape(-1, 3)
            new[boxed, :2] = raw[:, :2] * MM_PER_UNIT
            new[boxed, 2] = np.degrees(raw[:, 2])
        # Box2D's angle grows without bound as the robot spins.
        new[:, 2] = -((180.0 - new[:, 2]) % 360.0 - 180.0)
        return new

    def _step_kernel(self, pose, wheel_mm_s, dt_s, clearance_mm) -> np.ndarray:
        """`step` by the compiled kernel: the same numbers (khepsim.kernel.free_motion)."""
        new = np.empty((self.n, 3))
        n_boxed = kernel.free_motion(
            np.ascontiguousarray(pose, dtype=float), np.ascontiguousarray(wheel_mm_s, dtype=float),
            dt_s, _EMPTY if clearance_mm is None else clearance_mm, self.robot.radius_mm,
            self.robot.wheel_base_mm, _FREE_MARGIN_MM, self.substeps, new, self._stale,
            self._boxed, self._box_args)
        raw = _EMPTY
        if n_boxed:
            raw = np.array(self._step_box2d(self._boxed[:n_boxed].tolist(),
                                            self._box_args[:n_boxed].tolist(), pose, dt_s))
        kernel.place_boxed(new, self._boxed, raw, MM_PER_UNIT)
        return new

    def _step_box2d(self, which: list[int], args: list[list[float]], pose: np.ndarray,
                    dt_s: float) -> list[float]:
        """Box2D steps of robots ``which`` (B,), given per robot the chord speed (units/s),
        turn rate (rad/s) and half turn (rad) of one substep and whether its body must
        first be moved to ``pose`` (N, 3) (stale); returns x, y (units) and angle (rad)
        of each body after the step, flat (3 B,).

        Box2D's SWIG functions are called directly (`_B2`): the properties body.angle,
        body.linearVelocity, ... each cost one more Python call, and body.position a new
        proxy object; that was most of the cost of a boxed robot-step.
        """
        h, substeps = dt_s / self.substeps, range(self.substeps)
        out, angles, bodies, worlds, where = [], self._angle, self._bodies, self._worlds, \
            self._position
        cos, sin = math.cos, math.sin
        set_velocity, set_spin = _B2.b2Body___SetLinearVelocity, _B2.b2Body___SetAngularVelocity
        step, get_angle, get_x, get_y = (_B2.b2World_Step, _B2.b2Body___GetAngle,
                                         _B2.b2Vec2_x_get, _B2.b2Vec2_y_get)
        for i, (vi, wi, hi, stale) in zip(which, args, strict=True):
            if stale:
                self._place(i, pose[i])
            body, b2 = bodies[i], worlds[i]
            angle = angles[i]  # the body's angle, kept between steps: one call fewer
            for _ in substeps:
                a = angle + hi
                set_velocity(body, (vi * cos(a), vi * sin(a)))
                set_spin(body, wi)
                step(b2, h, 8, 3)
                angle = get_angle(body)
            angles[i] = angle
            p = where[i]
            out += (get_x(p), get_y(p), angle)
        return out

    def _place(self, i: int, pose: np.ndarray) -> None:
        """Move robot i's body to pose (3,) (x mm, y mm, heading deg), built if need be."""
        x, y, hd = pose
        if self._bodies[i] is None:
            self._build(i, x, y, hd)
        else:
            self._bodies[i].transform = ((x / MM_PER_UNIT, y / MM_PER_UNIT), math.radians(hd))
        self._stale[i] = False
        self._angle[i] = self._bodies[i].angle  # as Box2D stores it (float32)

    def _build(self, i: int, x: float, y: float, heading_deg: float) -> None:
        """Robot i's Box2D world: the maze's walls and its body at (x, y) mm, heading."""
        b2 = Box2D.b2World(gravity=(0, 0), doSleep=False)
        walls = b2.CreateStaticBody()
        for fd in self._wall_defs:  # Box2D copies the shape into each world
            walls.CreateFixture(fd)
        body = b2.CreateDynamicBody(position=(x / MM_PER_UNIT, y / MM_PER_UNIT),
                                    angle=math.radians(heading_deg), allowSleep=False)
        body.CreateCircleFixture(radius=self.robot.radius_mm / MM_PER_UNIT, density=1.0,
                                 friction=0.0, restitution=0.0)
        self._worlds[i], self._bodies[i] = b2, body
        # a view of the body's position, not a copy: valid while the world lives
        self._position[i] = _B2.b2Body___GetPosition(body)


def _wall_fixture_defs(world: World) -> list[Box2D.b2FixtureDef]:
    """One fixture definition per wall segment, in Box2D units."""
    return [Box2D.b2FixtureDef(shape=Box2D.b2EdgeShape(vertices=[(x0, y0), (x1, y1)]))
            for (x0, y0), (x1, y1) in world.walls / MM_PER_UNIT]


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
