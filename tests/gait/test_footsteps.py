"""Footstep timing, ZMP reference and the smoothness of the swing trajectory."""

import numpy as np
import pytest

from pipeline.gait.footsteps import Phase, min_jerk, phase_boundaries, plan_step, swing_lift
from pipeline.params import GaitParams


def _derivatives(f, s, h=1e-4):
    return (f(s + h) - f(s - h)) / (2 * h), (f(s + h) - 2 * f(s) + f(s - h)) / h**2


@pytest.mark.parametrize("f", [min_jerk, swing_lift])
def test_profiles_start_and_end_with_zero_velocity_and_acceleration(f):
    # The profiles are held constant outside [0, 1]: central differences across the ends must vanish as
    # O(h^2) for the velocity and O(h) for the acceleration (a jump in either would give O(1) values).
    for s in (0.0, 1.0):
        v, a = _derivatives(f, s, h=1e-4)
        assert abs(v) < 1e-6 and abs(a) < 0.01
    # Exact polynomial derivatives in the interior are continuous: compare with the analytic ones.
    s = np.linspace(0.05, 0.95, 19)
    v, a = _derivatives(f, s)
    if f is min_jerk:
        np.testing.assert_allclose(v, 30 * s**2 * (1 - s) ** 2, atol=1e-6)
        np.testing.assert_allclose(a, 60 * s * (1 - s) * (1 - 2 * s), atol=1e-4)
    else:
        np.testing.assert_allclose(v, 192 * (s * (1 - s)) ** 2 * (1 - 2 * s), atol=1e-6)


def test_profile_values():
    assert min_jerk(np.array([0.0, 0.5, 1.0])).tolist() == [0.0, 0.5, 1.0]
    assert swing_lift(np.array([0.0, 0.5, 1.0])).tolist() == [0.0, 1.0, 0.0]


def test_phases_and_zmp_reference():
    p = GaitParams()
    plan = plan_step(np.array([0.05, 0.17, 0.25, 0.2]), p)
    bounds = phase_boundaries(p)
    assert plan.t[-1] == pytest.approx(p.duration)
    dt = p.control_period
    for ph, (t0, t1) in enumerate(zip(bounds[:-1], bounds[1:])):
        count = np.count_nonzero(plan.phase == ph)
        assert abs(count * dt - (t1 - t0)) <= dt + 1e-12, Phase(ph).name
    # ZMP: middle of the start feet, then the support sole during the swing, then the middle of the end feet.
    np.testing.assert_allclose(plan.zmp_ref[0], [0.025, 0.085])
    np.testing.assert_allclose(plan.zmp_ref[plan.phase == Phase.SWING], 0.0, atol=1e-12)
    np.testing.assert_allclose(plan.zmp_ref[-1], [0.125, 0.1])
    assert np.max(np.abs(np.diff(plan.zmp_ref, axis=0))) <= 0.2 * dt / p.double_support + 1e-12  # continuous ramps
    # Swing sole: still outside the swing, at the apex height mid-swing, lands where asked.
    before = plan.left_sole[plan.phase < Phase.SWING]
    np.testing.assert_allclose(before, np.broadcast_to([0.05, 0.17, 0.0], before.shape))
    np.testing.assert_allclose(plan.left_sole[-1], [0.25, 0.2, 0.0])
    assert plan.left_sole[:, 2].max() == pytest.approx(p.swing_height, abs=1e-4)
    np.testing.assert_array_equal(plan.right_sole, 0.0)


def test_relative_step_of_world_poses_and_its_mirror_for_the_right_foot():
    from pipeline.gait.footsteps import relative_step

    # independent: poses as complex numbers, the support frame's inverse applied by a division
    support, start, landing = (1.0, 2.0, 0.5), (0.8, 2.3, 0.4), (1.1, 2.4, 0.9)
    z0 = complex(*support[:2])
    expected = []
    for x, y, yaw in (start, landing):
        rel = (complex(x, y) - z0) / np.exp(1j * support[2])
        expected += [rel.real, rel.imag, yaw - support[2]]
    np.testing.assert_allclose(relative_step(support, start, landing), expected, atol=1e-15)
    # the right foot swinging from the left one: the mirror image of the same geometry
    mirrored = [(x, -y, -yaw) for x, y, yaw in (support, start, landing)]
    np.testing.assert_allclose(relative_step(*mirrored, swing="right"), expected, atol=1e-15)
    # yaws wrap: a landing turned by 2 pi more is the same step
    turned = (landing[0], landing[1], landing[2] + 2 * np.pi)
    np.testing.assert_allclose(relative_step(support, start, turned), expected, atol=1e-12)
    with pytest.raises(ValueError, match="swing"):
        relative_step(support, start, landing, swing="middle")


def test_world_pose_places_a_relative_pose_and_inverts_relative_step():
    from pipeline.gait.footsteps import relative_step, world_pose

    # independent: the support frame applied as a complex multiplication
    support, relative = (1.0, 2.0, 0.5), (0.1, 0.25, 0.3)
    z = complex(*support[:2]) + complex(*relative[:2]) * np.exp(1j * support[2])
    np.testing.assert_allclose(world_pose(support, relative), [z.real, z.imag, 0.8], atol=1e-15)
    # the right foot: the mirror image (the support's own pose mirrored too)
    mirrored = world_pose((1.0, -2.0, -0.5), relative, swing="right")
    np.testing.assert_allclose(mirrored, [z.real, -z.imag, -0.8], atol=1e-15)
    start, landing = (0.8, 2.3, 0.4), (1.1, 2.4, 3.0)
    for swing in ("left", "right"):
        step = relative_step(support, start, landing, swing=swing)
        np.testing.assert_allclose(world_pose(support, step[3:], swing=swing), landing, atol=1e-12)
    assert world_pose(support, (0.0, 0.0, 3.0))[2] < -np.pi + 0.5  # 3.5 rad wraps to 3.5 - 2 pi
    for bad in ((0.0, 0.0), (np.nan, 0.0, 0.0)):
        with pytest.raises(ValueError, match="finite poses"):
            world_pose(support, bad)
