"""Leaf models: features, exact recovery of quadratics, constant leaves, neighbours, variant comparison."""

import numpy as np
import pytest

from pipeline.model.leaf_models import (
    best_setting,
    compare_settings,
    compare_variants,
    fit_leaf_models,
    n_features,
    predict,
    quadratic_features,
    sign_metrics,
)
from pipeline.sampling import analytic
from pipeline.sampling.tree import BoxTree, refine


def test_quadratic_features():
    u = np.array([[2.0, 3.0]])
    np.testing.assert_array_equal(quadratic_features(u), [[1, 2, 3, 4, 6, 9]])
    assert n_features(4) == 15


@pytest.mark.parametrize("variant", ["lsq", "svr"])
def test_a_quadratic_f_is_recovered_in_every_leaf(variant):
    """f itself quadratic with values inside the clip range: the fitted leaves reproduce it."""
    rng = np.random.default_rng(0)

    def f(x):
        return 0.3 - 0.8 * np.sum((x - 0.45) ** 2, axis=1) + 0.1 * x[:, 0] * x[:, 1]

    X = rng.random((600, 2))
    tree = BoxTree([0, 0], [1, 1], k_max=40)
    tree.insert(X, f(X))
    models = fit_leaf_models(tree.node_arrays(), X, f(X), variant=variant, ridge=1e-9, clip=10.0)
    test = rng.random((2000, 2))
    quadratic = ~models.constant
    assert quadratic.any()
    leaf = tree.locate(test)
    in_fitted = np.isin(leaf, models.leaves[quadratic])
    tol = 1e-6 if variant == "lsq" else 0.02  # epsilon-insensitive: exact within epsilon = 0.01
    np.testing.assert_allclose(predict(models, tree.node_arrays(), test[in_fitted]), f(test[in_fitted]), atol=tol)


def test_single_sign_leaves_are_constant_with_that_sign():
    f = analytic.ball(2)
    tree = refine(f, [0, 0], [1, 1], 400, seed=0)
    nodes = tree.node_arrays()
    models = fit_leaf_models(nodes, tree.X, tree.y)
    for row, leaf in enumerate(models.leaves):
        own = tree.y[tree.leaf_samples(leaf)]
        if own.size and (np.all(own > 0) or np.all(own <= 0)):
            assert models.constant[row]
            assert (models.coef[row, 0] > 0) == (own[0] > 0)
            np.testing.assert_array_equal(models.coef[row, 1:], 0.0)


def test_sign_metrics_counts():
    truth = np.array([1.0, 1.0, -1.0, -1.0, 1.0])
    pred = np.array([0.5, -0.5, 0.5, -0.5, 0.1])
    m = sign_metrics(truth, pred)
    assert (m["tp"], m["fp"], m["tn"], m["fn"]) == (2, 1, 1, 1)
    assert m["precision"] == pytest.approx(2 / 3) and m["npv"] == pytest.approx(1 / 2)
    assert m["recall"] == pytest.approx(2 / 3) and m["accuracy"] == pytest.approx(3 / 5)
    assert np.isnan(sign_metrics(np.array([-1.0]), np.array([-1.0]))["precision"])


def test_compare_variants_and_tree_beats_uniform_svc_on_an_analytic_frontier():
    """The product claim on a known function: tree + leaf models more precise than an RBF SVC on uniform samples."""
    from pipeline.model.evaluation import svc_baseline

    f = analytic.union_of_boxes(3)
    tree = refine(f, np.zeros(3), np.ones(3), 3000, batch=16, seed=1)
    nodes = tree.node_arrays()
    comparison = compare_variants(nodes, tree.X, tree.y)
    assert set(comparison) == {"lsq", "svr", "logit"} and all(m["accuracy"] > 0.8 for m in comparison.values())
    test = np.random.default_rng(9).random((20000, 3))
    truth = f(test)
    ours = sign_metrics(truth, predict(fit_leaf_models(nodes, tree.X, tree.y), nodes, test))
    U = np.random.default_rng(5).random((3000, 3))
    theirs = sign_metrics(truth, svc_baseline(U, f(U))(test))
    assert ours["precision"] > theirs["precision"] and ours["accuracy"] > theirs["accuracy"]
    assert ours["accuracy"] > 0.97


def test_logit_leaves_find_the_frontier_of_a_cliff():
    """f = +0.06 inside a ball and -14 outside (the shape of Talos's ZMP cliffs at the reach limit): a least-squares
    fit on f clipped at 1 puts its zero where the clipped mean changes sign, deep inside the ball; the classifier
    leaves put it where the labels change."""
    ball = analytic.ball(3)

    def cliff(x):
        return np.where(ball(x) > 0, 0.06, -14.0)

    X = np.random.default_rng(2).random((4000, 3))
    tree = BoxTree(np.zeros(3), np.ones(3), k_max=24)
    tree.insert(X, cliff(X))
    nodes = tree.node_arrays()
    test = np.random.default_rng(8).random((20000, 3))
    truth = cliff(test)
    got = {v: sign_metrics(truth, predict(fit_leaf_models(nodes, X, cliff(X), variant=v, clip=1.0, min_samples=60),
                                          nodes, test)) for v in ("lsq", "logit")}
    assert got["logit"]["recall"] > got["lsq"]["recall"] + 0.1
    assert got["logit"]["precision"] > 0.9 and got["logit"]["accuracy"] > got["lsq"]["accuracy"]


def test_unknown_variant():
    with pytest.raises(ValueError, match="variant"):
        fit_leaf_models(BoxTree([0], [1]).node_arrays(), np.zeros((0, 1)), np.zeros(0), variant="rbf")


def test_a_small_clip_recovers_the_recall_a_capped_feasible_side_loses():
    """Talos's f tops out near 0.125 on the feasible side and falls to -20 on the other: with clip = 1 a
    least-squares quadratic in a frontier leaf is pulled down by the infeasible side and its zero level moves
    into the feasible region (lost recall). On a 4-D ball with f capped at 0.05 the same happens; with the clip at
    the cap both sides weigh alike, and the held-out comparison finds it."""
    d = 4
    ball = analytic.ball(d)

    def f(x):
        return np.minimum(0.05, 20.0 * ball(x))

    tree = refine(f, np.zeros(d), np.ones(d), 2400, batch=16, seed=1)
    nodes = tree.node_arrays()
    test = np.random.default_rng(9).random((20000, d))
    truth = f(test)
    wide, tight = (sign_metrics(truth, predict(fit_leaf_models(nodes, tree.X, tree.y, clip=c), nodes, test))
                   for c in (1.0, 0.05))
    assert tight["recall"] > wide["recall"] + 0.15 and tight["accuracy"] > wide["accuracy"]
    table = compare_settings(nodes, tree.X, tree.y, [dict(clip=1.0), dict(clip=0.05)])
    assert [row["clip"] for row in table] == [1.0, 0.05] and best_setting(table)["clip"] == 0.05


def test_best_setting_ranks_by_f_beta_then_precision_then_order():
    def row(clip, p, r):
        return dict(clip=clip, precision=p, recall=r)

    # F_0.5 = 1.25 P R / (0.25 P + R): (0.9, 0.9) -> 0.9; (0.98, 0.7) -> 0.9074; (0.7, 0.99) -> 0.7436
    rows = [row(1.0, 0.9, 0.9), row(0.5, 0.98, 0.7), row(0.1, 0.7, 0.99), row(0.05, 0.98, 0.7)]
    assert best_setting(rows)["clip"] == 0.5
    assert best_setting(rows, beta=1.0)["clip"] == 1.0  # F_1: (0.9, 0.9) -> 0.9 beats 0.8167 and 0.8201
    assert best_setting([row(1.0, float("nan"), 0.0), row(0.1, 0.5, 0.1)])["clip"] == 0.1
