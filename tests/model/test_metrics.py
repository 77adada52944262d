"""Confidence intervals against independent derivations, confusion counts, the conservative threshold."""

import numpy as np
import pytest
from scipy import optimize, stats

from pipeline.model.metrics import clopper_pearson_lower, confusion, conservative_threshold, wilson_interval


@pytest.mark.parametrize("successes,trials", [(81, 263), (0, 50), (50, 50), (1580, 1600)])
def test_wilson_solves_its_defining_equation(successes, trials):
    """The Wilson bounds are the p with |p_hat - p| = z sqrt(p (1 - p) / n), found here by root finding."""
    z, p_hat = stats.norm.ppf(0.975), successes / trials
    gap = lambda p: (p_hat - p) ** 2 - z * z * p * (1 - p) / trials  # noqa: E731
    # the two roots lie on either side of p_hat (where gap < 0); at x = 0 or x = n one of them is p_hat itself
    low = 0.0 if successes == 0 else optimize.brentq(gap, 0.0, p_hat - 1e-12 if successes == trials else p_hat)
    high = 1.0 if successes == trials else optimize.brentq(gap, p_hat + 1e-12 if successes == 0 else p_hat, 1.0)
    assert wilson_interval(successes, trials) == pytest.approx((low, high), abs=1e-9)


def test_clopper_pearson_all_successes_closed_form():
    """With x = n the exact one-sided bound is alpha^(1/n): 598 accepted and right gives 99.50 %."""
    assert clopper_pearson_lower(598, 598) == pytest.approx(0.05 ** (1 / 598), rel=1e-12)
    assert clopper_pearson_lower(598, 598) >= 0.995 > clopper_pearson_lower(597, 597)


@pytest.mark.parametrize("successes,trials", [(990, 1000), (5, 20), (1, 3)])
def test_clopper_pearson_tail_probability(successes, trials):
    """At the lower bound p, P(X >= x | n, p) = alpha."""
    p = clopper_pearson_lower(successes, trials)
    assert stats.binom.sf(successes - 1, trials, p) == pytest.approx(0.05, rel=1e-9)


def test_confusion_counts_and_gross_false_accepts():
    true_f = np.array([0.1, 0.05, -0.02, -0.5, -3.0, 0.01, -0.01])
    pred = np.array([0.2, -0.1, 0.03, 0.04, -1.0, 0.02, -0.2])
    c = confusion(true_f, pred)
    assert (c.tp, c.fp, c.tn, c.fn) == (2, 2, 2, 1)
    assert c.gross_false_accepts == 1 and c.worst_accepted_f == -0.5
    assert c.precision.value == 0.5 and c.recall.value == pytest.approx(2 / 3)
    with pytest.raises(ValueError):
        confusion(true_f, pred[:3])


def test_conservative_threshold_is_the_lowest_that_qualifies():
    rng = np.random.default_rng(3)
    true_f = rng.normal(size=20000)
    pred = true_f + rng.normal(scale=0.3, size=true_f.size)
    t = conservative_threshold(true_f, pred, precision=0.999, lower_bound=0.995)
    assert 0 < t < np.inf
    accepted = pred > t
    good = int(np.sum(true_f[accepted] > 0))
    assert good / accepted.sum() >= 0.999 and clopper_pearson_lower(good, int(accepted.sum())) >= 0.995
    # accepting the next sample below the threshold breaks one of the two conditions
    below = np.sort(pred[pred <= t])[-1]
    more = pred >= below
    good_more = int(np.sum(true_f[more] > 0))
    assert good_more / more.sum() < 0.999 or clopper_pearson_lower(good_more, int(more.sum())) < 0.995
    assert conservative_threshold(true_f, -np.abs(pred)) == np.inf  # nothing ever predicted feasible
