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


def _previous_planner():
    """The Python search the compiled one replaced (session 9), kept in benchmarks/bench_planner.py."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_planner.py"
    spec = importlib.util.spec_from_file_location("bench_planner", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("case", ["two obstacles", "open ground", "budget of 3", "at the goal", "one wall"])
def test_the_compiled_search_finds_the_python_search_s_plan(model, case):
    goal, obstacles, params = {
        "two obstacles": ((3.0, 0.085), OBSTACLES, None),
        "open ground": ((1.5, -0.6), [], None),
        "budget of 3": ((3.0, 0.085), OBSTACLES, PlannerParams(max_expansions=3)),
        "at the goal": ((0.02, 0.085), [], None),
        "one wall": ((2.0, 0.0), [Obstacle(0.6, -1.0, 0.9, 0.5)], None),
    }[case]
    ours = plan(model, goal=goal, obstacles=obstacles, params=params)
    reference = _previous_planner().plan_python(model, goal=goal, obstacles=obstacles, params=params)
    assert (ours.reached, ours.reason, ours.expansions, ours.checks) == \
        (reference.reached, reference.reason, reference.expansions, reference.checks)
    np.testing.assert_array_equal(ours.feet, reference.feet)
    np.testing.assert_array_equal(ours.swing, reference.swing)
    np.testing.assert_array_equal(ours.f_hat, reference.f_hat)
    # a swing start is the state's own offset; the Python search reused the first state's of the same lattice cell
    np.testing.assert_allclose(ours.steps, reference.steps, rtol=0, atol=1e-12)
