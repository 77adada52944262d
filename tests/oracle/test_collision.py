"""Leg self-collision: the trajectory minimum against brute force, hulls against meshes, signs."""

import numpy as np
import pytest

from pipeline.gait.walk import walk_step
from pipeline.oracle.collision import collision_checker, default_pairs
from pipeline.robot import kinematics as K


@pytest.fixture(scope="module")
def checker():
    return collision_checker()


@pytest.mark.parametrize("step", [[0.0, 0.17, 0.2, 0.17], [0.0, 0.17, 0.1, -0.05], [0.2, 0.3, -0.2, 0.1]])
def test_trajectory_minimum_equals_brute_force(checker, robot, step):
    kin = K.forward_kinematics(robot.model, walk_step(step).q)
    d, tick, pair, calls = checker.min_distance(kin, tolerance=1e-9)
    brute = checker.all_distances(kin)  # every tick, every pair
    assert d == pytest.approx(brute.min(), abs=1e-9)
    assert brute[tick, pair] == pytest.approx(d, abs=1e-12)
    assert calls < brute.size / 5  # the bounds prune most (tick, pair) candidates


def test_bounds_are_lower_bounds(checker, robot):
    kin = K.forward_kinematics(robot.model, walk_step([0.05, 0.2, 0.25, 0.15]).q)
    exact = checker.all_distances(kin)
    assert np.all(checker.lower_bounds(kin) <= exact + 1e-12)
    motion = checker.relative_motion(kin)
    # Lipschitz in time: |d(k) - d(e)| <= |D(k) - D(e)| for all ticks, here e = 0 and consecutive ticks.
    assert np.all(np.abs(exact - exact[0]) <= np.abs(motion - motion[0]) + 1e-9)
    assert np.all(np.abs(np.diff(exact, axis=0)) <= np.diff(motion, axis=0) + 1e-9)


def test_hulls_never_farther_than_meshes(checker, robot):
    """A convex hull contains its mesh, so its distance can only be smaller (conservative)."""
    kin = K.forward_kinematics(robot.model, walk_step([0.0, 0.17, 0.2, 0.22]).q[::80])
    hull = checker.all_distances(kin)
    mesh = checker.all_distances(kin, mesh=True)
    separated = mesh > 0
    assert np.all(hull[separated] <= mesh[separated] + 1e-6)


def test_feet_crossing_penetrate(checker, robot):
    kin = K.forward_kinematics(robot.model, walk_step([0.0, 0.17, 0.05, -0.1]).q)
    d, _, pair, _ = checker.min_distance(kin)
    assert d < 0  # signed: the legs pass through each other
    assert "left" in checker.pairs[pair][0] and "right" in checker.pairs[pair][1]


def test_pairs():
    pairs = default_pairs()
    assert len(pairs) == 22 and len(set(pairs)) == 22


def test_gap_bound_needs_a_direction(checker, robot):
    """With no direction known (u = 0) only the motion bound applies: a zero "gap" would bound nothing."""
    from pipeline.oracle import collision as C

    kin = K.forward_kinematics(robot.model, walk_step([0.0, 0.17, 0.2, 0.17]).q)
    rel_rot, rel_pos, cum = checker.pair_frames(kin, 0)
    lb = np.full(cum.size, -1.0)
    verts_a, verts_b = checker.vertices[0]
    C._tighten(lb, cum, 10, 0.011, np.inf, np.zeros(3), verts_a, verts_b, checker.centers[0, 1],
               float(checker.radii[0, 1]), rel_rot, rel_pos, C.GAP_CONE)
    expected = np.maximum(-1.0, 0.011 - np.abs(cum - cum[10]))
    expected[10] = np.inf
    np.testing.assert_array_equal(lb, expected)
