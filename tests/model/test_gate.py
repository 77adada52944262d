"""The gated evaluator: certain boxes are right, exact leaves answer the classifier, the file round-trips."""

import numpy as np
import pytest

from pipeline.model.evaluator import Evaluator, EvaluatorFileError, write_evaluator
from pipeline.model.gate import gate

LOWER, UPPER = np.array([-0.45, -0.05, -0.45, -0.05]), np.array([0.45, 0.55, 0.45, 0.55])


def _teacher(x):  # log-odds of a ball of landings: steep but smooth, like a trained classifier's
    return 40.0 * (0.25 - np.hypot(x[:, 2], x[:, 3] - 0.2))


def test_certain_boxes_agree_with_the_teacher_and_the_uncertain_band_is_small():
    lo, hi = np.array([-0.45, -0.05]), np.array([0.45, 0.55])

    def teacher(x):  # log-odds 200 * (margin in m): the band |s| < 1 is 1 cm thick around a circle of radius 0.25
        return 200.0 * (0.25 - np.hypot(x[:, 0], x[:, 1] - 0.2))

    tree = gate(teacher, lo, hi, probes=64, exact_volume=0.06, max_leaves=20000, min_depth=4)
    band = 2 * np.pi * 0.25 * 0.01 / (0.9 * 0.6)
    assert band * 0.9 <= tree.exact_volume <= 0.06
    x = np.random.default_rng(5).uniform(lo, hi, (20000, 2))
    from pipeline.model.leaf_models import locate

    leaf = tree.leaf_row[locate(tree.split_dim, tree.split_value, tree.children, x)]
    certain = ~tree.exact[leaf]
    assert np.mean(certain) > 0.9
    wrong = np.sign(tree.coef[leaf[certain], 0]) != np.sign(teacher(x[certain]))
    # A certain box whose 64 probes all agree can still hide a sliver of the other sign: by the rule of three at most
    # 3 / 64 of it (95 %), and only the boxes touching the band are at risk (a few % of the volume): < 0.1 % overall.
    assert np.mean(wrong) < 1e-3


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="exact_volume"):
        gate(_teacher, LOWER, UPPER, exact_volume=-1)
    with pytest.raises(ValueError, match="probes"):
        gate(_teacher, LOWER, UPPER, probes=0)


@pytest.fixture(scope="module")
def gated_file(tmp_path_factory):
    from pipeline.model.classifier import StepClassifier

    x = np.random.default_rng(0).uniform(LOWER, UPPER, (3000, 4))
    clf = StepClassifier(0.085, max_iter=30, max_leaf_nodes=15).fit(x, 0.25 - np.hypot(x[:, 2], x[:, 3] - 0.2))
    tree = gate(clf.decision_function, LOWER, UPPER, probes=64, exact_volume=0.1, max_leaves=4000, min_depth=4,
                anchors=x)
    ens = clf.ensemble()
    path = tmp_path_factory.mktemp("gated") / "m.npz"
    write_evaluator(path, tree.arrays() | ens.arrays() | {"lower": LOWER, "upper": UPPER},
                    {"dim": 4, "threshold": 0.0, "ensemble_baseline": ens.baseline, "hip_offset": 0.085,
                     "clip": 3.0})
    return path, clf, tree


def test_exact_leaves_answer_the_clipped_classifier(gated_file):
    path, clf, tree = gated_file
    ev = Evaluator.load(path)
    x = np.random.default_rng(6).uniform(LOWER, UPPER, (20000, 4))
    from pipeline.model.leaf_models import locate

    exact = tree.exact[tree.leaf_row[locate(tree.split_dim, tree.split_value, tree.children, x)]]
    assert exact.any() and not exact.all()
    np.testing.assert_allclose(ev.predict(x[exact]), np.clip(clf.decision_function(x[exact]), -3, 3), atol=1e-12)
    assert np.mean(ev.feasible(x) == (clf.decision_function(x) > 0)) > 0.999
    one = x[np.flatnonzero(exact)[0]]
    assert ev.predict(one) == pytest.approx(np.clip(clf.decision_function(one[None])[0], -3, 3), abs=1e-12)


def test_a_corrupted_ensemble_is_refused_at_load(gated_file, tmp_path):
    path, _, _ = gated_file
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files if k not in ("header", "checksum")}
        import json

        header = json.loads(npz["header"].tobytes())
    arrays["ens_feature"] = arrays["ens_feature"].copy()
    arrays["ens_feature"][arrays["ens_left"] >= 0] = 99
    bad = tmp_path / "bad.npz"
    write_evaluator(bad, arrays, header)  # a valid checksum over a bad table
    with pytest.raises(EvaluatorFileError, match="feature index"):
        Evaluator.load(bad)


def test_every_single_byte_flip_of_a_model_file_is_refused_or_harmless(tmp_path):
    """#13: a damaged file never loads as another model and never fails with anything but EvaluatorFileError."""
    from pipeline.model.classifier import StepClassifier

    x = np.random.default_rng(1).uniform(LOWER, UPPER, (400, 4))
    clf = StepClassifier(0.085, max_iter=2, max_leaf_nodes=3).fit(x, 0.25 - np.hypot(x[:, 2], x[:, 3] - 0.2))
    tree = gate(clf.decision_function, LOWER, UPPER, probes=8, exact_volume=0.3, max_leaves=24, min_depth=2)
    ens = clf.ensemble()
    path = tmp_path / "small.npz"
    write_evaluator(path, tree.arrays() | ens.arrays() | {"lower": LOWER, "upper": UPPER},
                    {"dim": 4, "threshold": 0.0, "ensemble_baseline": ens.baseline, "hip_offset": 0.085, "clip": 3.0})
    good = path.read_bytes()
    reference = Evaluator.load(path)
    assert reference.arrays()["leaf_exact"].any()  # the flips reach an ensemble too
    probe = np.random.default_rng(2).uniform(LOWER, UPPER, (256, 4))
    expected = reference.predict(probe)
    damaged = tmp_path / "damaged.npz"
    loaded = 0
    for i in range(len(good)):
        data = bytearray(good)
        data[i] ^= 0xFF
        damaged.write_bytes(bytes(data))
        try:
            ev = Evaluator.load(damaged)
        except EvaluatorFileError:
            continue
        loaded += 1  # a byte no reader looks at (zip timestamps, local-header copies of the directory): same model
        assert ev.checksum == reference.checksum, i
        np.testing.assert_array_equal(ev.predict(probe), expected)
    assert loaded < len(good) // 2  # every flip of the data, the header or the checksum is refused
