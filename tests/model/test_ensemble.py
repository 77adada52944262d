"""The compiled boosted trees answer what scikit-learn answers (the independent reference), and bad tables fail."""

import dataclasses

import numpy as np
import pytest

from pipeline.model.classifier import StepClassifier
from pipeline.model.ensemble import BLOCK, decision_block, decision_function, self_looping
from pipeline.model.features import step_features

LOWER, UPPER = np.array([-0.45, -0.05, -0.45, -0.05]), np.array([0.45, 0.55, 0.45, 0.55])


def _disc(x):  # feasible inside a disc of landings around the swing hip, minus a collision band near y = 0
    return np.minimum(0.3 - np.hypot(x[:, 2], x[:, 3] - 0.1), x[:, 3] - 0.05)


@pytest.fixture(scope="module")
def fitted():
    x = np.random.default_rng(0).uniform(LOWER, UPPER, (3000, 4))
    return StepClassifier(0.085, max_iter=40, max_leaf_nodes=15).fit(x, _disc(x))


def test_compiled_trees_equal_scikit_learn(fitted):
    x = np.random.default_rng(1).uniform(LOWER, UPPER, (5000, 4))
    ours = decision_function(fitted.ensemble(), step_features(x, 0.085))
    np.testing.assert_allclose(ours, fitted.decision_function(x), rtol=0, atol=1e-12)


@pytest.mark.parametrize("count", [1, 3, BLOCK])
def test_blocked_descent_equals_scikit_learn(fitted, count):
    # The evaluator's kernel: BLOCK feature vectors through each tree at once, a fixed number of steps per tree.
    x = np.random.default_rng(3).uniform(LOWER, UPPER, (count, 4))
    features = np.zeros((BLOCK, step_features(x, 0.085).shape[1]))
    features[:count] = step_features(x, 0.085)
    ens = fitted.ensemble()
    table, depth = self_looping(ens)
    out = np.full(BLOCK, np.nan)
    decision_block(features, count, table, ens.value, ens.roots, depth, ens.baseline, out)
    np.testing.assert_allclose(out[:count], fitted.decision_function(x), rtol=0, atol=1e-12)
    assert np.all(np.isnan(out[count:]))


@pytest.mark.parametrize("trees", [3, 8, 13, 40])
def test_one_query_through_groups_of_trees_equals_scikit_learn(fitted, trees):
    # exact_one descends eight trees at a time, each in a variable of its own, and the rest one by one: tree counts
    # below, at and between multiples of eight. The reference for the first trees of the forest: scikit-learn's
    # staged decision function.
    from pipeline.model.evaluator import exact_one

    ens = fitted.ensemble()
    table, depth = self_looping(ens)
    x = np.random.default_rng(6).uniform(LOWER, UPPER, (200, 4))
    staged = list(fitted._model.staged_decision_function(step_features(x, 0.085)))[trees - 1]
    ours = [exact_one(s, table, ens.value, ens.roots[:trees], depth[:trees], ens.baseline, 0.085,
                      np.inf) for s in x]
    np.testing.assert_allclose(ours, staged, rtol=0, atol=1e-12)


def test_self_looping_depth_is_the_deepest_leaf():
    # Two trees by hand (breadth-first): a stump (depth 1) and a chain root -> (leaf, inner) -> (leaf, leaf) (depth 2).
    from pipeline.model.ensemble import Ensemble

    left = np.array([1, -1, -1, 4, -1, 6, -1, -1], dtype=np.int32)
    ens = Ensemble(np.zeros(8, np.int32), np.zeros(8), left, np.where(left >= 0, left + 1, -1).astype(np.int32),
                   np.zeros(8), np.array([0, 3], dtype=np.int32), 0.0, 1)
    ens.check()
    table, depth = self_looping(ens)
    assert depth.tolist() == [1, 2]
    assert table["step"][1] == 1 and table["threshold"][1] == np.inf and table["step"][3] == 4


def test_the_classifier_learns_the_frontier(fitted):
    x = np.random.default_rng(2).uniform(LOWER, UPPER, (5000, 4))
    assert np.mean((fitted.decision_function(x) > 0) == (_disc(x) > 0)) > 0.97


def test_a_table_with_a_backward_child_is_refused(fitted):
    ens = fitted.ensemble()
    left = ens.left.copy()
    inner = np.flatnonzero(left >= 0)
    left[inner[3]] = 0
    with pytest.raises(ValueError, match="child indices"):
        dataclasses.replace(ens, left=left).check()


@pytest.mark.parametrize("max_depth", [3, 5])
def test_max_depth_bounds_every_tree_and_the_compiled_trees_still_agree(max_depth):
    # The depth of each tree is counted on the copied node table (children after parents), not asked of sklearn.
    x = np.random.default_rng(4).uniform(LOWER, UPPER, (3000, 4))
    clf = StepClassifier(0.085, max_iter=20, max_leaf_nodes=31, max_depth=max_depth).fit(x, _disc(x))
    ens = clf.ensemble()
    depth = self_looping(ens)[1]
    assert depth.max() == max_depth  # never deeper, and the 31-leaf budget needs every allowed level
    probe = np.random.default_rng(5).uniform(LOWER, UPPER, (2000, 4))
    np.testing.assert_allclose(decision_function(ens, step_features(probe, 0.085)), clf.decision_function(probe),
                               rtol=0, atol=1e-12)


def test_fit_needs_both_classes_and_valid_parameters():
    x = np.zeros((10, 4))
    with pytest.raises(ValueError, match="feasible and infeasible"):
        StepClassifier(0.085).fit(x, np.ones(10))
    with pytest.raises(ValueError, match="learning_rate"):
        StepClassifier(0.085, learning_rate=2.0)
    with pytest.raises(ValueError, match="max_depth"):
        StepClassifier(0.085, max_depth=0)
    with pytest.raises(RuntimeError, match="fit first"):
        StepClassifier(0.085).decision_function(x)
