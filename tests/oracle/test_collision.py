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
    zero = np.zeros(3)  # closest points coincide and coal gives no normal: no direction
    C._tighten(lb, cum, 10, 0.011, np.inf, zero, zero, zero, verts_a, verts_b, checker.centers[0, 1],
               float(checker.radii[0, 1]), rel_rot, rel_pos, C.GAP_CONE)
    expected = np.maximum(-1.0, 0.011 - np.abs(cum - cum[10]))
    expected[10] = np.inf
    np.testing.assert_array_equal(lb, expected)


def test_unit_direction_falls_back_on_the_normal():
    """From a's closest point to b's, normalised; coal's normal when the points coincide (touching or deep
    penetration); zeros when neither defines a direction."""
    from pipeline.oracle import collision as C

    a, b, n = np.array([0.1, 0.2, 0.3]), np.array([0.1, 0.2 + 3e-3, 0.3 + 4e-3]), np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(C._unit_direction(a, b, n), [0.0, 0.6, 0.8], rtol=1e-15)
    np.testing.assert_array_equal(C._unit_direction(a, a, 2 * n), [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(C._unit_direction(a, a, np.zeros(3)), np.zeros(3))
    np.testing.assert_array_equal(C._unit_direction(a, a, np.full(3, np.nan)), np.zeros(3))


def test_pair_frames_with_offset_geometries(checker, robot):
    """b in a's frame is G_a^-1 J_a^-1 J_b G_b (numpy here) also when the geometries are not at their joints'
    origins (Talos's are, and the kernel has a shortcut for that case)."""
    import dataclasses

    rng = np.random.default_rng(5)
    rotations = np.array(checker.rotations)
    translations = np.array(checker.translations)
    rotations[0, 0] = K.rot_z(np.array([0.3]))[0] @ K.rot_x(np.array([-0.2]))[0]
    rotations[0, 1] = K.rot_y(np.array([0.5]))[0]
    translations[0] = rng.normal(scale=0.05, size=(2, 3))
    moved = dataclasses.replace(checker, rotations=rotations, translations=translations)
    kin = K.forward_kinematics(robot.model, walk_step([0.0, 0.17, 0.2, 0.17]).q[::40])
    rel_rot, rel_pos, _ = moved.pair_frames(kin, 0)
    ja, jb = moved.joints[0]
    for k in range(kin.rotation.shape[0]):
        ra = kin.rotation[k, ja] @ rotations[0, 0]
        pa = kin.translation[k, ja] + kin.rotation[k, ja] @ translations[0, 0]
        rb = kin.rotation[k, jb] @ rotations[0, 1]
        pb = kin.translation[k, jb] + kin.rotation[k, jb] @ translations[0, 1]
        np.testing.assert_allclose(rel_rot[k], ra.T @ rb, atol=1e-14)
        np.testing.assert_allclose(rel_pos[k], ra.T @ (pb - pa), atol=1e-14)
