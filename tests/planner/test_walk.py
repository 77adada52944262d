"""A footstep plan walked by the LMPC with PLDP in the loop: the ZMP stays in the support at every sample."""

import numpy as np
import pytest

from pipeline.model import release_model
from pipeline.mpc.lmpc import footprint_plan
from pipeline.params import LMPCParams
from pipeline.planner import Obstacle, plan
from pipeline.planner.walk import walk_plan


def test_footprint_plan_rectangles_and_times():
    feet = np.array([[[0.0, 0.17], [0.0, 0.0]], [[0.2, 0.17], [0.0, 0.0]], [[0.2, 0.17], [0.4, 0.0]]])
    prm = LMPCParams()
    sp = footprint_plan(feet, np.array([0, 1]), prm, single_support=0.7, double_support=0.1, stand=1.0)
    np.testing.assert_allclose(sp.start, [-1.0, 1.05, 1.85, 2.65])  # support switches mid double support
    np.testing.assert_allclose(sp.center[1], [0.0, 0.0])  # the right sole holds while the left swings
    np.testing.assert_allclose(sp.center[2], [0.2, 0.17])
    np.testing.assert_allclose(sp.half_size[0], [0.1, 0.17 / 2 + 0.05])  # both soles side by side
    np.testing.assert_allclose(sp.center[3], [0.3, 0.085])  # final stance: soles at (0.2, 0.17) and (0.4, 0)
    np.testing.assert_allclose(sp.half_size[3], [0.2, 0.17 / 2 + 0.05])
    np.testing.assert_allclose(sp.velocity[1], [0.1 / 0.8, 0.0])  # the midpoint moves 0.1 m in a step


def test_footprint_plan_turns_the_rectangles_with_the_soles():
    feet = np.array([[[0.0, 0.17], [0.0, 0.0]], [[0.1, 0.2], [0.0, 0.0]]])
    yaw = np.array([[0.0, 0.0], [0.4, 0.0]])
    prm = LMPCParams()
    sp = footprint_plan(feet, np.array([0]), prm, yaw=yaw)
    assert sp.yaw[1] == 0.0 and sp.yaw[2] == pytest.approx(0.2)  # single support: the right sole; then the mean
    # independent: the soles' corners as complex numbers, seen from the final rectangle's frame
    half = complex(prm.foot_length / 2, prm.foot_width / 2)
    corners = [complex(*p) + c * np.exp(1j * t) for p, t in zip(feet[1], yaw[1])
               for c in (half, half.conjugate(), -half, -half.conjugate())]
    local = (np.array(corners) - complex(*sp.center[2])) * np.exp(-1j * sp.yaw[2])
    for axis, values in enumerate((local.real, local.imag)):
        assert np.max(np.abs(values)) == pytest.approx(sp.half_size[2][axis], abs=1e-12)  # tight on both sides
        assert np.max(values) == pytest.approx(-np.min(values), abs=1e-12)  # and centred
    with pytest.raises(ValueError, match="yaw"):
        footprint_plan(feet, np.array([0]), prm, yaw=np.zeros(3))


def test_a_plan_around_obstacles_is_walked_with_the_zmp_inside_every_support():
    p = plan(release_model(), goal=(2.0, 0.085), obstacles=[Obstacle(0.8, -0.4, 1.2, 0.3)])
    assert p.reached
    w = walk_plan(p)
    assert w.zmp_inside and w.iterations.max() <= 2 and w.time.size > 100
    np.testing.assert_allclose(w.com[-1], p.feet[-1].mean(axis=0), atol=0.02)  # at rest over the final stance
    exact = walk_plan(p, max_iter=None)
    assert exact.zmp_inside and np.max(np.abs(exact.com - w.com)) < 0.005  # 2 iterations stay near the exact walk
