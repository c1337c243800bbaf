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


@jit
def readings(pose, origins, angles, range_mm, lo, cell_mm, shape, table, segments,
             weights, resp_lo, resp_hi, half_mm, width_mm, max_reading, z, rel_sd, abs_sd,
             integer, out, dist_out):
    """Sensor readings of N robots: ray cast, response, ray weighting, noise, rounding.

    pose (N, 3) mm, mm, deg; origins (M, 2) mm and angles (M,) rad of the rays in the
    robot frame, sensor-major, K = len(weights) rays per sensor; weights (K,) sum to 1;
    the grid (lo (2,), cell_mm, shape (2,), table (C, L), segments (W, 2, 2)) as in
    WallGrid; z (N, >= 16) this step's standard normals, or (0, 0) for no noise.
    Writes out (N, M // K) readings in [0, max_reading] and, unless it is (0, 0),
    dist_out (N, M) the ray distances in mm (numpy: RayCaster.ray_distances,
    SensorModel.combine and Simulation.observe).
    """
    n_walls = segments.shape[0]
    k = weights.shape[0]
    # A ray starts within |origin| of the centre and ends within range_mm of its start:
    # only walls that close to the centre can be hit (the margin covers rounding).
    reach = 0.0
    for m in range(origins.shape[0]):
        reach = max(reach, math.hypot(origins[m, 0], origins[m, 1]))
    reach2 = ((reach + range_mm) * (1.0 + 1e-9) + 1e-9) ** 2
    ray_reach2 = (range_mm * (1.0 + 1e-9) + 1e-9) ** 2  # a ray hits this close to its origin
    near = np.empty(table.shape[1], dtype=np.intp)
    # per ray: its direction (cos, sin) and whether a near wall is within its range;
    # rays sharing an origin (a sensor's) or an angle (sensors facing the same way)
    # share the work: the libm sin/cos calls are the cost here, and a repeated
    # th + angle gives bit-identical cosines.
    cos_a, sin_a = np.empty(angles.shape[0]), np.empty(angles.shape[0])
    done = np.empty(angles.shape[0], dtype=np.bool_)
    for i in range(pose.shape[0]):
        x, y = pose[i, 0], pose[i, 1]
        row = table[_cell_row(x, y, lo, cell_mm, shape)]
        n_near = 0
        for q in range(row.shape[0]):
            w = row[q]
            if w >= n_walls:  # rows are padded at their end
                break
            if _point_segment_distance2(x, y, segments[w]) <= reach2:
                near[n_near] = w
                n_near += 1
        th = pose[i, 2] * _DEG2RAD
        c, s = math.cos(th), math.sin(th)
        done[:] = False
        in_range = False
        for sensor in range(out.shape[1]):
            acc = 0.0
            for r in range(k):
                m = sensor * k + r
                best = range_mm
                ox = x + c * origins[m, 0] - s * origins[m, 1]
                oy = y + s * origins[m, 0] + c * origins[m, 1]
                if m == 0 or origins[m, 0] != origins[m - 1, 0] or (
                        origins[m, 1] != origins[m - 1, 1]):
                    in_range = False
                    for q in range(n_near):
                        if _point_segment_distance2(ox, oy, segments[near[q]]) <= ray_reach2:
                            in_range = True
                            break
                if in_range:
                    if not done[m]:
                        ang = th + angles[m]
                        cos_a[m], sin_a[m] = math.cos(ang), math.sin(ang)
                        for mm in range(m + 1, angles.shape[0]):
                            if angles[mm] == angles[m]:
                                cos_a[mm], sin_a[mm], done[mm] = cos_a[m], sin_a[m], True
                    dx, dy = cos_a[m], sin_a[m]
                    for q in range(n_near):
                        w = near[q]
                        px, py = segments[w, 0, 0], segments[w, 0, 1]
                        ex, ey = segments[w, 1, 0] - px, segments[w, 1, 1] - py
                        wx, wy = px - ox, py - oy
                        denom = dx * ey - dy * ex
                        t = (wx * ey - wy * ex) / denom
                        u = (wx * dy - wy * dx) / denom
                        if u >= 0 and u <= 1 and t >= 0 and t <= range_mm and t < best:
                            best = t
                if dist_out.shape[0]:
                    dist_out[i, m] = best
                if best < range_mm:  # at range the response is exactly 0: skip the exp
                    lg = 1.0 / (1.0 + math.exp((best - half_mm) / width_mm))
                    acc += max_reading * (lg - resp_lo) / (resp_hi - resp_lo) * weights[r]
            if z.shape[0]:
                acc = acc * (1.0 + rel_sd * z[i, sensor]) + abs_sd * z[i, 8 + sensor]
            acc = min(max(acc, 0.0), max_reading)
            out[i, sensor] = np.rint(acc) if integer else acc


@jit
def _point_segment_distance2(px, py, seg):
    """Squared distance (mm^2) from (px, py) to the segment seg (2, 2), for culling."""
    ax, ay = seg[0, 0], seg[0, 1]
    abx, aby = seg[1, 0] - ax, seg[1, 1] - ay
    t = min(max(((px - ax) * abx + (py - ay) * aby) / (abx * abx + aby * aby), 0.0), 1.0)
    dx, dy = px - ax - t * abx, py - ay - t * aby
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
                substeps, out, free, chord_speed, omega_out, half_turn):
    """Exact arc of every robot far from the walls; Box2D's inputs for the others.

    pose, out (N, 3); wheels (N, 2) mm/s; clearance_mm (N,) or (0,) to box every robot.
    Writes out (free robots moved, heading not yet wrapped; others copied), free (N,)
    bool, and per robot the chord speed (Box2D units/s), turn rate (rad/s) and half turn
    (rad) of one Box2D substep (numpy: Arena.step and Arena._step_box2d).
    """
    h = dt_s / substeps
    for i in range(pose.shape[0]):
        v = (wheels[i, 0] + wheels[i, 1]) / 2.0
        omega = (wheels[i, 1] - wheels[i, 0]) / wheel_base_mm
        out[i, 0], out[i, 1], out[i, 2] = pose[i, 0], pose[i, 1], pose[i, 2]
        is_free = False
        if clearance_mm.shape[0]:
            is_free = clearance_mm[i] - radius_mm > abs(v) * dt_s + margin_mm
        free[i] = is_free
        if is_free:
            turn = omega * dt_s
            chord = v * dt_s * _sinc(turn / _TWO_PI)
            mid = pose[i, 2] * _DEG2RAD + turn / 2
            out[i, 0] += chord * math.cos(mid)
            out[i, 1] += chord * math.sin(mid)
            out[i, 2] += turn * _RAD2DEG
        omega_out[i] = omega
        ht = 0.5 * omega * h
        half_turn[i] = ht
        chord_speed[i] = v * _sinc(ht / np.pi) / 10.0  # mm -> Box2D units (MM_PER_UNIT)


@jit
def wrap_headings(pose):
    """Headings pose[:, 2] (deg) into (-180, 180], in place (numpy: Arena.step)."""
    for i in range(pose.shape[0]):
        pose[i, 2] = -((180.0 - pose[i, 2]) % 360.0 - 180.0)


@jit
def _side(ox, oy, ux, uy, vx, vy):
    return np.sign((ux - ox) * (vy - oy) - (uy - oy) * (vx - ox))


@jit
def bookkeep(old, new, clearance_mm, touch_mm, active, gates, goal_x, goal_y,
             goal_radius_mm, t, stop_at_goal, stop_at_collision, collisions, distance_mm,
             next_gate, goal_step, ended_at, touching):
    """One step's counters for N robots, in place (numpy: Simulation.step, sim._crosses).

    old, new (N, 3) poses before and after; clearance_mm (N,) after; touch_mm the
    centre-to-wall distance that counts as touching; gates (G, 2, 2). Updates
    collisions, distance_mm, next_gate, goal_step, ended_at, active; writes touching.
    """
    n_gates = gates.shape[0]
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
