"""Lipschitz straddle sampling: its score and classifier by hand, its Lipschitz estimate against theory, and the
generalisation check of issue #12 on held-out analytic functions (at half of uniform sampling's budget, a smaller
sign error)."""

import numpy as np
import pytest

from pipeline.sampling import analytic
from pipeline.sampling.straddle import certified_sign, estimate_lipschitz, straddle_refine, straddle_scores
from pipeline.sampling.tree import BoxTree


def test_score_is_the_least_certified_margin():
    # Two neighbours at distances 0.3 and 0.1 with |g| 0.2 and 0.05, L = 1: min(0.3 - 0.2, 0.1 - 0.05) = 0.05.
    dist = np.array([[0.3, 0.1]])
    values = np.array([[-0.2, 0.05]])
    assert straddle_scores(dist, values, 1.0)[0] == pytest.approx(0.05)
    assert straddle_scores(dist, values, 2.0)[0] == pytest.approx(min(0.6 - 0.2, 0.2 - 0.05))


def test_lipschitz_estimate_of_a_linear_function_is_its_gradient_norm():
    # f = a . x: every slope |a . (x_i - x_j)| / |x_i - x_j| is at most |a| = 5, and the largest ones approach it.
    rng = np.random.default_rng(0)
    X = rng.random((4000, 2))
    a = np.array([3.0, 4.0])
    top = estimate_lipschitz(X, X @ a, 1.0)
    assert 4.9 < top <= 5.0 + 1e-12
    assert estimate_lipschitz(X, X @ a, 0.5) < top


def test_lipschitz_estimate_ignores_pairs_clipped_to_the_same_bound():
    X = np.array([[0.0, 0.0], [0.01, 0.0], [1.0, 1.0], [1.0, 0.9]])
    g = np.array([-0.1, -0.1, 0.05, 0.0])
    # Left out: the pair at -0.1 (both on the clip bound). Left: 0.05 / 0.1 twice.
    assert estimate_lipschitz(X, g, 1.0, clip=0.1) == pytest.approx(0.5)
    assert estimate_lipschitz(X, g, 0.0) == 1.0  # the smallest slope, 0 (the clipped pair kept), falls back to 1


def test_certified_sign_trusts_the_most_certain_neighbour():
    tree = BoxTree(np.zeros(1), np.ones(1))
    # Near 0.45 the feasible sample at 0.4 (g = 0.01) is nearest, but the infeasible one at 0.6 certifies a radius
    # of 0.5 / L: with L = 1, |g| - L d = 0.01 - 0.05 < 0.5 - 0.15.
    tree.insert(np.array([[0.4], [0.6]]), np.array([0.01, -0.5]))
    assert not certified_sign(tree, np.array([[0.45]]), lipschitz=1.0)[0]
    assert certified_sign(tree, np.array([[0.45]]), lipschitz=100.0)[0]  # huge L: the nearest sample decides


def test_same_seed_same_samples_and_rounds_as_asked():
    f = analytic.ball(3)
    seen = []
    a = straddle_refine(f, np.zeros(3), np.ones(3), 200, batch=16, seed=4,
                        on_round=lambda t, r, p, v: seen.append(p.shape[0]))
    b = straddle_refine(f, np.zeros(3), np.ones(3), 200, batch=16, seed=4)
    np.testing.assert_array_equal(a.X, b.X)
    assert a.X.shape == (200, 3) and sum(seen) == 200 and seen[0] == 9 and max(seen[1:]) == 16
    c = straddle_refine(f, np.zeros(3), np.ones(3), 200, batch=16, seed=5)
    assert not np.array_equal(a.X, c.X)


def test_bad_parameters_and_values():
    f = analytic.ball(2)
    for kw, needle in ((dict(candidates=0), "candidates"), (dict(lipschitz=-1.0), "lipschitz"),
                       (dict(clip=0.0), "clip"), (dict(lipschitz_quantile=0.0), "lipschitz_quantile"),
                       (dict(seed=-1), "seed")):
        with pytest.raises(ValueError, match=needle):
            straddle_refine(f, np.zeros(2), np.ones(2), 10, **kw)
    with pytest.raises(ValueError, match="non-finite"):
        straddle_refine(lambda x: np.full(x.shape[0], np.nan), np.zeros(2), np.ones(2), 10)


@pytest.mark.parametrize("name", ["two_boxes", "narrow_neck", "capped_ball"])
def test_half_budget_beats_uniform_on_held_out_functions(name):
    # Issue #12: on 4-D functions the sampler was not tuned on, straddle sampling at n / 2 has a smaller sign error
    # than uniform sampling at n (both classified by certified_sign with the same estimated L; 20 000 test points).
    d, n = 4, 4000
    f = analytic.HELD_OUT[name](d)
    test = np.random.default_rng(12345).random((20000, d))
    truth = f(test) > 0
    u = np.random.default_rng(1001).random((n, d))
    uniform = BoxTree(np.zeros(d), np.ones(d))
    uniform.insert(u, f(u))
    tree = straddle_refine(f, np.zeros(d), np.ones(d), n // 2, batch=16, seed=1)
    err_uniform = np.mean(certified_sign(uniform, test) != truth)
    err_straddle = np.mean(certified_sign(tree, test) != truth)
    assert err_straddle < err_uniform
