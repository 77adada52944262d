"""walk_step on the real Talos model: constraints along the trajectory, end state, determinism, bad input."""

import numpy as np
import pinocchio as pin
import pytest

from pipeline.gait.footsteps import Phase
from pipeline.gait.walk import walk_step
from pipeline.params import GaitParams

FORWARD_20CM = [0.0, 0.17, 0.2, 0.17]


@pytest.fixture(scope="module")
def forward_step():
    return walk_step(FORWARD_20CM)


def test_forward_step_lands_where_asked(forward_step):
    traj = forward_step
    np.testing.assert_allclose(traj.left_sole[-1], [0.2, 0.17, 0.0], atol=1e-3)
    np.testing.assert_allclose(traj.right_sole[-1], [0.0, 0.0, 0.0], atol=1e-3)
    assert traj.ik_converged
    assert traj.q.shape == (traj.t.size, 19)


def test_constraints_hold_at_every_tick_checked_with_pinocchio(forward_step, robot):
    """Soles on their plans, waist upright with zero yaw, CoM on the plan: verified by Pinocchio itself."""
    traj = forward_step
    model, data = robot.model, robot.model.createData()
    base = model.getFrameId("base_link")
    for k in range(traj.t.size):
        q = traj.q[k]
        pin.framesForwardKinematics(model, data, q)
        for frame, target in (
            (robot.left_sole_frame, traj.left_sole_planned[k]),
            (robot.right_sole_frame, traj.right_sole_planned[k]),
        ):
            np.testing.assert_allclose(data.oMf[frame].translation, target, atol=1e-9)
            np.testing.assert_allclose(data.oMf[frame].rotation, np.eye(3), atol=1e-9)
        np.testing.assert_allclose(data.oMf[base].rotation, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(pin.centerOfMass(model, data, q), traj.com_planned[k], atol=1e-6)


def test_com_constant_height_and_ends_at_rest_over_the_middle_of_the_feet(forward_step, robot):
    traj = forward_step
    np.testing.assert_allclose(traj.com_planned[:, 2], robot.com_height)
    middle = np.array([0.1, 0.085])
    assert np.linalg.norm(traj.com[-1, :2] - middle) < 2e-3
    assert np.linalg.norm(traj.com_velocity_planned[-1]) < 5e-3
    # Starts at rest over the middle of the initial feet.
    np.testing.assert_allclose(traj.com[0, :2], [0.0, 0.085], atol=1e-6)
    np.testing.assert_array_equal(traj.com_velocity_planned[0], 0.0)


def test_swing_sole_moves_smoothly_and_support_sole_stays(forward_step):
    traj = forward_step
    dt = traj.params.control_period
    v = np.gradient(traj.left_sole, dt, axis=0)
    a = np.gradient(v, dt, axis=0)
    swing = traj.phase == Phase.SWING
    near = swing | np.roll(swing, 1) | np.roll(swing, -1)
    assert np.abs(v[~near]).max() < 1e-9  # at rest before lift-off and after touch-down
    assert np.abs(v[near & ~swing]).max() < 1e-3  # and nearly so on the ticks next to them (O(dt^2))
    # Acceleration has no jump: consecutive differences are bounded by (max jerk) * dt, the max jerk of the
    # profiles being at lift-off: 384 h / T_ss^3 vertically (64 s^3 (1-s)^3), 60 d / T_ss^3 horizontally.
    t_ss = traj.params.single_support
    max_jerk = max(384 * 0.07, 60 * 0.2) / t_ss**3
    assert np.abs(np.diff(a, axis=0)).max() < 1.05 * max_jerk * dt
    assert traj.left_sole[:, 2].max() == pytest.approx(0.07, abs=1e-4)
    np.testing.assert_allclose(traj.right_sole, 0.0, atol=1e-12)


def test_zmp_tracking_error_is_reported_and_small(forward_step):
    assert 0 < forward_step.max_zmp_tracking_error < 0.01
    steady = forward_step.phase == Phase.SWING
    assert np.abs(forward_step.zmp_planned[steady]).max() < 5e-3  # on the support sole while it swings


@pytest.mark.parametrize("step", [[0.0, 0.17, 0.275, 0.17], [0.0, 0.17, 0.25, 0.23]])
def test_reachable_steps_converge_to_the_reported_tolerance(step):
    """Regression: the CoM loop stopped on the per-axis error while the residual is the norm (1.015e-6 > 1e-6)."""
    traj = walk_step(step)
    assert traj.ik_converged
    assert traj.com_error.max() <= traj.params.ik_tolerance


def test_deterministic():
    a, b = walk_step(FORWARD_20CM), walk_step(FORWARD_20CM)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.ik_residual, b.ik_residual)


def test_waist_tracking_keeps_the_waist_com_offset(robot):
    traj = walk_step(FORWARD_20CM, GaitParams(com_tracking="waist"))
    offset = traj.q[:, :3] - traj.com_planned
    np.testing.assert_allclose(offset, np.broadcast_to(-robot.base_to_com, offset.shape), atol=1e-12)
    assert traj.ik_iterations == 0
    # The legs move mass around: the whole-body CoM leaves the plan by millimetres, and this is reported.
    assert 1e-4 < traj.com_error.max() < 0.05
    assert traj.ik_converged  # soles exact; the CoM deviation is reported separately in this mode


def test_unreachable_step_is_walked_and_reported():
    traj = walk_step([0.0, 0.17, 1.0, 0.17])
    assert not traj.ik_converged
    assert traj.overreach[:, 0].max() > 0.2  # a 1 m step cannot be reached by a 0.7 m leg from a 0.6 m waist
    assert np.all(np.isfinite(traj.q))
    # Where the left leg cannot reach, the reported sole miss equals the overreach; the right leg is exact.
    far = traj.overreach[:, 0] > 1e-3
    np.testing.assert_allclose(traj.sole_position_error[far, 0], traj.overreach[far, 0], rtol=0.05)


@pytest.mark.parametrize(
    "bad, message",
    [
        ([0.0, 0.17, 0.2], "4 coordinates"),
        ([0.0, np.nan, 0.2, 0.17], "non-finite y_s"),
        ([0.0, 0.17, np.inf, 0.17], "non-finite x_e"),
        ([[0, 0.17, 0.2, 0.17], [0, 0.17, 0.2, 0.17]], "one step"),
        ("abcd", "numbers"),
        ([0.0, 0.17, 1e10, 0.17], "x_e = 1e\\+10 m: a step's positions are within 10 m"),
        ([0.0, -10.5, 0.0, 0.0, 0.17, 0.0], "y_s = -10.5 m"),  # a turning step: its positions, not its yaws
    ],
)
def test_bad_input_raises_value_error(bad, message):
    with pytest.raises(ValueError, match=message):
        walk_step(bad)


def test_unknown_robot():
    with pytest.raises(ValueError, match="unknown robot"):
        walk_step(FORWARD_20CM, robot="nao")
