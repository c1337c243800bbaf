"""The compiled step kernel (khepsim.kernel) against the numpy path it replaces.

The kernel repeats the numpy path's arithmetic in the same order without fastmath, so on
one machine the two must agree bit for bit: traces of whole noisy episodes on every
shipped world, and each stage (ray cast, readings, clearance, motion) at random poses.
"""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import FuzzyPopulation, decode_genome
from controllers.genome import ACTIVE_BIT, RULE_BITS, RULES_OFFSET
from khepsim import Khepera, kernel, kernelcache, load_world, simulate_population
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


# ---------------------------------------------------------------- caching and warm-up
def test_a_read_only_cache_falls_back_to_a_private_temporary_folder(tmp_path):
    """A checkout and a home where numba can create no cache folder: a copy of khepsim
    whose __pycache__ is a file (no folder can be made there, not even by root) and a
    user cache folder below a file. numba alone raises at import; khepsim says once that
    it caches in a private temporary folder, and compiled code lands there."""
    src = tmp_path / "src"
    shutil.copytree(ROOT / "khepsim", src / "khepsim",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (src / "khepsim" / "__pycache__").write_text("")
    blocked = tmp_path / "blocked"
    blocked.write_text("")
    (tmp_path / "tmp").mkdir()
    env = {**os.environ, "PYTHONPATH": str(src), "XDG_CACHE_HOME": str(blocked / "cache"),
           "HOME": str(blocked), "TMPDIR": str(tmp_path / "tmp")}
    env.pop("NUMBA_CACHE_DIR", None)
    code = ("import khepsim.kernel as k\nprint(k.__file__)\n"
            "print(k.kernelcache.cache_folder(k.COMPILED[0]))\nk._sinc(0.25)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr
    module, folder = proc.stdout.split()
    assert Path(module).is_relative_to(src)
    assert Path(folder).is_relative_to(tmp_path / "tmp")
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "caching it in" in lines[0] and "NUMBA_CACHE_DIR" in lines[0]
    assert list(Path(folder).glob("kernel._sinc-*.nbi"))


def test_is_cold_reads_numbas_cache_index(tmp_path, monkeypatch):
    """A new compiled function is cold until its first call compiles and caches it."""
    (tmp_path / "coldmod.py").write_text(
        "from khepsim.kernel import jit\n\n\n@jit\ndef twice(x):\n    return 2.0 * x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import coldmod

    try:
        assert kernelcache.is_cold(coldmod.twice)
        assert coldmod.twice(2.0) == 4.0
        assert not kernelcache.is_cold(coldmod.twice)
    finally:
        kernel.COMPILED.remove(coldmod.twice)
        sys.modules.pop("coldmod")


def test_warm_up_says_once_when_it_compiles_and_is_cheap_when_warm(monkeypatch, capsys):
    """warm_up lists every compiled function (the fuzzy inference of controllers, which
    this module imports, too), costs little once done, leaves an episode nothing to
    compile, and prints its notice once, only for a cold cache."""
    assert "infer_partition" in [f.py_func.__name__ for f in kernel.COMPILED]
    kernel.warm_up(log=None)  # whatever the cache held: compiled now
    start = time.perf_counter()
    kernel.warm_up(log=None)
    assert time.perf_counter() - start < 0.5
    misses = [sum(f.stats.cache_misses.values()) for f in kernel.COMPILED]
    simulate_population(WORLDS["training"], lambda r: np.full((len(r), 2), 3.0), [0, 1], 50)
    assert [sum(f.stats.cache_misses.values()) for f in kernel.COMPILED] == misses
    monkeypatch.setattr(kernelcache, "is_cold", lambda f: True)
    monkeypatch.setattr(kernelcache, "_said", set())
    log = io.StringIO()
    kernel.warm_up(log=log)
    kernel.warm_up(log=log)
    assert log.getvalue().count("khepsim: compiling the step kernel (first run only") == 1
    kernel.warm_up(log=None)
    assert capsys.readouterr().err == ""


def test_the_first_run_on_a_cold_cache_says_once_that_it_compiles(tmp_path):
    """A fresh cache folder (as a fresh clone's): khepsim.run prints the notice once,
    then its summary; the next run finds the cache warm and prints nothing on stderr."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    argv = [sys.executable, "-m", "khepsim.run", "--world", "corridor", "--steps", "5",
            "--moments", "0", "--out", str(tmp_path / "run.png")]
    first = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=ROOT,
                           timeout=300)
    assert first.returncode == 0, first.stderr
    lines = first.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("khepsim: compiling the step kernel (first "
                                                   "run only")
    assert str(tmp_path / "cache") in lines[0]
    again = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert again.returncode == 0 and again.stderr == ""
