"""The compiled step kernel (khepsim.kernel) against the numpy path it replaces.

The kernel repeats the numpy path's arithmetic in the same order without fastmath, so on
one machine the two must agree bit for bit: traces of whole noisy episodes on every
shipped world, and each stage (ray cast, readings, clearance, motion) at random poses.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import FuzzyPopulation, decode_genome
from controllers.genome import ACTIVE_BIT, RULE_BITS, RULES_OFFSET
from khepsim import Khepera, kernel, load_world, simulate_population
from khepsim.physics import Arena
from khepsim.sensors import RayCaster

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "worlds").glob("*.json"))
WORLDS = {p.stem: load_world(p) for p in SHIPPED}
needs_numba = pytest.mark.skipif(kernel.numba is None, reason="numba is not installed")
pytestmark = needs_numba


def both(fn):
    """fn() run with the kernel, then with numpy (the setting restored after)."""
    before = kernel.name()
    try:
        kernel.use("numba")
        a = fn()
        kernel.use("numpy")
        b = fn()
    finally:
        kernel.use(before)
    return a, b


def population(n: int, seed: int) -> FuzzyPopulation:
    g = np.random.default_rng(seed).integers(0, 2, (n, 350), dtype=np.uint8)
    g[: n // 2, RULES_OFFSET + ACTIVE_BIT::RULE_BITS] = 1  # half with every rule on
    return FuzzyPopulation([decode_genome(x) for x in g])


def assert_same_traces(a, b):
    for x, y in zip(a, b, strict=True):
        for field in ("pose", "readings", "commands", "touching", "final_pose"):
            np.testing.assert_array_equal(getattr(x, field), getattr(y, field), err_msg=field)
        assert (x.collision_steps, x.distance_cm, x.checkpoints, x.goal_step) == (
            y.collision_steps, y.distance_cm, y.checkpoints, y.goal_step)


def starts_near_walls(world, seed: int, n: int) -> np.ndarray:
    """n start poses (n, 3) whose body is within 5 mm of a wall: Box2D gets work."""
    robot, rng = Khepera(), np.random.default_rng(seed)
    grid = RayCaster(world, robot).grid
    found = []
    while len(found) < n:
        p = random_poses(world, rng, 2000)
        gap = grid.clearance_mm(p) - robot.radius_mm
        found.extend(p[(gap >= 0.1) & (gap < 5.0)])
    return np.array(found[:n])


@pytest.mark.parametrize("name", sorted(WORLDS))
def test_noisy_episodes_are_bit_identical_on_every_shipped_world(name):
    world, seed = WORLDS[name], zlib.crc32(name.encode())
    ctl = population(16, seed)
    start = [world.start.x_mm, world.start.y_mm, world.start.heading_deg]
    start = np.r_[np.tile(start, (8, 1)), starts_near_walls(world, seed, 8)]
    a, b = both(lambda: simulate_population(world, ctl, list(range(16)), 300, start=start))
    assert_same_traces(a, b)
    assert sum(t.collision_steps for t in a) > 0  # the robots did meet walls


def test_bit_identical_with_every_episode_option():
    world = WORLDS["training"]
    ctl = population(10, 3)
    start = starts_near_walls(world, 5, 10)
    for kw in ({"noise": False}, {"free_motion": False}, {"stop_at_collision": True},
               {"stop_at_goal": False, "start": start}):
        a, b = both(lambda kw=kw: simulate_population(world, ctl, list(range(10)), 200, **kw))
        assert_same_traces(a, b)


def random_poses(world, rng, n):
    x0, y0, x1, y1 = world.bounds_mm()
    return np.c_[rng.uniform(x0 - 30, x1 + 30, n), rng.uniform(y0 - 30, y1 + 30, n),
                 rng.uniform(-540, 540, n)]


@settings(max_examples=25, deadline=None)
@given(name=st.sampled_from(sorted(WORLDS)), seed=st.integers(0, 2**32 - 1),
       noise=st.booleans())
def test_ray_cast_readings_and_clearance_at_random_poses(name, seed, noise):
    world, robot = WORLDS[name], Khepera()
    rng = np.random.default_rng(seed)
    poses = random_poses(world, rng, 300)
    caster = RayCaster(world, robot)
    d_k, d_n = both(lambda: caster.ray_distances(poses))
    np.testing.assert_array_equal(d_k, d_n)
    c_k, c_n = both(lambda: caster.grid.clearance_mm(poses[:, :2]))
    np.testing.assert_array_equal(c_k, c_n)
    sensor = robot.sensor_model
    z = rng.standard_normal((300, 18)) if noise else None
    got = caster.readings(poses, sensor, z)
    ref = sensor.combine(d_n.reshape(300, 8, -1))
    if noise:
        ref = ref * (1.0 + sensor.relative_sd * z[:, :8]) + sensor.absolute_sd * z[:, 8:16]
    np.testing.assert_array_equal(got, np.rint(np.clip(ref, 0.0, 1023.0)))
    assert (d_n < sensor.range_mm).any()


def test_ray_cast_at_degenerate_poses():
    """Rays parallel to, along, grazing or ending on walls, and huge headings: the
    kernel's culling (approximate ray directions with tolerances) drops no hit."""
    world, robot = WORLDS["training"], Khepera()
    caster = RayCaster(world, robot)
    origins, angles = robot.ray_geometry()
    rng = np.random.default_rng(11)
    poses = []
    for (x0, y0), (x1, y1) in world.walls[rng.permutation(len(world.walls))[:40]]:
        wall_deg = np.degrees(np.arctan2(y1 - y0, x1 - x0))
        for m in rng.integers(0, len(angles), 6):
            # put ray m's origin on the wall's line (or range_mm before its end), aimed
            # along it, across it at a grazing angle, or at its end point
            for offset_deg in (0.0, 180.0, 1e-7, 90.0):
                heading = wall_deg + offset_deg - np.degrees(angles[m])
                th = np.radians(heading)
                ox, oy = origins[m]
                f = rng.uniform(-0.5, 1.5)
                px, py = x0 + f * (x1 - x0), y0 + f * (y1 - y0)
                cx = px - (np.cos(th) * ox - np.sin(th) * oy)
                cy = py - (np.sin(th) * ox + np.cos(th) * oy)
                poses += [[cx, cy, heading], [cx, cy, heading + 360.0 * 1e6]]
    poses = np.array(poses)
    d_k, d_n = both(lambda: caster.ray_distances(poses))
    np.testing.assert_array_equal(d_k, d_n)
    assert (d_n < caster.range_mm).mean() > 0.1


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), substeps=st.integers(1, 3))
def test_free_motion_and_box2d_steps_at_random_poses(seed, substeps):
    world, robot = WORLDS["training"], Khepera()
    rng = np.random.default_rng(seed)
    caster = RayCaster(world, robot)
    poses = random_poses(world, rng, 400)
    poses = poses[caster.grid.clearance_mm(poses) >= robot.radius_mm][:60]
    wheels = rng.uniform(-80, 80, (len(poses), 2))
    wheels[::7] = wheels[::7, :1]  # some straight runs (no turn: sinc(0))

    def steps():
        arena = Arena(world, poses, robot, substeps=substeps)
        pose, out = poses, []
        for _ in range(5):
            pose = arena.step(pose, wheels, 0.1, caster.grid.clearance_mm(pose))
            out.append(pose)
        return np.array(out)

    a, b = both(steps)
    np.testing.assert_array_equal(a, b)
    assert ((-180 < a[..., 2]) & (a[..., 2] <= 180)).all()


def test_a_non_finite_command_is_refused_by_the_kernel_too():
    from khepsim.sim import Simulation

    before = kernel.name()
    kernel.use("numba")
    try:
        ep = Simulation(WORLDS["training"], [0, 1])
    finally:
        kernel.use(before)
    ep.observe()
    with pytest.raises(ValueError, match="robot 1; expected two finite"):
        ep.step(np.array([[1.0, 2.0], [np.nan, 0.0]]))


def run_python(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, env={**os.environ, **env}, timeout=300)


def test_without_numba_the_numpy_path_runs():
    """numba missing at import time: no crash, the numpy path, the same episode."""
    code = (
        "import sys; sys.modules['numba'] = None\n"  # import numba raises ImportError
        "from khepsim import kernel, load_world, simulate, Braitenberg\n"
        "assert kernel.numba is None and kernel.name() == 'numpy', kernel.name()\n"
        "kernel.use('numba'); assert kernel.name() == 'numpy'\n"
        "t = simulate(load_world('worlds/training.json'), Braitenberg(), steps=200, seed=4)\n"
        "print(t.final_pose.tolist(), t.collision_steps)\n")
    fallback = run_python(code)
    assert fallback.returncode == 0, fallback.stderr
    compiled = run_python(code.replace("sys.modules['numba'] = None", "pass").replace(
        "assert kernel.numba is None and kernel.name() == 'numpy', kernel.name()",
        "assert kernel.name() == 'numba'").replace("kernel.use('numba'); assert kernel.name()"
                                                   " == 'numpy'", "pass"))
    assert compiled.returncode == 0, compiled.stderr
    assert fallback.stdout == compiled.stdout


def test_the_setting_is_read_from_the_environment():
    out = run_python("from khepsim import kernel; print(kernel.name())", KHEPSIM_KERNEL="numpy")
    assert out.stdout.strip() == "numpy"
    bad = run_python("import khepsim", KHEPSIM_KERNEL="fortran")
    assert bad.returncode != 0 and "KHEPSIM_KERNEL" in bad.stderr
    with pytest.raises(ValueError, match="kernel"):
        kernel.use("fortran")
