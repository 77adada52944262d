"""Lipschitz straddle sampling: put every new sample where the samples so far cannot certify the sign of f.

If f is L-Lipschitz (in coordinates scaled to the box, so that the box is the unit cube), a sample x_j with value
f_j certifies the sign of f on the ball |x - x_j| < |f_j| / L. A point x is *uncertain* when no sample certifies
it, i.e. when its **straddle score**

    s(x) = min_j (L |x - x_j| - |g_j|),      g_j = clip(f_j, -clip, clip),

over its k nearest samples is positive. Each round draws ``candidates`` uniform points per new sample and keeps,
greedily, the one of largest score (computed for the quarter of the candidates whose nearest sample alone gives
the largest score, an upper bound of it); a kept point then counts as a sample of value 0 for the rest of the
round (so the round's points spread over the uncertain region). This is the straddle heuristic of level-set estimation
(Bryan et al., NIPS 2005: sample where 1.96 sigma - |mu| is largest) with the Gaussian process replaced by the
Lipschitz bound of the nearest samples, which costs a k-d tree query instead of a kernel solve and so scales to
100 000 samples. Regions no sample certifies (far from every sample, or islands not found yet) keep a large
score: the rule explores on its own, without a separate uniform share.

Measured (docs/results.md): on the held-out analytic functions it reaches uniform sampling's sign error with half
of uniform's budget; on the real f it is worse than the 2010 box tree (f is not Lipschitz at the reach cliff, where
a clipped certificate stops the sampling too early), so ``tree2010`` stays the default there.

* ``lipschitz=None`` estimates L (again whenever the samples grew by a sixteenth) as a high quantile
  (``lipschitz_quantile``) of the slopes |g_i - g_j| / |x_i - x_j| between each sample and its nearest neighbour
  (pairs both clipped to the same bound left out), so nothing is tuned per function.
* ``clip`` bounds how far one sample can certify (the real f reaches -15 at the reach cliff, where it is not
  Lipschitz; feasible f tops out at 0.125): ``None`` uses the values as they are.

The nearest samples come from a ``scipy.spatial.cKDTree`` rebuilt when the samples added since its last build
exceed a sixteenth of it (the newer ones are in a small tree rebuilt every round), so the cost per sample stays
O(log n + candidates) at 100 000 samples. Deterministic: the random stream depends only on the seed and the
budget; ``on_round`` and the batch size play the same role as in :func:`pipeline.sampling.tree.refine`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.spatial

from pipeline import validation
from pipeline.sampling.tree import BoxTree, Rounds


class _Neighbours:
    """k nearest samples of query points: one k-d tree over most samples (rebuilt when the rest exceed a sixteenth
    of it) and a small one over the newest samples (rebuilt every query), merged."""

    def __init__(self, k: int) -> None:
        self.k = k
        self._kd: scipy.spatial.cKDTree | None = None
        self._built = 0

    def query(self, X: np.ndarray, points: np.ndarray, k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(distances, indices) (m, k') of the k' = min(k, n) samples of X (n, d) nearest to ``points`` (m, d)
        (k: the constructor's by default). X must extend the X of the previous call."""
        n = X.shape[0]
        if self._kd is None or n - self._built > max(256, self._built // 16):
            self._kd, self._built = scipy.spatial.cKDTree(X), n
        k = min(self.k if k is None else k, n)
        parts = [self._kd.query(points, k=min(k, self._built), workers=-1)]
        offsets = [0]
        if n > self._built:
            recent = scipy.spatial.cKDTree(X[self._built:])
            parts.append(recent.query(points, k=min(k, n - self._built), workers=-1))
            offsets.append(self._built)
        dist = np.concatenate([d.reshape(points.shape[0], -1) for d, _ in parts], axis=1)
        idx = np.concatenate([i.reshape(points.shape[0], -1) + o for (_, i), o in zip(parts, offsets)], axis=1)
        if dist.shape[1] > k:
            keep = np.argsort(dist, axis=1, kind="stable")[:, :k]
            dist, idx = np.take_along_axis(dist, keep, 1), np.take_along_axis(idx, keep, 1)
        return dist, idx


def estimate_lipschitz(X: np.ndarray, g: np.ndarray, quantile: float, clip: float | None = None) -> float:
    """A quantile of the slopes |g_i - g_nn(i)| / |x_i - x_nn(i)| from each sample to its nearest neighbour
    (X scaled to the box), leaving out the pairs whose two values both sit on the same clip bound (their slope 0
    says nothing about f). 1.0 when no pair is left."""
    if X.shape[0] < 2:
        return 1.0
    dist, idx = scipy.spatial.cKDTree(X).query(X, k=2)
    d, other = dist[:, 1], g[idx[:, 1]]
    ok = d > 0
    if clip is not None:
        ok &= ~((np.abs(g) >= clip) & (other == g))
    if not ok.any():
        return 1.0
    value = float(np.quantile(np.abs(g[ok] - other[ok]) / d[ok], quantile))
    return value if value > 0 else 1.0


def straddle_scores(dist: np.ndarray, values: np.ndarray, lipschitz: float) -> np.ndarray:
    """s = min over the neighbours of (L dist - |g|): dist (m, k) scaled distances, values (m, k) clipped g."""
    return np.min(lipschitz * dist - np.abs(values), axis=1)


def straddle_refine(
    f: Callable[[np.ndarray], np.ndarray],
    lower,
    upper,
    budget: int,
    *,
    batch: int = 16,
    seed: int = 0,
    initial=None,
    candidates: int = 100,
    neighbours: int = 8,
    lipschitz: float | None = None,
    lipschitz_quantile: float = 0.9,
    clip: float | None = None,
    k_max: int | None = None,
    on_round: Callable[[BoxTree, int, np.ndarray, np.ndarray], None] | None = None,
) -> BoxTree:
    """Sample ``f`` in [lower, upper] by the straddle rule; return the samples in a :class:`BoxTree`.

    Args:
        f: vectorised callable, (n, d) points -> (n,) finite values; f > 0 is the feasible side.
        lower, upper: (d,) box.
        budget: evaluations of f made here (initial uniform points included; given samples not).
        batch: points per call of f (one round).
        seed: seed of every random choice.
        initial: None (``min(budget, 2 ** d + 1)`` uniform points first), an int, or ``(X, y)`` already evaluated.
        candidates: uniform candidate points drawn per new sample.
        neighbours: k, the samples a score looks at.
        lipschitz: L in box-scaled coordinates; None: estimated every round (``lipschitz_quantile``).
        clip: |g| <= clip (None: no clipping).
        k_max: the returned tree's split threshold (the tree only stores the samples here; it picks nothing).
        on_round: called after each round with (tree, round index, points, values).

    Raises:
        ValueError: bad parameters, or f returning the wrong shape or non-finite values.
    """
    budget = validation.positive_int("budget", budget)
    batch = validation.positive_int("batch", batch)
    candidates = validation.positive_int("candidates", candidates)
    neighbours = validation.positive_int("neighbours", neighbours)
    if lipschitz is not None and not (validation.finite("lipschitz", lipschitz) > 0):
        raise ValueError(f"lipschitz must be positive, got {lipschitz}")
    q = validation.finite("lipschitz_quantile", lipschitz_quantile)
    if not 0.0 < q <= 1.0:
        raise ValueError(f"lipschitz_quantile must be in (0, 1], got {q}")
    if clip is not None and not (validation.finite("clip", clip) > 0):
        raise ValueError(f"clip must be positive, got {clip}")
    seed = validation.non_negative_int("seed", seed)
    tree = BoxTree(lower, upper, k_max=k_max)
    scale = tree.upper - tree.lower
    rng = np.random.default_rng(seed)
    near = _Neighbours(neighbours)
    g_max = np.inf if clip is None else float(clip)
    state = {"n_L": -1}
    rounds = Rounds(tree, f, on_round)
    rounds.start(initial, budget, rng)
    while rounds.used < budget:
        m = min(batch, budget - rounds.used)
        X = (tree.X - tree.lower) / scale
        g = np.clip(tree.y, -g_max, g_max)
        if lipschitz is None and (state["n_L"] < 0 or X.shape[0] - state["n_L"] > max(256, state["n_L"] // 16)):
            state["L"], state["n_L"] = estimate_lipschitz(X, g, q, clip), X.shape[0]
        L = lipschitz if lipschitz is not None else state["L"]
        cand = rng.random((candidates * m, tree.dim))
        # The score over k neighbours is at most the nearest one's: rank by that bound, score the best quarter.
        dist, idx = near.query(X, cand, k=1)
        upper_score = straddle_scores(dist, g[idx], L)
        cand = cand[np.sort(np.argsort(-upper_score, kind="stable")[: max(4 * m, cand.shape[0] // 4)])]
        dist, idx = near.query(X, cand)
        score = straddle_scores(dist, g[idx], L)
        chosen = np.empty((m, tree.dim))
        for i in range(m):
            best = int(np.argmax(score))
            chosen[i] = cand[best]
            score = np.minimum(score, L * np.linalg.norm(cand - cand[best], axis=1))
        rounds(tree.lower + scale * chosen)
    return tree


def certified_sign(tree: BoxTree, points: np.ndarray, *, neighbours: int = 8, lipschitz: float | None = None,
                   clip: float | None = None, lipschitz_quantile: float = 0.9) -> np.ndarray:
    """True where the most certain of the k nearest samples is feasible: the sample maximising |g_j| - L |x - x_j|
    (the classifier that goes with the straddle score; coordinates scaled to the tree's box, L as in
    :func:`straddle_refine`). ``points`` (m, d) -> (m,) bool."""
    scale = tree.upper - tree.lower
    X = (tree.X - tree.lower) / scale
    g = np.clip(tree.y, -np.inf if clip is None else -clip, np.inf if clip is None else clip)
    L = lipschitz if lipschitz is not None else estimate_lipschitz(X, g, lipschitz_quantile, clip)
    k = min(neighbours, X.shape[0])
    dist, idx = scipy.spatial.cKDTree(X).query((np.atleast_2d(points) - tree.lower) / scale, k=k)
    dist, idx = dist.reshape(-1, k), idx.reshape(-1, k)
    best = np.argmax(np.abs(g[idx]) - L * dist, axis=1)
    return g[idx[np.arange(idx.shape[0]), best]] > 0
