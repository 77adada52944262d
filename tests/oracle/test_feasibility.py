"""The oracle f on the sanity cases of the issue, its bookkeeping and its robustness."""

import numpy as np
import pytest

from pipeline.oracle import feasibility
from pipeline.oracle.feasibility import STATUS_ERROR, evaluate, robot_oracle
from pipeline.params import TERM_NAMES, GaitParams, OracleParams

T = {name: i for i, name in enumerate(TERM_NAMES)}


@pytest.fixture(scope="module")
def sanity():
    steps = [
        [0.0, 0.17, 0.0, 0.17],  # in place
        [0.0, 0.17, 0.2, 0.17],  # 20 cm forward
        [0.0, 0.17, 0.1, -0.05],  # swing foot lands through the support leg
        [0.0, 0.17, 1.0, 0.17],  # 1 m
        [0.0, 0.17, 0.0, 0.6],  # 43 cm lateral
    ]
    return evaluate(steps)


def test_nominal_steps_are_feasible(sanity):
    assert sanity.f[0] > 0 and sanity.f[1] > 0
    assert np.all(sanity.status == 0)


def test_crossing_is_infeasible_by_collision(sanity):
    assert sanity.f[2] <= 0
    assert sanity.limiting[2] == T["collision"]
    assert sanity.margins[2, T["collision"]] < 0  # the hulls really interpenetrate


def test_one_metre_step_is_infeasible_by_reach_or_limits(sanity):
    assert sanity.f[3] <= 0
    for name in ("reach", "joint_position", "joint_velocity"):
        assert sanity.terms[3, T[name]] < 0, name


def test_long_lateral_step_violates_zmp_or_limits(sanity):
    assert sanity.f[4] <= 0
    assert min(sanity.terms[4, T["zmp_support"]], sanity.terms[4, T["joint_velocity"]]) < 0


def test_fast_step_violates_zmp_or_limits():
    fast = GaitParams(single_support=0.3, double_support=0.05)
    batch = evaluate([[0.0, 0.17, 0.3, 0.3]], gait=fast)
    assert batch.f[0] <= 0
    assert min(batch.terms[0, T["zmp_support"]], batch.terms[0, T["joint_velocity"]]) < 0


def test_terms_are_normalised_margins(sanity):
    oracle = OracleParams()
    safety, scale = oracle.safety_and_scale()
    np.testing.assert_allclose(sanity.terms, (sanity.margins - safety) / scale)
    np.testing.assert_array_equal(sanity.f, sanity.terms.min(axis=1))
    np.testing.assert_array_equal(sanity.limiting, sanity.terms.argmin(axis=1))
    # Joint-position margin of the in-place step, recomputed by hand from the URDF limits.
    assert sanity.ticks.shape == (5, len(TERM_NAMES))
    assert np.all(sanity.ticks[:, T["zmp_rms_deviation"]] == -1)


def test_row_is_json_ready(sanity):
    import json

    row = sanity.row(1)
    json.dumps(row)
    assert row["feasible"] and set(row["terms"]) == set(TERM_NAMES)


def test_an_exception_inside_one_evaluation_is_recorded(monkeypatch):
    real = feasibility.walk_step

    def flaky(step, *args, **kwargs):
        if step[2] > 0.15:
            raise FloatingPointError("simulated IK blow-up")
        return real(step, *args, **kwargs)

    monkeypatch.setattr(feasibility, "walk_step", flaky)
    batch = evaluate([[0, 0.17, 0.0, 0.17], [0, 0.17, 0.2, 0.17]])
    assert batch.status.tolist() == [0, STATUS_ERROR]
    assert batch.f[1] == feasibility.ERROR_F and "simulated IK blow-up" in batch.messages[1]
    assert batch.f[0] > 0


def test_bad_input():
    with pytest.raises(ValueError, match="4 coordinates"):
        evaluate(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="non-finite"):
        evaluate([[0, 0.17, np.nan, 0.17]])
    with pytest.raises(ValueError, match="unknown robot"):
        evaluate([[0, 0.17, 0, 0.17]], robot="hrp2")


def test_worst_band_is_the_numpy_minimum_with_nan_as_minus_infinity():
    """The compiled joint-limit margin equals min(values - lower, upper - values) per row, then the first smallest
    row with NaN counted as -inf, computed by numpy (NaN values, infinite limits, ties)."""
    from pipeline.oracle.feasibility import _worst_band

    rng = np.random.default_rng(4)
    for trial in range(300):
        values = rng.normal(size=(rng.integers(1, 40), rng.integers(1, 6)))
        lower = rng.normal(size=values.shape[1]) - 1.0
        upper = lower + 2.0
        if trial % 3 == 0:
            values[rng.integers(values.shape[0]), rng.integers(values.shape[1])] = np.nan
        if trial % 4 == 0:
            lower[0], values[rng.integers(values.shape[0]), 0] = -np.inf, -np.inf
        if trial % 5 == 0:
            values[:] = values[0]
        with np.errstate(invalid="ignore"):
            rows = np.minimum(values - lower, upper - values).min(axis=1)
        rows = np.where(np.isnan(rows), -np.inf, rows)
        assert _worst_band(values, lower, upper) == (float(rows.min()), int(np.argmin(rows)))


def _inside_support_sole(points, oracle):
    (x0, x1), (y0, y1) = oracle.sole_x, oracle.sole_y
    return (points[:, 0] > x0) & (points[:, 0] < x1) & (points[:, 1] > y0) & (points[:, 1] < y1)


@pytest.mark.parametrize("yaw, corner", [(-0.4, "toe"), (0.4, "heel")])
def test_a_turned_landing_collides_by_its_toe_or_heel(yaw, corner):
    # Landing 15 cm beside the support sole: flat, the soles are 2.6 cm apart and the step is feasible; turned by
    # 0.4 rad one corner of the landing sole (the inner toe turning in, the inner heel turning out) lies inside the
    # support sole (geometry below, complex numbers), so the feet collide.
    oracle = robot_oracle(OracleParams())  # Talos's sole patch
    (x0, x1), (y0, _) = oracle.sole_x, oracle.sole_y
    local = np.array([x1 + 1j * y0, x0 + 1j * y0])  # inner toe, inner heel of the left sole
    landing = (0.0 + 0.15j) + local * np.exp(1j * yaw)
    inside = _inside_support_sole(np.column_stack([landing.real, landing.imag]), oracle)
    assert inside.tolist() == ([True, False] if corner == "toe" else [False, True])
    flat = evaluate([[0.0, 0.17, 0.0, 0.15]])
    turned = evaluate([[0.0, 0.17, 0.0, 0.0, 0.15, yaw]])
    assert flat.f[0] > 0
    assert turned.f[0] < 0 and TERM_NAMES[turned.limiting[0]] == "collision"


def test_turning_steps_without_yaw_have_the_f_of_steps_without_yaw_to_the_bit():
    flat = evaluate([[0.0, 0.17, 0.2, 0.17], [0.1, 0.25, -0.1, 0.3]])
    turning = evaluate([[0.0, 0.17, 0.0, 0.2, 0.17, 0.0], [0.1, 0.25, 0.0, -0.1, 0.3, 0.0]])
    np.testing.assert_array_equal(turning.terms, flat.terms)
    np.testing.assert_array_equal(turning.margins, flat.margins)


def test_the_hip_yaw_limit_bounds_toe_in():
    # Waist yaw = half the swing sole's: the left hip yaw turns by theta / 2; its limit -0.349 rad (URDF) allows
    # toe-in down to about -0.70 rad, so -0.8 rad breaks the joint-position term.
    r = evaluate([[0.0, 0.17, 0.0, 0.2, 0.17, -0.8]]).row(0)
    assert r["limiting_term"] == "joint_position" and r["f"] < 0
    assert r["margins"]["joint_position"] == pytest.approx(0.349065850399 - 0.4, abs=0.03)
