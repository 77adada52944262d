"""The planner with the turning-step release: plans that turn the soles toward a goal yaw, whose every step is the
transition between the plan's world poses, clear of the obstacles, and feasible by the real oracle (walked here)."""

import json

import numpy as np
import pytest

from pipeline.gait.footsteps import relative_step
from pipeline.model import release_model
from pipeline.planner import Obstacle, PlannerParams, plan
from pipeline.planner.report import check_plan, write_plan_report
from pipeline.planner.search_turning import sole_overlaps
from pipeline.planner.walk import walk_plan

OBSTACLES = [Obstacle(0.8, -0.4, 1.2, 0.3), Obstacle(1.8, -0.1, 2.2, 0.6)]


@pytest.fixture(scope="module")
def model():
    return release_model("talos_step_yaw")


def _heading(yaws):
    """The stance's heading of sole yaws (2,): their mean the short way round, rad."""
    return float(np.angle(np.exp(1j * np.asarray(yaws)).sum()))


def _gap(a, b):
    """|a - b| the short way round, rad."""
    return abs((a - b + np.pi) % (2 * np.pi) - np.pi)


def _corners(x, y, yaw, sole):
    """(4,) complex corners of the sole rectangle (xmin, xmax, ymin, ymax) at the pose."""
    local = np.array([complex(sole[0], sole[2]), complex(sole[1], sole[2]), complex(sole[1], sole[3]),
                      complex(sole[0], sole[3])])
    return complex(x, y) + local * np.exp(1j * yaw)


def _polygons_overlap(a, b):
    """Two convex quadrilaterals (4,) complex overlap: a corner of one strictly inside the other, or two edges
    crossing (independent of the separating axis test)."""
    def inside(p, poly):
        cross = [((poly[(k + 1) % 4] - poly[k]).conjugate() * (p - poly[k])).imag for k in range(4)]
        return all(c > 0 for c in cross) or all(c < 0 for c in cross)

    def crosses(p, q, r, s):
        d = lambda a_, b_, c_: ((b_ - a_).conjugate() * (c_ - a_)).imag  # noqa: E731
        return d(p, q, r) * d(p, q, s) < 0 and d(r, s, p) * d(r, s, q) < 0

    if any(inside(p, b) for p in a) or any(inside(p, a) for p in b):
        return True
    return any(crosses(a[i], a[(i + 1) % 4], b[k], b[(k + 1) % 4]) for i in range(4) for k in range(4))


def test_the_turned_sole_overlap_test_agrees_with_polygon_intersection():
    rng = np.random.default_rng(160001)
    sole = np.array([-0.108, 0.097, -0.062, 0.062])
    agree = hits = 0
    for _ in range(3000):
        x, y, yaw = rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), rng.uniform(-np.pi, np.pi)
        lo = rng.uniform(-0.5, 0.3, 2)
        hi = lo + rng.uniform(0.02, 0.4, 2)
        obstacles = np.array([[lo[0]], [hi[0]], [lo[1]], [hi[1]]])
        box = np.array([complex(lo[0], lo[1]), complex(hi[0], lo[1]), complex(hi[0], hi[1]), complex(lo[0], hi[1])])
        expected = _polygons_overlap(_corners(x, y, yaw, sole), box)
        agree += sole_overlaps(x, y, yaw, sole, obstacles) == expected
        hits += expected
    assert agree == 3000 and 300 < hits < 2700  # both outcomes well represented


def test_a_turning_plan_reaches_the_goal_yaw_with_steps_the_real_oracle_finds_feasible(model):
    goal_yaw = np.pi / 2
    p = plan(model, goal=(1.0, 1.5), goal_yaw=goal_yaw)
    prm = PlannerParams()
    assert p.reached and p.steps.shape == (len(p.swing), 6)
    assert np.linalg.norm(p.feet[-1].mean(axis=0) - [1.0, 1.5]) <= prm.goal_tolerance
    assert _gap(_heading(p.sole_yaw[-1]), goal_yaw) <= prm.yaw_tolerance
    names = ("left", "right")
    for i, s in enumerate(p.swing):  # each step is the transition between the plan's world poses
        poses = [np.r_[p.feet[k][foot], p.sole_yaw[k][foot]] for k, foot in ((i, 1 - s), (i, s), (i + 1, s))]
        np.testing.assert_allclose(p.steps[i], relative_step(*poses, swing=names[s]), atol=1e-12)
        gap = _gap(p.sole_yaw[i + 1][s], p.sole_yaw[i][1 - s])
        assert gap <= prm.max_turn * prm.yaw_step + 1e-12  # within the lattice's turn
    assert np.all(p.f_hat > model.conservative_threshold)
    f = check_plan(p)
    assert np.all(f > 0), f
    walked = walk_plan(p)
    assert walked.zmp_inside and np.abs(walked.support.yaw).max() > 1.0


def test_a_turning_plan_around_obstacles_keeps_its_turned_soles_off_them(model):
    p = plan(model, goal=(3.0, 0.085), obstacles=OBSTACLES, goal_yaw=0.4)
    assert p.reached and _gap(_heading(p.sole_yaw[-1]), 0.4) <= PlannerParams().yaw_tolerance
    sole = (*PlannerParams().sole_x, *PlannerParams().sole_y)
    for i, s in enumerate(p.swing):
        outline = _corners(*p.feet[i + 1][s], p.sole_yaw[i + 1][s], sole)
        for ob in OBSTACLES:
            box = np.array([complex(ob.xmin, ob.ymin), complex(ob.xmax, ob.ymin), complex(ob.xmax, ob.ymax),
                            complex(ob.xmin, ob.ymax)])
            assert not _polygons_overlap(outline, box)
    # without a goal yaw the soles stay at yaw 0
    straight = plan(model, goal=(3.0, 0.085), obstacles=OBSTACLES)
    assert straight.reached and np.all(straight.sole_yaw == 0)


def test_turning_in_place_and_refusals(model):
    p = plan(model, goal=(0.0, 0.085), goal_yaw=np.pi)
    assert p.reached and _gap(_heading(p.sole_yaw[-1]), np.pi) <= PlannerParams().yaw_tolerance
    assert np.all(np.abs(p.steps[:, [2, 5]]) <= 0.3 + 1e-12)  # every relative yaw inside the lattice's turn
    with pytest.raises(ValueError, match="turning-step model"):
        plan(release_model(), goal=(1.0, 0.085), goal_yaw=0.5)
    with pytest.raises(ValueError, match="goal yaw"):
        plan(model, goal=(1.0, 0.085), goal_yaw=np.nan)
    with pytest.raises(ValueError, match="max_turn"):
        PlannerParams(max_turn=-1)
    with pytest.raises(ValueError, match="max_turn"):
        PlannerParams(max_turn=True)
    assert PlannerParams(max_turn=np.int64(1)).max_turn == 1
    with pytest.raises(ValueError, match="turns"):
        plan(model, goal=(1.0, 0.085), goal_yaw=0.5, params=PlannerParams(max_turn=0))
    # a goal yaw is an angle: 2 pi more is the same goal, and the plan's yaws are wrapped
    again = plan(model, goal=(0.0, 0.085), goal_yaw=3 * np.pi)
    np.testing.assert_array_equal(again.feet, p.feet)
    assert np.all(np.abs(again.sole_yaw) <= np.pi)
    assert again.goal_yaw == pytest.approx(-np.pi) and p.goal_yaw == pytest.approx(-np.pi)  # pi wraps to -pi


def test_the_plan_report_records_the_goal_yaw(model, tmp_path):
    turned = plan(model, goal=(0.0, 0.085), goal_yaw=0.5)
    write_plan_report(turned, tmp_path / "turned")
    assert json.loads((tmp_path / "turned" / "plan.json").read_text())["goal_yaw_rad"] == 0.5
    write_plan_report(plan(model, goal=(0.5, 0.085)), tmp_path / "straight")
    assert json.loads((tmp_path / "straight" / "plan.json").read_text())["goal_yaw_rad"] is None
