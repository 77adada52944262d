"""Step features: each value from its geometric definition, computed here independently."""

import math

import numpy as np
import pytest

from pipeline.model.features import N_FEATURES, NAMES, step_features


def test_features_of_a_hand_made_step():
    # start (0.1, 0.2), landing (-0.2, 0.3), hip offset 0.1
    row = dict(zip(NAMES, step_features([0.1, 0.2, -0.2, 0.3], 0.1)[0]))
    assert row["dx"] == pytest.approx(-0.3) and row["dy"] == pytest.approx(0.1)
    assert row["mid_x"] == pytest.approx(-0.05) and row["mid_y"] == pytest.approx(0.25)
    assert row["landing_radius"] == pytest.approx(math.sqrt(0.04 + 0.09))
    assert row["length"] == pytest.approx(math.sqrt(0.09 + 0.01))
    assert row["landing_to_hip1"] == pytest.approx(math.sqrt(0.04 + 0.04))  # (-0.2, 0.3) to (0, 0.1)
    assert row["start_to_hip1.5"] == pytest.approx(math.sqrt(0.01 + 0.05 ** 2))  # (0.1, 0.2) to (0, 0.15)
    assert row["min_y"] == pytest.approx(0.2)
    # the path from (0.1, 0.2) to (-0.2, 0.3): closest point to the origin from the line's normal direction
    d = np.array([-0.3, 0.1])
    t = np.clip(-np.dot([0.1, 0.2], d) / np.dot(d, d), 0, 1)
    assert row["path_to_support"] == pytest.approx(np.linalg.norm(np.array([0.1, 0.2]) + t * d))


def test_a_path_through_the_support_foot_is_at_distance_zero_and_a_point_step_at_its_radius():
    f = step_features([[-0.2, 0.0, 0.2, 0.0], [0.3, 0.4, 0.3, 0.4]], 0.085)
    assert f.shape == (2, N_FEATURES) and len(NAMES) == N_FEATURES
    assert f[0, NAMES.index("path_to_support")] == pytest.approx(0.0, abs=1e-15)
    assert f[1, NAMES.index("path_to_support")] == pytest.approx(0.5)  # zero-length step: the point's radius


@pytest.mark.parametrize("bad", [np.zeros((3, 3)), np.zeros(5)])
def test_wrong_shapes_are_refused(bad):
    with pytest.raises(ValueError, match="steps must be"):
        step_features(bad, 0.085)


def test_hip_offset_must_be_a_positive_length():
    with pytest.raises(ValueError, match="hip_offset"):
        step_features(np.zeros((1, 4)), 0.0)


def test_the_default_hip_offset_is_talos_pelvis_to_hip_distance():
    from pipeline.params import ModelParams
    from pipeline.robot.model import load_robot

    robot = load_robot("talos")
    assert ModelParams().hip_offset == pytest.approx(robot.left.hip[1], abs=1e-4)
    assert ModelParams().hip_offset == pytest.approx(-robot.right.hip[1], abs=1e-4)


def test_turning_features_are_the_position_features_then_the_turned_toe_and_heel():
    from pipeline.model.features import N_TURNING_FEATURES, SOLE_REACH, TURNING_NAMES

    step = np.array([0.05, 0.2, -0.3, 0.25, 0.15, 0.35])  # x_s, y_s, theta_s, x_e, y_e, theta_e
    turning = step_features(step, 0.085)[0]
    assert turning.shape == (N_TURNING_FEATURES,)
    np.testing.assert_array_equal(turning[:N_FEATURES], step_features(step[[0, 1, 3, 4]], 0.085)[0])
    row = dict(zip(TURNING_NAMES, turning[N_FEATURES:]))
    assert (row["theta_s"], row["theta_e"]) == (-0.3, 0.35) and row["dtheta"] == pytest.approx(0.65)
    for end, (x, y, yaw) in (("landing", step[3:]), ("start", step[:3])):
        toe = complex(x, y) + SOLE_REACH * np.exp(1j * yaw)  # independent: complex numbers
        heel = complex(x, y) - SOLE_REACH * np.exp(1j * yaw)
        for name, point in (("toe", toe), ("heel", heel)):
            assert row[f"{end}_{name}_x"] == pytest.approx(point.real, abs=1e-15)
            assert row[f"{end}_{name}_y"] == pytest.approx(point.imag, abs=1e-15)
            assert row[f"{end}_{name}_radius"] == pytest.approx(abs(point), abs=1e-15)


def test_radius_is_hypot_to_one_unit_in_the_last_place():
    # The features' sqrt(a^2 + b^2) against the standard library's hypot (the independent reference) on lengths of
    # the step box and on tiny and exact cases.
    import math

    from pipeline.model.features import radius

    rng = np.random.default_rng(8)
    pairs = np.concatenate([rng.uniform(-1.0, 1.0, (20000, 2)), rng.uniform(-1e-6, 1e-6, (2000, 2)),
                            [[0.0, 0.0], [3.0, 4.0], [-0.3, 0.4], [0.0, -0.25]]])
    ours = np.array([radius(a, b) for a, b in pairs])
    reference = np.array([math.hypot(a, b) for a, b in pairs])
    assert np.all(np.abs(ours - reference) <= np.spacing(reference))
    assert ours[-4:].tolist() == [0.0, 5.0, 0.5, 0.25]
