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


@pytest.fixture(scope="module")
def yaw_model():
    return release_model("talos_step_yaw")


def test_a_turning_step_is_corrected_in_position_and_yaw_toward_the_closest_accepted_nominal_landing(yaw_model):
    from pipeline.planner.correct import NOMINAL_TURNING_LANDINGS, yaw_length

    m = yaw_model
    # theory: the yaw counts the box's forward range over its yaw range, 0.9 m over 0.8 rad
    assert yaw_length(m) == pytest.approx(0.9 / 0.8)
    kept = np.array([0.0, 0.17, 0.0, 0.1, 0.2, 0.2])
    step, value, queries = correct_step(m, kept)
    assert np.array_equal(step, kept) and queries == 1 and value > m.conservative_threshold
    twist = np.array([0.0, 0.17, 0.0, 0.05, 0.2, 0.7])  # a 0.7 rad turn: outside the model's +-0.4 rad
    assert m.predict(twist) <= m.conservative_threshold
    step, value, queries = correct_step(m, twist)
    assert np.array_equal(step[:3], twist[:3]) and value > m.conservative_threshold and m.predict(step) == value
    assert 0.3 <= step[5] < 0.4  # turned as far as the model lets it, short of its frontier
    # the nominal landing it started from: the accepted one nearest in the weighted distance, computed here
    starts = np.tile(twist[:3], (len(NOMINAL_TURNING_LANDINGS), 1))
    ok = m.predict(np.c_[starts, NOMINAL_TURNING_LANDINGS]) > m.conservative_threshold
    gap = (NOMINAL_TURNING_LANDINGS - twist[3:]) * [1.0, 1.0, 0.9 / 0.8]
    distance = np.sqrt(np.sum(gap**2, axis=1))
    nominal = NOMINAL_TURNING_LANDINGS[np.flatnonzero(ok)[np.argmin(distance[ok])]]
    d, e = twist[3:] - nominal, step[3:] - nominal
    assert np.linalg.norm(np.cross(d, e)) < 1e-12 and 0 <= e @ d <= d @ d  # on the segment between them
    with pytest.raises(ValueError, match="6 numbers"):
        correct_step(m, kept[[0, 1, 3, 4]])
    with pytest.raises(ValueError, match="finite"):
        correct_step(m, np.r_[kept[:5], np.nan])
    with pytest.raises(ValueError, match=r"\(k, 3\)"):
        correct_step(m, kept, nominal_landings=np.zeros((3, 2)))


def test_the_turning_guided_walk_turns_executes_only_feasible_steps_and_keeps_the_zmp_in_turned_soles(yaw_model):
    times, velocity = guided_reference(turn=True)
    assert velocity.shape == (len(times), 3) and np.any(velocity[:, 2] > 0) and np.any(velocity[:, 2] < 0)
    result = guided_walk(yaw_model, velocity)
    yaw = result.plan.sole_yaw
    assert result.plan.steps.shape == (len(velocity), 6) and result.corrected.sum() >= 5
    assert yaw.max() > 1.0 and np.any(np.abs(result.desired_yaw - result.executed_yaw) > 0.1)  # turned, corrected
    # every relative yaw inside the model's box, and the kept steps landed where they were asked
    assert np.all(np.abs(result.plan.steps[:, [2, 5]]) <= 0.4)
    kept = ~result.corrected
    np.testing.assert_allclose(result.executed[kept], result.desired[kept], atol=1e-12)
    turn = (result.executed_yaw[kept] - result.desired_yaw[kept] + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(turn, 0.0, atol=1e-12)
    assert np.all(np.abs(result.desired_yaw) <= np.pi) and np.all(np.abs(result.executed_yaw) <= np.pi)
    f = check_plan(result.plan)  # the true f of every executed turning step, walked by the oracle
    assert np.all(f > 0), f
    walked = walk_plan(result.plan)
    assert walked.zmp_inside and walked.iterations.max() <= 2
    assert np.any(np.abs(walked.support.yaw) > 0.5)  # the LMPC's support rectangles turned with the soles


@pytest.mark.parametrize("rate", [1.7, 1.8, 3.0, -2.0])
def test_a_fast_hand_turns_the_robot_its_way(yaw_model, rate):
    """A hand turning faster than half a turn in two steps (1.785 rad/s) once read as a turn the other way."""
    result = guided_walk(yaw_model, np.tile([0.0, 0.0, rate], (6, 1)))
    heading = np.unwrap(np.angle(np.exp(1j * result.plan.sole_yaw).sum(axis=1)))  # the soles' mean yaw
    assert np.all(np.sign(np.diff(heading)[1:]) == np.sign(rate)) and abs(heading[-1]) > 1.0


def test_a_model_without_yaw_refuses_a_turning_reference(model):
    _, velocity = guided_reference(turn=True)
    with pytest.raises(ValueError, match="turning-step model"):
        guided_walk(model, velocity)
    with pytest.raises(ValueError, match="4 numbers"):
        correct_step(model, np.zeros(6))


@pytest.mark.parametrize("turning", [False, True])
def test_a_prepared_start_chooses_the_same_step_asking_only_the_bisection(model, yaw_model, turning):
    from pipeline.model.evaluator import value_one
    from pipeline.planner.correct import NOMINAL_TURNING_LANDINGS, PreparedStart, prepare_start

    m, landings = (yaw_model, NOMINAL_TURNING_LANDINGS) if turning else (model, NOMINAL_LANDINGS)
    h = m.dim // 2
    rng = np.random.default_rng(23)
    steps = m.lower + (m.upper - m.lower) * rng.random((60, m.dim))
    corrected = 0
    for step in steps:
        prepared = prepare_start(m, step[:h])
        assert isinstance(prepared, PreparedStart) and np.array_equal(prepared.start, step[:h])
        # the answers are the decision's own single queries (value_one), bit for bit
        points = np.c_[np.tile(step[:h], (len(landings), 1)), landings]
        assert np.array_equal(prepared.values, [value_one(x, *m.kernel) for x in points])
        try:
            plain = correct_step(m, step)
        except ValueError:  # no nominal landing accepted from this start: the prepared decision says so too
            with pytest.raises(ValueError, match="no nominal landing"):
                correct_step(m, step, prepared=prepared)
            continue
        ready = correct_step(m, step, prepared=prepared)
        assert np.array_equal(plain[0], ready[0]) and plain[1] == ready[1]
        if plain[2] == 1:
            assert ready[2] == 1
            continue
        corrected += 1
        # theory: the prepared decision asks the step, the bisection's halvings and the back-off; the plain one
        # also asks the nominal landings up to the first accepted (at least one); which are accepted is asked of
        # the model one step at a time (predict, its descent from the root)
        ok = np.array([m.predict(x) for x in points]) > m.conservative_threshold
        weight = np.r_[np.ones(h - 1), (m.upper[3] - m.lower[3]) / (m.upper[5] - m.lower[5]) if turning else 1.0]
        distance = np.sqrt(np.sum(((landings - step[h:]) * weight) ** 2, axis=1))
        pick = np.flatnonzero(ok)[np.argmin(distance[ok])]
        halvings = max(0, int(np.ceil(np.log2(distance[pick] / RESOLUTION))))
        assert ready[2] == 1 + halvings + 1
        nearer = np.sum((distance < distance[pick]) | ((distance == distance[pick]) & (np.arange(len(ok)) < pick)))
        assert plain[2] == ready[2] + nearer + 1
    assert corrected >= 10


def test_a_prepared_start_breaks_ties_as_the_nearest_first_order_and_keeps_the_settings(model):
    from pipeline.planner.correct import prepare_start

    far = np.array([0.0, 0.17, 1.0, 0.25])  # a 1 m stride: rejected
    # two accepted landings at the same distance from the desired one, exactly (dyadic coordinates)
    tie = np.array([[0.0, 0.1875], [0.0, 0.3125]])
    assert np.all(model.predict(np.c_[np.tile(far[:2], (2, 1)), tie]) > model.conservative_threshold)
    for landings in (tie, tie[::-1]):
        plain = correct_step(model, far, nominal_landings=landings)
        ready = correct_step(model, far, prepared=prepare_start(model, far[:2], nominal_landings=landings))
        assert np.array_equal(plain[0], ready[0]) and plain[1] == ready[1] and ready[2] == plain[2] - 1
        d, e = far[2:] - landings[0], ready[0][2:] - landings[0]  # on the segment from the first of the two
        assert abs(d[0] * e[1] - d[1] * e[0]) < 1e-12 and 0 <= e @ d <= d @ d
    prepared = prepare_start(model, far[:2])
    for kwargs in ({"resolution": 10.0}, {"backoff": 0.0}, {"resolution": 1e-300}, {"resolution": 0.002}):
        plain, ready = correct_step(model, far, **kwargs), correct_step(model, far, prepared=prepared, **kwargs)
        assert np.array_equal(plain[0], ready[0]) and plain[1] == ready[1] and ready[2] < plain[2]
    assert correct_step(model, far, prepared=prepared, resolution=10.0)[2] == 2  # no halving: step and back-off
    # the preparation keeps its own copy of the landings: changing the caller's array afterwards changes nothing
    landings = NOMINAL_LANDINGS.copy()
    kept = prepare_start(model, far[:2], nominal_landings=landings)
    landings[:] = 5.0
    assert np.array_equal(correct_step(model, far, prepared=kept)[0], correct_step(model, far)[0])
    with pytest.raises(ValueError, match="read-only"):
        kept.values[0] = 1.0


def test_a_prepared_start_is_refused_for_another_step_model_or_operating_point(model, yaw_model):
    from pipeline.planner.correct import prepare_start

    far = np.array([0.0, 0.17, 0.9, 0.17])
    prepared = prepare_start(model, far[:2])
    next_start = [0.0, np.nextafter(0.17, 1.0)]  # one ulp away: another start
    for kwargs, needle in (({"prepared": prepare_start(model, next_start)}, "swing start"),
                           ({"prepared": prepare_start(yaw_model, [0.0, 0.17, 0.0])}, "another model"),
                           ({"prepared": prepared, "conservative": False}, "operating point"),
                           ({"prepared": prepared, "nominal_landings": NOMINAL_LANDINGS}, "one or the other"),
                           ({"prepared": far}, "PreparedStart")):
        with pytest.raises(ValueError, match=needle):
            correct_step(model, far, **kwargs)
    for start, needle in (([0.0], "2 numbers"), ([0.0, np.inf], "finite"), (["a", "b"], "2 numbers"),
                          ([0.0, 0.17, 0.0], r"got shape \(3,\)")):
        with pytest.raises(ValueError, match=needle):
            prepare_start(model, start)
    with pytest.raises(ValueError, match=r"\(k, 2\)"):
        prepare_start(model, far[:2], nominal_landings=np.zeros((3, 3)))


def test_the_guided_walk_prepares_each_start_and_executes_the_same_steps(model):
    _, velocity = guided_reference()
    ready, plain = guided_walk(model, velocity), guided_walk(model, velocity, prepare=False)
    assert np.array_equal(ready.plan.steps, plain.plan.steps) and np.array_equal(ready.plan.f_hat, plain.plan.f_hat)
    assert np.all(ready.prepare_us > 0) and np.all(plain.prepare_us == 0)
    corrected = plain.corrected
    assert corrected.sum() >= 3 and np.all(ready.queries[corrected] < plain.queries[corrected])
    assert np.array_equal(ready.queries[~corrected], plain.queries[~corrected])
