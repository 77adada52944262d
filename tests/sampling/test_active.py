"""Uncertainty sampling: it walks the steps the classifier is least sure about, deterministically."""

import numpy as np
import pytest

from pipeline.sampling import analytic
from pipeline.sampling.active import active_refine, uncertainty_order


def test_least_certain_points_come_first():
    # A 1-D threshold at 0.5 learned from 2 000 samples: the pool points taken first lie near 0.5, the last far.
    X = np.random.default_rng(0).random((2000, 1))
    pool = np.random.default_rng(1).random((2000, 1))
    order = uncertainty_order(X, X[:, 0] - 0.5, pool)
    distance = np.abs(pool[order, 0] - 0.5)
    assert distance[:100].mean() < 0.05 and distance[-100:].mean() > 0.2


def test_one_sign_only_keeps_the_pool_order():
    assert uncertainty_order(np.zeros((5, 2)), -np.ones(5), np.zeros((7, 2))).tolist() == list(range(7))


def test_rounds_grow_and_concentrate_on_the_frontier():
    f = analytic.ball(2)
    sizes = []
    tree = active_refine(f, np.zeros(2), np.ones(2), 600, seed=3, initial=100, pool=5000, growth=0.5,
                         min_batch=50, on_round=lambda t, r, p, v: sizes.append(p.shape[0]))
    assert sizes == [100, 50, 75, 112, 168, 95]  # max(50, 0.5 n) until the budget is spent
    again = active_refine(f, np.zeros(2), np.ones(2), 600, seed=3, initial=100, pool=5000, growth=0.5, min_batch=50)
    np.testing.assert_array_equal(tree.X, again.X)
    near = np.abs(f(tree.X[100:])) < 0.05  # the band |f| < 0.05 is 20 % of the unit square for this ball
    assert near.mean() > 0.5


def test_bad_parameters():
    for kw, needle in ((dict(pool=0), "pool"), (dict(min_batch=0), "min_batch"), (dict(growth=-1.0), "growth"),
                       (dict(seed=-2), "seed")):
        with pytest.raises(ValueError, match=needle):
            active_refine(analytic.ball(2), np.zeros(2), np.ones(2), 10, **kw)


@pytest.mark.parametrize("name", ["two_boxes", "narrow_neck"])
def test_half_budget_beats_uniform_for_a_boosted_classifier(name):
    # Issue #12 on held-out 4-D functions: boosted trees fitted on 2 000 actively chosen samples make fewer sign
    # errors on 20 000 independent points than the same classifier on 4 000 uniform samples.
    from sklearn.ensemble import HistGradientBoostingClassifier

    d, n = 4, 4000
    f = analytic.HELD_OUT[name](d)
    test = np.random.default_rng(12345).random((20000, d))
    truth = f(test) > 0
    u = np.random.default_rng(1001).random((n, d))
    tree = active_refine(f, np.zeros(d), np.ones(d), n // 2, seed=1, initial=500, pool=20 * n, min_batch=100)

    def error(X, y):
        return np.mean(HistGradientBoostingClassifier(random_state=0).fit(X, y > 0).predict(test) != truth)

    assert error(tree.X, tree.y) < error(u, f(u))
