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


def _trajectory_loop(robot, traj, tolerance, passes):
    """The whole-trajectory CoM loop (the closed-form robots' one) written here with ``LegSolver.solve``: every tick
    solved again at each pass, the base moved by the reference posture's CoM Jacobian, until the largest CoM error
    component is below ``tolerance``, m. Returns the solver, its last solution and the bases (n, 3)."""
    from pipeline.gait import walk

    flat = walk._upright(traj.t.size)
    jac_inv = np.linalg.inv(walk._com_base_jacobian(robot.name))
    loop, base = walk._leg_solver(robot), traj.com_planned - robot.base_to_com
    for _ in range(passes):
        sol = loop.solve(base, flat, traj.left_sole_planned, flat, traj.right_sole_planned, flat)
        error = traj.com_planned - sol.com
        if np.abs(error).max() <= tolerance:
            break
        base = base + error @ jac_inv.T
    return loop, sol, base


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
    theta, cs = solver._buffers[5], solver._buffers[1]  # the warm starts: each tick from its own perturbed answer
    for side, leg in enumerate((g1.left, g1.right)):
        theta[side] = start[:, leg.q_index]
        cs[:, leg.q_index, 0], cs[:, leg.q_index, 1] = np.cos(start[:, leg.q_index]), np.sin(start[:, leg.q_index])
    assert np.abs(solver.configurations()[:, 7:] - q[:, 7:]).max() > 0.01  # the starts really are off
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


def test_a_target_just_out_of_reach_ends_at_the_straight_legs_closest_pose(g1):
    # The left sole asked 2 cm below where the stretched leg reaches, tilted 0.05 rad: no pose reaches it. The knee
    # ends straight (to 1e-3 rad: the sole then lies within 1e-7 m of the straight leg's reach) and the five other
    # joints where the squared sole error (m and rad, as the IK weighs it) is least, which scipy's least squares
    # over those five joints with the knee at 0, from the same start, finds independently (the IK stops when a step
    # gains less than leg_numeric.STALL = 1e-6 of the squared error: within 1e-3 of its least value).
    from scipy.optimize import least_squares

    model, data = g1.model, g1.model.createData()
    q = g1.reference_configuration()
    leg = g1.left
    q[leg.q_index] = 0.0
    pin.framesForwardKinematics(model, data, q)
    straight = data.oMf[g1.left_sole_frame]
    target_pos = straight.translation - [0.0, 0.0, 0.02]
    target_rot = pin.rpy.rpyToMatrix(0.05, 0.0, 0.0) @ straight.rotation
    solver = _solver(g1, g1.left, g1.right, g1.q_ref)
    eye = np.eye(3)[None]
    right = data.oMf[g1.right_sole_frame]
    sol = solver.solve(q[None, :3].copy(), eye, target_pos[None], target_rot[None], right.translation[None],
                       right.rotation[None])
    found = solver.configurations()[0]
    assert 0.0 <= found[leg.q_index[3]] < 1e-3 and sol.overreach[0, 0] > 0.01

    def residual(five):
        qq = q.copy()
        qq[leg.q_index] = np.insert(five, 3, 0.0)
        pin.framesForwardKinematics(model, data, qq)
        placed = data.oMf[g1.left_sole_frame]
        skew = placed.rotation @ target_rot.T
        return np.r_[placed.translation - target_pos, 0.5 * (skew - skew.T)[[2, 0, 1], [1, 2, 0]]]

    start = np.delete(g1.q_ref[leg.q_index], 3)
    best = least_squares(residual, start, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    ours = np.delete(found[leg.q_index], 3)
    assert np.sum(residual(ours) ** 2) == pytest.approx(np.sum(best.fun ** 2), rel=1e-3)
    np.testing.assert_allclose(ours, best.x, atol=1e-3)


def test_tick_by_tick_com_tracking_reaches_the_trajectory_loops_fixed_point(g1):
    # LegSolver.track_com (tick after tick, extrapolated starts, Broyden-corrected base) against the whole-
    # trajectory loop written here with LegSolver.solve and the reference CoM Jacobian, both to 1e-11 m: the same
    # bases and legs, and the CoM of Pinocchio's centerOfMass on the result at the plan.
    from pipeline import params as params_mod
    from pipeline.gait import walk

    gait = params_mod.gait_params("presets/g1.yaml")
    traj = walk.walk_step([0.0, 0.18, 0.15, 0.18], gait, "g1")
    n, flat = traj.t.size, walk._upright(traj.t.size)
    jac_inv = np.linalg.inv(walk._com_base_jacobian("g1"))
    first = traj.com_planned - g1.base_to_com
    tracked = walk._leg_solver(g1)
    _, base_tracked, corrections = tracked.track_com(first, flat, traj.left_sole_planned, flat,
                                                     traj.right_sole_planned, flat, None, traj.com_planned, jac_inv,
                                                     1e-11, 50)
    q_tracked = tracked.configurations().copy()
    loop, _, base = _trajectory_loop(g1, traj, 1e-12, 50)
    np.testing.assert_allclose(base_tracked, base, atol=1e-10)
    np.testing.assert_allclose(q_tracked, loop.configurations(), atol=1e-9)
    data = g1.model.createData()
    for k in range(0, n, 37):
        np.testing.assert_allclose(pin.centerOfMass(g1.model, data, q_tracked[k]), traj.com_planned[k], atol=1e-10)
    assert corrections.max() <= 6  # the extrapolated starts and the learnt Jacobian: a few corrections per tick


def test_a_straight_knee_bends_back_for_a_target_within_reach(g1):
    # The straight knee is a saddle of the leg's length: a descent started straight cannot bend it. Soles placed by
    # Pinocchio from bent legs (knee 0.002 to 0.4 rad: 1 um to 2 cm inside the straight leg's reach), the IK started
    # from the straight leg: every one is reached, the knee bent.
    model, data = g1.model, g1.model.createData()
    knees = np.array([0.002, 0.01, 0.05, 0.2, 0.4])
    q = np.tile(g1.reference_configuration(), (knees.size, 1))
    for leg in (g1.left, g1.right):
        q[:, leg.q_index] = 0.0
        q[:, leg.q_index[3]] = knees
        q[:, leg.q_index[2]], q[:, leg.q_index[4]] = -0.5 * knees, -0.5 * knees  # the sole stays flat-ish
    soles = {side: (np.empty((knees.size, 3)), np.empty((knees.size, 3, 3))) for side in ("left", "right")}
    for k in range(knees.size):
        pin.framesForwardKinematics(model, data, q[k])
        for side, frame in (("left", g1.left_sole_frame), ("right", g1.right_sole_frame)):
            soles[side][0][k], soles[side][1][k] = data.oMf[frame].translation, data.oMf[frame].rotation
    straight = g1.q_ref.copy()
    for leg in (g1.left, g1.right):
        straight[leg.q_index] = 0.0
    sols = []
    for k in range(knees.size):  # each on its own, from the straight leg
        fresh = _solver(g1, g1.left, g1.right, straight)
        fresh.knee_sign[:] = 1.0  # the reference posture's side (the straight template has none)
        sols.append((fresh.solve(q[k:k + 1, :3], K.quat_to_rot(q[k:k + 1, 3:7]), soles["left"][0][k:k + 1],
                                 soles["left"][1][k:k + 1], soles["right"][0][k:k + 1], soles["right"][1][k:k + 1]),
                     fresh.configurations()[0]))
    for sol, found in sols:
        np.testing.assert_array_equal(sol.overreach, 0.0)
        assert found[g1.left.q_index[3]] > 0.0 and found[g1.right.q_index[3]] > 0.0


def test_a_tick_pushed_out_of_reach_by_a_correction_is_not_left_straight(g1):
    # A review's case: a landing 0.2585849 m ahead, at the edge of G1's reach. The whole-trajectory loop written
    # here (LegSolver.solve, every tick tried again from a bent knee, to 1e-11 m) reaches every tick; so must the
    # tick-by-tick correction (it once left ticks 403-404 straight and 0.3 mm short after a correction had moved
    # their base out of reach).
    from pipeline import params as params_mod
    from pipeline.gait import walk

    gait = params_mod.gait_params("presets/g1.yaml")
    traj = walk.walk_step([0.0, 0.18, 0.2585849, 0.18], gait, "g1")
    _, sol, _ = _trajectory_loop(g1, traj, 1e-11, 60)
    np.testing.assert_array_equal(np.flatnonzero(traj.overreach.max(axis=1) > 0),
                                  np.flatnonzero(sol.overreach.max(axis=1) > 0))
