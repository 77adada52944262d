"""Active sampling by uncertainty (pool-based uncertainty sampling, Lewis and Gale, SIGIR 1994): walk the steps a
classifier of the samples so far is least sure about.

Each round fits scikit-learn's HistGradientBoostingClassifier (learning rate 0.1, 63 leaves per tree, 200 trees,
``random_state`` 0) on the samples' sign (f > 0), draws a fresh uniform pool of ``pool`` points of the box from
``numpy.random.default_rng([seed, n])`` (n = samples so far, so a resumed run draws the pools an uninterrupted one
draws), and evaluates f at the ``batch`` points of smallest |log-odds|; ``batch`` = max(``min_batch``,
``growth`` x n), so a run to 100 000 samples takes about 30 rounds. While the samples hold one sign only the pool's
first points are taken (uniform sampling). The classifier is off the shelf on purpose: the samples serve any model
(the step model of :mod:`pipeline.model.step_model` is fitted on them afterwards).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pipeline import validation
from pipeline.sampling.tree import BoxTree, Rounds


def uncertainty_order(X: np.ndarray, y: np.ndarray, pool: np.ndarray) -> np.ndarray:
    """Indices of ``pool`` (m, d) from the least to the most certain for a classifier of sign(y) on X (n, d)."""
    if np.all(y > 0) or np.all(y <= 0):
        return np.arange(pool.shape[0])
    from sklearn.ensemble import HistGradientBoostingClassifier

    model = HistGradientBoostingClassifier(learning_rate=0.1, max_leaf_nodes=63, max_iter=200, random_state=0)
    model.fit(X, y > 0)
    return np.argsort(np.abs(model.decision_function(pool)), kind="stable")


def active_refine(
    f: Callable[[np.ndarray], np.ndarray],
    lower,
    upper,
    budget: int,
    *,
    seed: int = 0,
    initial=None,
    pool: int = 200_000,
    growth: float = 0.1,
    min_batch: int = 1000,
    k_max: int | None = None,
    on_round: Callable[[BoxTree, int, np.ndarray, np.ndarray], None] | None = None,
) -> BoxTree:
    """Sample ``f`` in [lower, upper] by uncertainty; return the samples in a :class:`BoxTree`.

    Args:
        f: vectorised callable, (n, d) points -> (n,) finite values; f > 0 is the feasible side.
        lower, upper: (d,) box.
        budget: evaluations of f made here (given samples not counted).
        seed: seed of the pools.
        initial: ``(X, y)`` samples already evaluated, or None / an int (that many uniform points first, default
            ``min(budget, 2 ** d + 1)``).
        pool: uniform candidates per round.
        growth, min_batch: a round evaluates max(min_batch, growth x samples so far) points (at most what is left).
        k_max: the returned tree's split threshold (the tree only stores the samples).
        on_round: called after each round with (tree, round index, points, values).

    Raises:
        ValueError: bad parameters, or f returning the wrong shape or non-finite values.
    """
    budget = validation.positive_int("budget", budget)
    pool = validation.positive_int("pool", pool)
    min_batch = validation.positive_int("min_batch", min_batch)
    growth = validation.non_negative("growth", growth)
    seed = validation.non_negative_int("seed", seed)
    tree = BoxTree(lower, upper, k_max=k_max)
    scale = tree.upper - tree.lower
    rounds = Rounds(tree, f, on_round)
    rounds.start(initial, budget, np.random.default_rng([seed, 0]))
    while rounds.used < budget:
        n = tree.X.shape[0]
        batch = min(max(min_batch, int(growth * n)), budget - rounds.used)
        candidates = tree.lower + scale * np.random.default_rng([seed, n]).random((pool, tree.dim))
        order = uncertainty_order(tree.X, tree.y, candidates)
        rounds(candidates[order[:batch]])
    return tree
