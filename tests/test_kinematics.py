"""Differential drive in speed mode, and walls that stop the body."""

from __future__ import annotations

import numpy as np
import pytest

from khepsim.robot import KHEPERA_RADIUS_MM
from khepsim.sim import simulate
from khepsim.world import Goal, Pose, World


def constant(v0: float, v1: float):
    return lambda readings: (v0, v1)


def test_equal_speeds_drive_straight_400mm_in_10s(open_arena):
    tr = simulate(open_arena, constant(5, 5), steps=100, noise=False)
    dx, dy = tr.final_pose[:2] - tr.pose[0, :2]
    assert dx == pytest.approx(400.0, rel=0.01)
    assert abs(dy) < 1e-3 and abs(tr.final_pose[2]) < 1e-6
    assert tr.distance_cm == pytest.approx(40.0, rel=0.01)
    assert tr.collision_steps == 0


def test_opposite_speeds_turn_in_place(open_arena):
    tr = simulate(open_arena, constant(-3, 3), steps=10, noise=False)
    assert np.hypot(*(tr.final_pose[:2] - tr.pose[0, :2])) < 0.1
    omega_deg_s = np.degrees(2 * 3 * 8.0 / 53.0)  # (v_r - v_l) / wheel base
    assert tr.final_pose[2] == pytest.approx(omega_deg_s * 1.0, abs=0.01)


def test_arc_matches_differential_drive(open_arena):
    """Unequal speeds follow the circle of radius b/2 (vr+vl)/(vr-vl)."""
    tr = simulate(open_arena, constant(2, 6), steps=40, noise=False)
    vl, vr, b = 16.0, 48.0, 53.0
    radius, omega = b / 2 * (vr + vl) / (vr - vl), (vr - vl) / b
    th = omega * 4.0
    expected = np.array([radius * np.sin(th), radius * (1 - np.cos(th))])
    assert np.allclose(tr.final_pose[:2], expected, atol=0.05)


@pytest.mark.parametrize("heading", [0.0, 30.0, 60.0])
def test_wall_stops_body_without_penetration(heading):
    world = World("wall", [[[200, -2000], [200, 2000]]], Pose(0, 0, heading),
                  np.zeros((0, 2, 2)), Goal(-500, 0, 10))
    tr = simulate(world, constant(10, 10), steps=200, noise=False)
    gap = 200 - np.r_[tr.pose[:, 0], tr.final_pose[0]]
    assert gap.min() >= KHEPERA_RADIUS_MM - 1.0
    assert tr.touching.any() and tr.collision_steps == int(tr.touching.sum())
    if heading:  # friction-free walls: the body slides along instead of sticking
        assert tr.final_pose[1] > 100


def test_clipped_commands(open_arena):
    tr = simulate(open_arena, constant(50, 50), steps=10, noise=False)
    assert np.all(tr.commands == 10)
    assert tr.final_pose[0] == pytest.approx(80.0, rel=1e-3)


@pytest.mark.parametrize("commands, heading", [((2, 6), 0.0), ((10, 10), 40.0), ((9, 7), 20.0)])
def test_free_motion_agrees_with_box2d_everywhere(commands, heading):
    """Exact-arc motion in free space + Box2D near walls = Box2D throughout (to float32)."""
    world = World("wall", [[[200, -2000], [200, 2000]], [[-2000, 900], [2000, 900]]],
                  Pose(0, 0, heading), np.zeros((0, 2, 2)), Goal(-500, 0, 10))
    hybrid = simulate(world, constant(*commands), steps=150, noise=False)
    box2d = simulate(world, constant(*commands), steps=150, noise=False, free_motion=False)
    assert np.abs(hybrid.pose[:, :2] - box2d.pose[:, :2]).max() < 0.05
    assert np.array_equal(hybrid.touching, box2d.touching)
    assert hybrid.touching.any() == (commands != (2, 6))


def test_box2d_worlds_are_built_only_for_robots_that_need_one(open_arena):
    from khepsim.physics import Arena
    from khepsim.robot import Khepera

    robot = Khepera()
    arena = Arena(open_arena, np.zeros((3, 3)), robot)
    pose, wheels = np.zeros((3, 3)), np.full((3, 2), 40.0)
    clearance = np.array([1000.0, 1000.0, 3.0 + robot.radius_mm])  # robot 2 near a wall
    pose = arena.step(pose, wheels, 0.1, clearance)
    assert [w is None for w in arena._worlds] == [True, True, False]
    assert pose[0] == pytest.approx([4.0, 0.0, 0.0]) and pose[2] == pytest.approx(pose[0])
