"""The footstep planner on the shipped model: plans that reach the goal around obstacles, whose every step the
real oracle (walked here) finds feasible; clear refusals and "no plan" results."""

import numpy as np
import pytest

from pipeline.model import release_model
from pipeline.oracle.feasibility import evaluate
from pipeline.planner import Obstacle, PlannerParams, plan
from pipeline.planner.astar import _overlaps

OBSTACLES = [Obstacle(0.8, -0.4, 1.2, 0.3), Obstacle(1.8, -0.1, 2.2, 0.6)]


@pytest.fixture(scope="module")
def model():
    return release_model()


def test_a_plan_around_two_obstacles_is_walkable_by_the_real_oracle(model):
    p = plan(model, goal=(3.0, 0.085), obstacles=OBSTACLES)
    assert p.reached and p.reason == ""
    assert np.linalg.norm(p.feet[-1].mean(axis=0) - [3.0, 0.085]) <= 0.10
    assert len(p.swing) >= 3.0 / 0.25  # the midpoint moves at most ~0.3 m a step
    landings = np.array([p.feet[i + 1][s] for i, s in enumerate(p.swing)])
    assert not _overlaps(landings, PlannerParams(), OBSTACLES).any()
    # the feet alternate, and each step is the move the plan says, in the support sole's (mirrored) frame
    assert np.all(p.swing[1:] != p.swing[:-1])
    for i, s in enumerate(p.swing):
        support, side = p.feet[i][1 - s], (1.0 if s == 0 else -1.0)
        np.testing.assert_allclose(p.steps[i, :2], (p.feet[i][s] - support) * [1, side], atol=1e-12)
        np.testing.assert_allclose(p.steps[i, 2:], (p.feet[i + 1][s] - support) * [1, side], atol=1e-12)
    assert np.all(p.f_hat > model.conservative_threshold)
    f = evaluate(p.steps).f  # checked with the true f: every planned step is really feasible
    assert np.all(f > 0), f


def test_refusals_and_no_plan_results(model):
    with pytest.raises(ValueError, match="inside an obstacle"):
        plan(model, goal=(1.0, 0.0), obstacles=OBSTACLES)
    with pytest.raises(ValueError, match="xmin < xmax"):
        Obstacle(1.0, 0.0, 0.5, 1.0)
    walls = [Obstacle(1.5, -2.0, 3.5, -1.2), Obstacle(1.5, 1.2, 3.5, 2.0), Obstacle(1.5, -2.0, 1.9, 2.0),
             Obstacle(3.1, -2.0, 3.5, 2.0)]  # a closed room around the goal
    p = plan(model, goal=(2.5, 0.0), obstacles=walls)
    assert not p.reached and p.reason == "the goal is walled in: no way around the obstacles from the start"
    assert p.expansions == 0 and len(p.feet) == 1
    far = plan(model, goal=(3.0, 0.085), params=PlannerParams(max_expansions=3))
    assert not far.reached and far.reason == "node budget exhausted" and far.expansions == 3
    with pytest.raises(ValueError, match="covers at most 100 m"):
        plan(model, start=(1e6, 0.0), goal=(0.5, 0.085))
