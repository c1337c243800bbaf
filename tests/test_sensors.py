"""IR sensors: response, placement, noise, and the numpy caster against Box2D's ray cast."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
import pytest
from conftest import box_walls, facing_wall

from khepsim import load_world
from khepsim.physics import Box2DRayCaster
from khepsim.robot import Khepera, SensorModel
from khepsim.sensors import RayCaster
from khepsim.sim import simulate
from khepsim.world import Goal, Pose, World

still = lambda r: (0.0, 0.0)  # noqa: E731


def readings_at(world: World, noise: bool = False, seed: int = 0) -> np.ndarray:
    return simulate(world, still, steps=1, seed=seed, noise=noise).readings[0]


def test_response_curve_shape():
    m = SensorModel()
    d = np.linspace(0, 80, 161)
    r = m.response(d)
    assert r[0] == pytest.approx(1023.0)
    assert np.all(np.diff(r) <= 0)
    assert m.response(10.0) > 900
    assert np.all(r[d >= m.range_mm] == 0)


def test_front_wall_readings_fall_with_distance():
    dists = [0.0, 2, 5, 10, 15, 20, 30, 40, 49, 60, 100]
    front = np.array([readings_at(facing_wall(d))[[2, 3]] for d in dists])
    assert np.all(np.diff(front, axis=0) <= 0)
    assert np.all(front[0] >= 1000)
    assert np.all(front[-2:] == 0)
    assert front[3].min() > front[6].max() > 0


def test_side_and_back_walls_are_seen_by_the_right_sensors():
    left = World("left", [[[-1000, 45], [1000, 45]]], Pose(0, 0, 0), np.zeros((0, 2, 2)),
                 Goal(0, -500, 10))
    r = readings_at(left)
    assert r[0] > 200 and r[5] == 0
    behind = World("behind", [[[-40, -1000], [-40, 1000]]], Pose(0, 0, 0),
                   np.zeros((0, 2, 2)), Goal(500, 0, 10))
    r = readings_at(behind)
    assert r[6] > 200 and r[7] > 200 and np.all(r[:6] == 0)


def test_noise_free_is_deterministic_and_noise_is_seeded():
    w = facing_wall(15)
    assert np.array_equal(readings_at(w), readings_at(w))
    a, b = readings_at(w, True, seed=3), readings_at(w, True, seed=3)
    c = readings_at(w, True, seed=4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.all((a >= 0) & (a <= 1023)) and np.all(a == np.rint(a))


def random_maze(rng: np.random.Generator, n: int = 60) -> World:
    walls = box_walls(0, 0, 1000, 1000)
    a = rng.uniform(0, 1000, (n, 2))
    b = a + rng.uniform(-150, 150, (n, 2))
    walls += np.stack([a, b], axis=1).tolist()
    return World("random", walls, Pose(500, 500, 0), np.zeros((0, 2, 2)), Goal(10, 10, 5))


def test_numpy_caster_matches_box2d_ray_cast(each_kernel):
    """The fast caster (numpy or compiled) against Box2D's ray cast (float32), random poses."""
    rng = np.random.default_rng(1)
    robot = Khepera()
    for _ in range(3):
        world = random_maze(rng)
        poses = np.c_[rng.uniform(-50, 1050, (400, 2)), rng.uniform(-180, 180, 400)]
        fast = RayCaster(world, robot, cell_mm=37.0).ray_distances(poses)
        ref = Box2DRayCaster(world, robot).ray_distances(poses)
        assert np.abs(fast - ref).max() < 2e-2  # mm; Box2D works in float32 centimetres
        assert (fast < robot.sensor_model.range_mm).mean() > 0.2  # the test sees walls


SHIPPED = sorted((Path(__file__).resolve().parents[1] / "worlds").glob("*.json"))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_readings_match_box2d_in_every_shipped_world(path, each_kernel):
    """Readings before rounding, fast caster (numpy or compiled) vs Box2D, over 2000 random poses.

    Box2D works in float32 centimetres, so 1e-9 agreement is out of reach: over 20,000
    poses per shipped world its distances differed from the float64 caster's by up to
    1.2e-2 mm (rays grazing a wall), and readings by up to 0.04 units out of 1023.
    """
    world = load_world(path)
    robot = Khepera()
    rng = np.random.default_rng(zlib.crc32(path.stem.encode()))
    x0, y0, x1, y1 = world.bounds_mm()
    poses = np.c_[rng.uniform(x0, x1, 2000), rng.uniform(y0, y1, 2000),
                  rng.uniform(-180, 180, 2000)]
    fast = RayCaster(world, robot).ray_distances(poses)
    ref = Box2DRayCaster(world, robot).ray_distances(poses)
    model = robot.sensor_model
    r_fast = model.combine(fast.reshape(-1, 8, len(model.ray_angles_deg)))
    r_ref = model.combine(ref.reshape(-1, 8, len(model.ray_angles_deg)))
    assert np.abs(fast - ref).max() < 2e-2
    assert np.abs(r_fast - r_ref).max() < 0.1
    assert (r_fast > 0).mean() > 0.05  # the poses do see walls
