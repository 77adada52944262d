"""Online correction on the shipped model: kept when accepted, corrected onto the segment toward an accepted
nominal landing otherwise; the scripted hand-guided walk executes only steps the real oracle finds feasible."""

import numpy as np
import pytest

from pipeline.model import release_model
from pipeline.planner.correct import NOMINAL_LANDINGS, RESOLUTION, correct_step, guided_reference, guided_walk
from pipeline.planner.report import check_plan
from pipeline.planner.walk import walk_plan


@pytest.fixture(scope="module")
def model():
    return release_model()


def test_an_accepted_step_is_kept_and_a_rejected_one_moved_onto_the_segment(model):
    kept = np.array([0.0, 0.17, 0.2, 0.17])
    step, value, queries = correct_step(model, kept)
    assert np.array_equal(step, kept) and queries == 1 and value > model.conservative_threshold
    far = np.array([0.0, 0.17, 0.9, 0.17])  # a 0.9 m stride: rejected (out of reach)
    assert model.predict(far) <= model.conservative_threshold
    step, value, queries = correct_step(model, far)
    assert np.array_equal(step[:2], far[:2]) and value > model.conservative_threshold
    assert model.predict(step) == value
    # on the segment from the accepted nominal landing closest to the desired one
    ok = model.predict(np.c_[np.tile(far[:2], (len(NOMINAL_LANDINGS), 1)), NOMINAL_LANDINGS])
    distance = np.hypot(*(NOMINAL_LANDINGS - far[2:]).T)
    pick = np.flatnonzero(ok > model.conservative_threshold)[np.argmin(distance[ok > model.conservative_threshold])]
    nominal = NOMINAL_LANDINGS[pick]
    # asked: the step, the nominal landings nearer than the pick (all rejected) and the pick, the bisection's halvings
    # of the segment down to RESOLUTION and the back-off point
    nearer = np.sum((distance < distance[pick]) | ((distance == distance[pick]) & (np.arange(distance.size) < pick)))
    halvings = int(np.ceil(np.log2(np.linalg.norm(far[2:] - nominal) / RESOLUTION)))
    assert queries == 1 + nearer + 1 + halvings + 1 and nearer < len(NOMINAL_LANDINGS) - 1 and halvings >= 5
    d, e = far[2:] - nominal, step[2:] - nominal
    assert abs(d[0] * e[1] - d[1] * e[0]) < 1e-12 and 0 <= e @ d <= d @ d


def test_a_model_without_a_conservative_point_corrects_at_its_threshold(tmp_path):
    from pipeline.model.evaluator import Evaluator, write_evaluator

    arrays = {"split_dim": np.array([0]), "split_value": np.array([0.0]), "children": np.array([[-1, -1]]),
              "leaf_row": np.array([0]), "center": np.zeros((1, 4)), "inv_half_width": np.ones((1, 4)),
              "coef": np.r_[0.5, np.zeros(14)][None, :], "lower": -np.ones(4), "upper": np.ones(4)}
    write_evaluator(tmp_path / "m.npz", arrays, {"dim": 4, "threshold": 0.0, "variant": "lsq"})
    ev = Evaluator.load(tmp_path / "m.npz")  # f_hat = 0.5 everywhere in the box, no conservative threshold
    step = np.array([0.0, 0.17, 0.2, 0.17])
    assert np.array_equal(correct_step(ev, step)[0], step)  # accepted at the default threshold


def test_the_guided_walk_executes_only_feasible_steps_and_is_walked_with_the_zmp_inside(model):
    _, velocity = guided_reference()
    result = guided_walk(model, velocity)
    assert result.corrected.sum() >= 3 and len(result.plan.swing) == len(velocity)
    f = check_plan(result.plan)  # the true f of every executed step, walked by the oracle
    assert np.all(f > 0), f
    assert walk_plan(result.plan).zmp_inside


def test_absurd_requests_end_and_bad_settings_are_refused(model):
    from pipeline.planner.correct import MAX_HALVINGS

    for far in ([0.0, 0.17, 1e160, 0.17], [0.0, 0.17, 1e300, -1e300]):  # finite, but the segment is enormous
        step, value, queries = correct_step(model, np.array(far))
        assert value > model.conservative_threshold and queries <= 3 + len(NOMINAL_LANDINGS) + MAX_HALVINGS
    step, value, queries = correct_step(model, np.array([0.0, 0.17, 0.9, 0.17]), resolution=1e-300)
    assert value > model.conservative_threshold and queries <= 3 + len(NOMINAL_LANDINGS) + MAX_HALVINGS
    assert correct_step(model, np.array([0.0, 0.17, 0.9, 0.17]), resolution="0.01")[2] > 3  # converted, as params are
    for kwargs, needle in (({"resolution": np.nan}, "resolution"), ({"resolution": 0.0}, "resolution"),
                           ({"backoff": -0.01}, "backoff"), ({"nominal_landings": np.zeros((3, 4))}, "nominal"),
                           ({"nominal_landings": np.full((2, 2), np.nan)}, "nominal"),
                           ({"nominal_landings": np.zeros((0, 2))}, "nominal")):
        with pytest.raises(ValueError, match=needle):
            correct_step(model, np.array([0.0, 0.17, 0.9, 0.17]), **kwargs)
