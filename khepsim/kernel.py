"""The compiled step kernel: per-step geometry and bookkeeping of N robots, with numba.

The numpy code in `khepsim.sensors`, `khepsim.physics` and `khepsim.sim` is the
reference and the fallback; this module computes the same numbers robot by robot in
compiled loops, without numpy's fixed cost per call (about 1-3 us for each of the
dozens of array operations a step makes) and without the temporary (robot, wall, ray)
arrays of the vectorised ray cast. Every formula below repeats the numpy path's
operations in the same order, with IEEE semantics (no fastmath: no reassociation, no
fused multiply-add), so that on the same machine the two give bit-identical traces;
tests/test_kernel.py checks that on every shipped world. That repetition is what
compiling forces: the numpy path works on whole arrays, this one on scalars.

The kernel is used when numba imports and ``KHEPSIM_KERNEL`` is not ``numpy``
(``KHEPSIM_KERNEL=numpy`` selects the reference path; `use` switches in-process).
Compiled code is cached next to this file (``cache=True``): the first import in a
fresh checkout compiles for a few seconds, later processes load the cache.

Units: millimetres, degrees for headings in poses, radians inside; wheel speeds mm/s.
"""

from __future__ import annotations

import math
import os

import numpy as np

try:
    import numba
except ImportError:  # numba is a dependency, but a missing one must not break the sim
    numba = None

#: Names of the two paths: ``"numba"`` (this module) and ``"numpy"`` (the reference).
KERNELS = ("numba", "numpy")
_wanted = os.environ.get("KHEPSIM_KERNEL", "numba").strip().lower() or "numba"
if _wanted not in KERNELS:
    raise ImportError(f"KHEPSIM_KERNEL: expected one of {KERNELS}, got {_wanted!r}")
_active = "numba" if (_wanted == "numba" and numba is not None) else "numpy"


def use(name: str) -> None:
    """Select the path for episodes started from now on in this process.

    ``"numba"`` without numba installed stays on numpy (``name()`` tells which is used).
    Worker processes take the setting from ``KHEPSIM_KERNEL`` (or inherit it by fork).
    """
    global _active
    if name not in KERNELS:
        raise ValueError(f"kernel: expected one of {KERNELS}, got {name!r}")
    _active = "numba" if (name == "numba" and numba is not None) else "numpy"


def name() -> str:
    """The path in use: ``"numba"`` or ``"numpy"``."""
    return _active


def enabled() -> bool:
    """Whether the compiled kernel is in use."""
    return _active == "numba"


def jit(fn):
    """numba.njit as every kernel of the project compiles (identity without numba)."""
    # error_model="numpy": a ray parallel to a wall divides by zero and must give
    # inf/NaN (rejected by the range tests) as in numpy, not raise.
    if numba is None:
        return fn
    return numba.njit(cache=True, error_model="numpy", nogil=True)(fn)


_DEG2RAD = np.pi / 180  # what np.radians multiplies by
_RAD2DEG = 180 / np.pi  # np.degrees
_TWO_PI = 2 * np.pi


@jit
def _cell_row(x, y, lo, cell_mm, shape):
    """Row of the grid's table for the point (x, y) mm (numpy: WallGrid.candidates)."""
    i = min(max(int(math.floor((x - lo[0]) / cell_mm)), 0), shape[0] - 1)
    j = min(max(int(math.floor((y - lo[1]) / cell_mm)), 0), shape[1] - 1)
    return i * shape[1] + j


def ray_plan(origins: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, ...]:
    """How `readings` shares work between the M rays of origins (M, 2) mm, angles (M,) rad.

    Returns the distinct origins (G, 2) of runs of consecutive rays, each ray's run
    (M,) int, cos and sin of each ray's angle (M,) (for culling only), and for each ray
    the first ray with the same angle (M,) int (a repeated th + angle gives
    bit-identical cosines, so rays facing the same way share the libm calls).
    """
    starts = np.r_[True, (origins[1:] != origins[:-1]).any(axis=1)]
    first = np.array([int(np.flatnonzero(angles == a)[0]) for a in angles], dtype=np.intp)
    return (np.ascontiguousarray(origins[starts]), np.cumsum(starts).astype(np.intp) - 1,
            np.cos(angles), np.sin(angles), first)


def wall_table(segments: np.ndarray) -> np.ndarray:
    """Per wall of segments (W, 2, 2) mm: start x, y, direction x, y (end - start) and
    1 / squared length (W, 5), the numbers `readings` takes from each wall."""
    p, e = segments[:, 0], segments[:, 1] - segments[:, 0]
    with np.errstate(divide="ignore"):
        inv = 1.0 / (e * e).sum(axis=1)
    return np.c_[p, e, inv]


@jit
def readings(pose, group_origins, ray_group, ray_cos, ray_sin, same_angle, angles, range_mm,
             lo, cell_mm, shape, table, walls, weights, resp_lo, resp_hi, half_mm, width_mm,
             max_reading, z, rel_sd, abs_sd, integer, out, dist_out):
    """Sensor readings of N robots: ray cast, response, ray weighting, noise, rounding.

    pose (N, 3) mm, mm, deg; angles (M,) rad of the rays in the robot frame,
    sensor-major, K = len(weights) rays per sensor; weights (K,) sum to 1; the rays'
    origins and shared work as `ray_plan` gives them (group_origins (G, 2) mm,
    ray_group, ray_cos, ray_sin, same_angle (M,)); the grid (lo (2,), cell_mm, shape
    (2,), table (C, L)) as in WallGrid and its walls as `wall_table` (W, 5); z (N, >= 16)
    this step's standard normals, or (0, 0) for no noise. Writes out (N, M // K)
    readings in [0, max_reading] and, unless it is (0, 0), dist_out (N, M) the ray
    distances in mm (numpy: RayCaster.ray_distances, SensorModel.combine and
    Simulation.observe).
    """
    n_walls, k, n_rays = walls.shape[0], weights.shape[0], angles.shape[0]
    # A ray starts within |origin| of the centre and ends within range_mm of its start:
    # only walls that close to the centre can be hit (the margin covers rounding).
    reach = 0.0
    for g in range(group_origins.shape[0]):
        reach = max(reach, math.hypot(group_origins[g, 0], group_origins[g, 1]))
    reach2 = ((reach + range_mm) * (1.0 + 1e-9) + 1e-9) ** 2
    ray_reach2 = (range_mm * (1.0 + 1e-9) + 1e-9) ** 2  # a ray hits this close to its origin
    near = np.empty(table.shape[1], dtype=np.intp)
    # per near wall within reach of the current origin (columns): start - origin (x, y),
    # end - origin (x, y), end - start (x, y), the numerator of the hit distance, and the
    # two culling tolerances (below)
    pair = np.empty((table.shape[1], 9))
    cand = np.empty(table.shape[1], dtype=np.intp)
    # per ray angle: its exact direction, computed for robot `stamp` (the libm sin/cos
    # calls are the cost of a ray)
    cos_a, sin_a = np.empty(n_rays), np.empty(n_rays)
    stamp = np.full(n_rays, -1, dtype=np.intp)
    bests = np.empty(n_rays)  # one robot's ray distances
    for i in range(pose.shape[0]):
        x, y = pose[i, 0], pose[i, 1]
        row = table[_cell_row(x, y, lo, cell_mm, shape)]
        n_near = 0
        for q in range(row.shape[0]):
            w = row[q]
            if w >= n_walls:  # rows are padded at their end
                break
            if _cull_distance2(x, y, walls, w) <= reach2:
                near[n_near] = w
                n_near += 1
        th = pose[i, 2] * _DEG2RAD
        c, s = math.cos(th), math.sin(th)
        # The rotated ray direction below differs from cos/sin(th + angle) by a few ulp
        # (more for huge headings): the relative tolerance of the culling tests.
        rel = 1e-9 + 1e-13 * abs(th)
        group, n_o = -1, 0
        for m in range(n_rays):
            if ray_group[m] != group:
                group = ray_group[m]
                ox = x + c * group_origins[group, 0] - s * group_origins[group, 1]
                oy = y + s * group_origins[group, 0] + c * group_origins[group, 1]
                n_o = 0
                for q in range(n_near):
                    w = near[q]
                    if _cull_distance2(ox, oy, walls, w) <= ray_reach2:
                        _pair(walls, w, ox, oy, range_mm, rel, pair, n_o)
                        n_o += 1
            best = range_mm
            n_c = 0
            if n_o:
                # approximate direction, for culling only
                ax = c * ray_cos[m] - s * ray_sin[m]
                ay = s * ray_cos[m] + c * ray_sin[m]
                for q in range(n_o):
                    if _may_hit(pair, q, ax, ay, range_mm):
                        cand[n_c] = q
                        n_c += 1
            if n_c:
                j = same_angle[m]
                if stamp[j] != i:
                    stamp[j] = i
                    ang = th + angles[j]
                    cos_a[j], sin_a[j] = math.cos(ang), math.sin(ang)
                dx, dy = cos_a[j], sin_a[j]
                for p in range(n_c):
                    q = cand[p]
                    wx, wy, ex, ey, num = pair[q, 0], pair[q, 1], pair[q, 4], pair[q, 5], pair[q, 6]
                    denom = dx * ey - dy * ex
                    t = num / denom  # num = wx * ey - wy * ex
                    # t < best (<= range_mm) first: most walls fail it, and then the
                    # second division is not needed
                    if t >= 0 and t < best:
                        u = (wx * dy - wy * dx) / denom
                        if u >= 0 and u <= 1:
                            best = t
            bests[m] = best
        # The responses apart from the ray cast: each ray's chain of divisions and exp
        # is independent of the others', and this loop lets the CPU overlap them.
        if dist_out.shape[0]:
            dist_out[i] = bests
        for sensor in range(out.shape[1]):
            acc = 0.0
            for r in range(k):
                best = bests[sensor * k + r]
                if best < range_mm:  # at range the response is exactly 0: skip the exp
                    lg = 1.0 / (1.0 + math.exp((best - half_mm) / width_mm))
                    acc += max_reading * (lg - resp_lo) / (resp_hi - resp_lo) * weights[r]
            if z.shape[0]:
                acc = acc * (1.0 + rel_sd * z[i, sensor]) + abs_sd * z[i, 8 + sensor]
            acc = min(max(acc, 0.0), max_reading)
            out[i, sensor] = np.rint(acc) if integer else acc


@jit
def _pair(walls, w, ox, oy, range_mm, rel, out, q):
    """`readings`' numbers of wall w of walls (W, 5) (`wall_table`) seen from a ray origin
    (ox, oy) mm: row q of out (L, 9), its `pair`.

    Helpers take an array and an index, not a row: a row view costs a reference count.
    """
    wx, wy, ex, ey = walls[w, 0] - ox, walls[w, 1] - oy, walls[w, 2], walls[w, 3]
    qx, qy = wx + ex, wy + ey
    out[q, 0], out[q, 1], out[q, 2], out[q, 3], out[q, 4], out[q, 5] = wx, wy, qx, qy, ex, ey
    out[q, 6] = wx * ey - wy * ex  # as the hit test computes it
    out[q, 7] = rel * (abs(wx) + abs(wy) + abs(qx) + abs(qy))
    out[q, 8] = rel * (abs(ex) + abs(ey)) * (abs(wx) + abs(wy) + range_mm)


@jit
def _may_hit(pair, q, ax, ay, range_mm):
    """Whether the ray along the approximate direction (ax, ay) may hit the wall of row q
    of `pair`.

    A classical segment test with tolerances: False when both ends of the wall lie
    clearly on one side of the ray's line, or both ends of the ray (0 and range_mm)
    clearly on one side of the wall's line. The tolerances exceed the error of the
    approximate direction by orders of magnitude and the hit test's own rounding too:
    when the true crossing is that far outside a segment, the hit test's u (or t) lands
    outside [0, 1] (or [0, range_mm]) however ill-conditioned the pair is, so a wall
    dropped here is one the hit test would reject.
    """
    wx, wy, qx, qy, ex, ey = pair[q, 0], pair[q, 1], pair[q, 2], pair[q, 3], pair[q, 4], pair[q, 5]
    num, tol_side, tol_line = pair[q, 6], pair[q, 7], pair[q, 8]
    sa, sb = ax * wy - ay * wx, ax * qy - ay * qx
    if (sa > tol_side and sb > tol_side) or (sa < -tol_side and sb < -tol_side):
        return False
    far = num - range_mm * (ax * ey - ay * ex)  # the ray's end against the wall's line
    return not ((num > tol_line and far > tol_line) or (num < -tol_line and far < -tol_line))


@jit
def _cull_distance2(px, py, walls, w):
    """Squared distance (mm^2) from (px, py) to wall w of walls (W, 5) (`wall_table`), for
    culling (multiplied by the stored reciprocal: off by a few ulp, far inside the margins)."""
    ax, ay, ex, ey = walls[w, 0], walls[w, 1], walls[w, 2], walls[w, 3]
    t = min(max(((px - ax) * ex + (py - ay) * ey) * walls[w, 4], 0.0), 1.0)
    dx, dy = px - ax - t * ex, py - ay - t * ey
    return dx * dx + dy * dy


@jit
def _point_segment_distance(px, py, seg):
    """Distance (mm) from (px, py) to the segment seg (2, 2), as WallGrid.clearance_mm."""
    ax, ay = seg[0, 0], seg[0, 1]
    abx, aby = seg[1, 0] - ax, seg[1, 1] - ay
    t = ((px - ax) * abx + (py - ay) * aby) / (abx * abx + aby * aby)
    t = min(max(t, 0.0), 1.0)
    return math.hypot(px - ax - t * abx, py - ay - t * aby)


@jit
def clearance(points, lo, cell_mm, shape, table, segments, reach_mm, out):
    """Distance out (N,) from each point (N, >= 2) mm to the nearest wall, capped at
    reach_mm (numpy: WallGrid.clearance_mm)."""
    n_walls = segments.shape[0]
    for i in range(points.shape[0]):
        px, py = points[i, 0], points[i, 1]
        row = table[_cell_row(px, py, lo, cell_mm, shape)]
        best = reach_mm
        for q in range(row.shape[0]):
            w = row[q]
            if w >= n_walls:
                break
            d = _point_segment_distance(px, py, segments[w])
            if d < best:
                best = d
        out[i] = best


@jit
def _sinc(x):
    """np.sinc(x) = sin(pi x) / (pi x), computed as numpy does (x = 0 -> 1e-20)."""
    y = np.pi * (x if x != 0 else 1.0e-20)
    return math.sin(y) / y


@jit
def drive(commands, active, z, motor_sd, max_command, mm_s_per_unit, out_commands,
          out_wheels):
    """Commands (N, 2) -> applied commands and wheel speeds (N, 2) mm/s, with motor noise.

    Clipped to +-max_command, zero for robots whose episode ended, then scaled and
    multiplied by (1 + motor_sd * z[:, 16:18]) (z (0, 0): no noise). Returns the first
    robot with a non-finite command, or -1 (numpy: Simulation.step, Khepera.wheel_speeds_mm_s).
    """
    for i in range(commands.shape[0]):
        for j in range(2):
            if not math.isfinite(commands[i, j]):
                return i
    for i in range(commands.shape[0]):
        for j in range(2):
            v = min(max(commands[i, j], -max_command), max_command) if active[i] else 0.0
            out_commands[i, j] = v
            # Khepera.wheel_speeds_mm_s clips again: a no-op on clipped values
            w = v * mm_s_per_unit
            if z.shape[0]:
                w = w * (1.0 + motor_sd * z[i, 16 + j])
            out_wheels[i, j] = w
    return -1


@jit
def free_motion(pose, wheels, dt_s, clearance_mm, radius_mm, wheel_base_mm, margin_mm,
                substeps, out, stale, boxed, box_args):
    """Exact arc of every robot far from the walls; Box2D's inputs for the others.

    pose, out (N, 3); wheels (N, 2) mm/s; clearance_mm (N,) or (0,) to box every robot.
    Writes out (free robots moved, heading not yet wrapped; others copied) and marks
    the free robots in stale (N,) bool (their Box2D body stays behind). Lists the B
    boxed robots in boxed[:B] and their Box2D inputs in box_args[:B] (B, 4): the chord
    speed (Box2D units/s), turn rate (rad/s) and half turn (rad) of one Box2D substep,
    and 1.0 where the body must first be moved to the robot (stale), else 0.0. Returns
    B (numpy: Arena.step and Arena._step_box2d).
    """
    h = dt_s / substeps
    n_boxed = 0
    for i in range(pose.shape[0]):
        v = (wheels[i, 0] + wheels[i, 1]) / 2.0
        omega = (wheels[i, 1] - wheels[i, 0]) / wheel_base_mm
        out[i, 0], out[i, 1], out[i, 2] = pose[i, 0], pose[i, 1], pose[i, 2]
        is_free = False
        if clearance_mm.shape[0]:
            is_free = clearance_mm[i] - radius_mm > abs(v) * dt_s + margin_mm
        if is_free:
            stale[i] = True
            turn = omega * dt_s
            chord = v * dt_s * _sinc(turn / _TWO_PI)
            mid = pose[i, 2] * _DEG2RAD + turn / 2
            out[i, 0] += chord * math.cos(mid)
            out[i, 1] += chord * math.sin(mid)
            out[i, 2] += turn * _RAD2DEG
        else:
            ht = 0.5 * omega * h
            boxed[n_boxed] = i
            box_args[n_boxed, 0] = v * _sinc(ht / np.pi) / 10.0  # mm -> Box2D units
            box_args[n_boxed, 1] = omega
            box_args[n_boxed, 2] = ht
            box_args[n_boxed, 3] = 1.0 if stale[i] else 0.0
            n_boxed += 1
    return n_boxed


@jit
def place_boxed(pose, boxed, raw, mm_per_unit):
    """Poses (N, 3) of the boxed robots from Box2D and every heading wrapped, in place.

    raw (3 B,): per robot boxed[k] its body's x, y (Box2D units) and angle (rad) as
    Box2D left them; headings (deg) into (-180, 180] (numpy: Arena.step).
    """
    for k in range(raw.shape[0] // 3):
        i = boxed[k]
        pose[i, 0] = raw[3 * k] * mm_per_unit
        pose[i, 1] = raw[3 * k + 1] * mm_per_unit
        pose[i, 2] = raw[3 * k + 2] * _RAD2DEG  # what math.degrees multiplies by
    for i in range(pose.shape[0]):
        pose[i, 2] = -((180.0 - pose[i, 2]) % 360.0 - 180.0)


@jit
def _side(ox, oy, ux, uy, vx, vy):
    return np.sign((ux - ox) * (vy - oy) - (uy - oy) * (vx - ox))


@jit
def bookkeep(old, new, t, lo, cell_mm, shape, table, segments, reach_mm, touch_mm, gates,
             goal_x, goal_y, goal_radius_mm, stop_at_goal, stop_at_collision, active,
             clearance_mm, collisions, distance_mm, next_gate, goal_step, ended_at, touching):
    """Step t's clearance and counters for N robots, in place; returns how many robots
    still run (numpy: Simulation.step, sim._crosses).

    old, new (N, 3) poses before and after; writes clearance_mm (N,) after, as `clearance`
    with the grid (lo, cell_mm, shape, table, segments, reach_mm); touch_mm the
    centre-to-wall distance that counts as touching; gates (G, 2, 2). Updates active,
    collisions, distance_mm, next_gate, goal_step, ended_at; writes touching (N,).
    One call for both: each compiled call costs microseconds of dispatch.
    """
    clearance(new, lo, cell_mm, shape, table, segments, reach_mm, clearance_mm)
    n_gates, n_active = gates.shape[0], 0
    for i in range(old.shape[0]):
        on = active[i]
        touch = clearance_mm[i] <= touch_mm and on
        touching[i] = touch
        if touch:
            collisions[i] += 1
        if on:
            distance_mm[i] += math.hypot(new[i, 0] - old[i, 0], new[i, 1] - old[i, 1])
        if n_gates and on and next_gate[i] < n_gates:
            g = next_gate[i]
            ax, ay, bx, by = gates[g, 0, 0], gates[g, 0, 1], gates[g, 1, 0], gates[g, 1, 1]
            px, py, qx, qy = old[i, 0], old[i, 1], new[i, 0], new[i, 1]
            sp = _side(ax, ay, bx, by, px, py)
            if (_side(px, py, qx, qy, ax, ay) * _side(px, py, qx, qy, bx, by) <= 0
                    and sp != 0 and sp * _side(ax, ay, bx, by, qx, qy) <= 0):
                next_gate[i] += 1
        at_goal = (on and next_gate[i] == n_gates and goal_step[i] < 0
                   and math.hypot(new[i, 0] - goal_x, new[i, 1] - goal_y) <= goal_radius_mm)
        if at_goal:
            goal_step[i] = t
        if (stop_at_goal and at_goal) or (stop_at_collision and touch):
            ended_at[i] = t + 1
            active[i] = False
        n_active += active[i]
    return n_active
