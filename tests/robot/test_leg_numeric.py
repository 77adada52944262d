"""The numeric leg IK against Pinocchio's forward kinematics (G1, whose legs are outside the closed form) and
against the closed form (Talos's legs, solved numerically)."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from pipeline.robot import kinematics as K
from pipeline.robot.model import load_robot


@pytest.fixture(scope="module")
def g1():
    return load_robot("g1")


def _solver(robot, left, right, q_start):
    template = robot.q_ref.copy()
    template[:3], template[3:7] = 0.0, (0.0, 0.0, 0.0, 1.0)
    for leg in (left, right):
        template[leg.q_index] = q_start[leg.q_index]
    return K.LegSolver(robot.model, left, right, template)


def test_g1_is_outside_the_closed_form(g1):
    for leg in (g1.left, g1.right):
        assert not leg.closed_form and "hip_pitch" in leg.ik_note


def test_numeric_ik_inverts_pinocchio_forward_kinematics(g1):
    # Random bent legs (knee 0.3-1.8 rad, hips and ankles within +-0.3 rad), their soles placed by Pinocchio; the
    # IK starts 0.05 rad away from the answer and must find it (one configuration per tick, each on its own).
    rng = np.random.default_rng(7)
    model, data = g1.model, g1.model.createData()
    n = 60
    q = np.tile(g1.q_ref, (n, 1))
    for leg in (g1.left, g1.right):
        q[:, leg.q_index] = rng.uniform(-0.3, 0.3, (n, 6))
        q[:, leg.q_index[3]] = rng.uniform(0.3, 1.8, n)
    soles = {side: (np.empty((n, 3)), np.empty((n, 3, 3))) for side in ("left", "right")}
    for k in range(n):
        pin.framesForwardKinematics(model, data, q[k])
        for side, frame in (("left", g1.left_sole_frame), ("right", g1.right_sole_frame)):
            soles[side][0][k] = data.oMf[frame].translation
            soles[side][1][k] = data.oMf[frame].rotation
    start = q + rng.uniform(-0.05, 0.05, q.shape) * (np.arange(g1.nq) >= 7)
    solver = _solver(g1, g1.left, g1.right, start[0])
    solver.solve(q[:, :3], K.quat_to_rot(q[:, 3:7]), *soles["left"], *soles["right"])  # allocates, tick by tick
    theta = solver._buffers[5]  # the warm starts: each tick from its own perturbed answer
    for side, leg in enumerate((g1.left, g1.right)):
        theta[side] = start[:, leg.q_index]
    sol = solver.solve(q[:, :3], K.quat_to_rot(q[:, 3:7]), *soles["left"], *soles["right"])
    np.testing.assert_array_equal(sol.overreach, 0.0)
    np.testing.assert_allclose(solver.configurations()[:, 7:], q[:, 7:], atol=1e-9)


def test_numeric_ik_equals_the_closed_form_on_talos(robot):
    # Talos's legs solved both ways for the placements of 50 random walking-range configurations.
    rng = np.random.default_rng(8)
    n = 50
    q = np.tile(robot.q_ref, (n, 1))
    for leg in (robot.left, robot.right):
        q[:, leg.q_index] = robot.q_ref[leg.q_index] + rng.uniform(-0.3, 0.3, (n, 6))
    kin = K.forward_kinematics(robot.model, q)
    soles = [K.frame_placement(robot.model, kin, f)[::-1] for f in (robot.left_sole_frame, robot.right_sole_frame)]
    soles = [(np.ascontiguousarray(p), np.ascontiguousarray(r)) for p, r in soles]
    base_rot = np.ascontiguousarray(kin.rotation[:, 1])
    numeric = [dataclasses.replace(leg, closed_form=False) for leg in (robot.left, robot.right)]
    closed = _solver(robot, robot.left, robot.right, robot.q_ref)
    closed.solve(q[:, :3].copy(), base_rot, *soles[0], *soles[1])
    solver = _solver(robot, *numeric, robot.q_ref)
    sol = solver.solve(q[:, :3].copy(), base_rot, *soles[0], *soles[1])
    np.testing.assert_array_equal(sol.overreach, 0.0)
    np.testing.assert_allclose(solver.configurations()[:, 7:], closed.configurations()[:, 7:], atol=1e-9)
    np.testing.assert_allclose(solver.configurations()[:, 7:], q[:, 7:], atol=1e-9)


def test_a_target_out_of_reach_ends_straight_and_reports_it(g1):
    # The base raised by a leg length and 0.2 m above the reference posture: the soles are about 0.78 m farther
    # from the hips than the stretched legs reach. The knee straightens (it does not fold the other way) and the
    # miss is reported as the overreach (its largest component, m).
    model, data = g1.model, g1.model.createData()
    q = g1.reference_configuration()
    pin.framesForwardKinematics(model, data, q)
    left, right = data.oMf[g1.left_sole_frame], data.oMf[g1.right_sole_frame]
    base = q[None, :3].copy()
    base[0, 2] += (g1.left.thigh + g1.left.shank) + 0.2  # far above: both legs out of reach
    solver = _solver(g1, g1.left, g1.right, q)
    eye = np.eye(3)[None]
    sol = solver.solve(base, eye, left.translation[None], eye, right.translation[None], eye)
    knee = solver.configurations()[0, g1.left.q_index[3]]
    assert 0.0 <= knee < 0.05
    assert 0.1 < sol.overreach[0, 0] < 0.9
