"""Local models of f in the leaves of the box tree (paper II-D: SVR-like, no feature space).

In every leaf, f is approximated by a second-order polynomial of the leaf-local coordinates
u = (x - centre) / half_width (u in [-1, 1]^d): features phi(u) = (1, u_i, u_i u_j for i <= j), P = 1 + d + d(d+1)/2
coefficients (15 in 4-D). Training samples: the leaf's own and, where it has fewer than ``min_samples``, the
nearest other samples (distance to the leaf box, in coordinates scaled to the root box).

* A leaf whose own samples all have the same sign gets a constant model: the mean of their (clipped) f.
* Any other leaf (mixed signs, or empty) gets a fitted quadratic, by one of two variants:
  - ``lsq``: ridge least squares on f clipped to [-clip, clip] (large negative f far outside would dominate);
  - ``svr``: scikit-learn ``LinearSVR`` (squared epsilon-insensitive loss, epsilon = 0.01: the SVR of the paper
    without a kernel) on the same features and targets;
  - ``logit``: scikit-learn ``LogisticRegression`` (C = 0.01 / ridge) of the sign of f on the same features: the
    leaf's decision value is its log-odds, a quadratic in u as well (scaled, see ``LOGIT_AT_CLIP``). Near the
    cliffs of f (a feasible step beside one with f = -14) a regression puts its zero level half-way between
    clipped values, a classifier where the labels change.
  with the targets clipped, all fit the sign frontier rather than the depth of the infeasible region.
``compare_settings`` measures settings (variant, clip, min_samples) on held-out samples and ``best_setting`` picks
one by F_beta (beta = 0.5 by default: precision weighs more than recall); the ``fit`` stage searches the grid of
params.yaml. The clip matters most: feasible f tops out near 0.125 on Talos (thigh clearance), so with clip = 1 the
infeasible side dominates a least-squares fit and the fitted zero level sits inside the feasible region
(recall 73 % on the full preset); with clip ~0.1 both sides weigh alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.sampling.tree import TreeNodes

VARIANTS = ("lsq", "svr", "logit")

LOGIT_AT_CLIP = 5.0
"""A ``logit`` leaf's log-odds are scaled so that this value (p = 0.993) maps to the clip level of f, which keeps
them comparable with the constant leaves (means of clipped f) for a threshold above 0."""


def n_features(dim: int) -> int:
    return 1 + dim + dim * (dim + 1) // 2


def quadratic_features(u: np.ndarray) -> np.ndarray:
    """(n, P) features (1, u_i, u_i u_j for i <= j) of local coordinates u (n, d)."""
    n, d = u.shape
    iu, ju = np.triu_indices(d)
    return np.concatenate([np.ones((n, 1)), u, u[:, iu] * u[:, ju]], axis=1)


def locate(split_dim: np.ndarray, split_value: np.ndarray, children: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Leaf node id of each point (n, d) in a stored tree (node arrays as in ``data/tree.h5``)."""
    node = np.zeros(points.shape[0], dtype=np.int64)
    active = children[node, 0] >= 0
    while active.any():
        idx = np.flatnonzero(active)
        cur = node[idx]
        right = points[idx, split_dim[cur]] >= split_value[cur]
        node[idx] = children[cur, right.astype(np.int64)]
        active[idx] = children[node[idx], 0] >= 0
    return node


@dataclass(frozen=True)
class LeafModels:
    """Coefficients of every leaf of a tree.

    Attributes:
        leaves: (L,) node ids of the leaves.
        center, inv_half_width: (L, d) leaf-local coordinate maps, u = (x - center) * inv_half_width.
        coef: (L, P) polynomial coefficients (a constant model has only coef[:, 0]).
        constant: (L,) True for constant models.
        variant: fit variant of the quadratic leaves.
    """

    leaves: np.ndarray
    center: np.ndarray
    inv_half_width: np.ndarray
    coef: np.ndarray
    constant: np.ndarray
    variant: str


def _fit_quadratic(phi: np.ndarray, target: np.ndarray, variant: str, ridge: float, seed: int) -> np.ndarray:
    if variant == "logit":
        from sklearn.linear_model import LogisticRegression

        labels = target > 0
        if labels.all() or not labels.any():  # neighbours of one sign only: a constant of that sign
            return np.r_[target.mean(), np.zeros(phi.shape[1] - 1)]
        fit = LogisticRegression(C=0.01 / ridge, max_iter=500, random_state=seed).fit(phi[:, 1:], labels)
        scale = np.abs(target).max() / LOGIT_AT_CLIP
        return scale * np.r_[fit.intercept_, fit.coef_[0]]
    if variant == "lsq":
        reg = ridge * np.eye(phi.shape[1])
        reg[0, 0] = 0.0  # do not shrink the intercept
        return np.linalg.solve(phi.T @ phi + reg, phi.T @ target)
    from sklearn.svm import LinearSVR

    # Primal solver of the squared epsilon-insensitive loss: converges in a few iterations at this size (the
    # dual solver of the plain epsilon-insensitive loss did not within 20 000 iterations).
    svr = LinearSVR(epsilon=0.01, C=1.0 / max(ridge, 1e-12), fit_intercept=False, loss="squared_epsilon_insensitive",
                    dual=False, max_iter=5000, random_state=seed, tol=1e-4)
    svr.fit(phi, target)
    return svr.coef_.copy()


def fit_leaf_models(
    nodes: TreeNodes,
    X: np.ndarray,
    y: np.ndarray,
    *,
    variant: str = "lsq",
    min_samples: int | None = None,
    clip: float = 1.0,
    ridge: float = 1e-3,
    seed: int = 0,
) -> LeafModels:
    """Fit a model in every leaf of the tree ``nodes`` from samples X (n, d), y (n,).

    Args:
        nodes: the tree's nodes (boxes, splits and children are read).
        variant: ``lsq`` or ``svr`` for the quadratic leaves.
        min_samples: training samples per quadratic leaf at least (default 2 P); neighbours fill in.
        clip: targets are clip(f, -clip, clip).
        ridge: Tikhonov weight (lsq) / inverse C (svr), in units of the features.
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
    d = X.shape[1]
    p = n_features(d)
    min_samples = min_samples or 2 * p
    leaves = nodes.leaves
    lower, upper = nodes.lower[leaves], nodes.upper[leaves]
    center = 0.5 * (lower + upper)
    inv_half = 2.0 / (upper - lower)
    root_scale = nodes.upper[0] - nodes.lower[0]
    owner = locate(nodes.split_dim, nodes.split_value, nodes.children, X)
    target = np.clip(y, -clip, clip)
    row_of = {int(leaf): i for i, leaf in enumerate(leaves)}
    members: list[list[int]] = [[] for _ in leaves]
    for s, leaf in enumerate(owner.tolist()):
        members[row_of[leaf]].append(s)
    coef = np.zeros((leaves.size, p))
    constant = np.zeros(leaves.size, dtype=bool)
    Xs = X / root_scale
    for i in range(leaves.size):
        own = np.asarray(members[i], dtype=np.int64)
        if own.size and (np.all(y[own] > 0) or np.all(y[own] <= 0)):
            coef[i, 0] = target[own].mean()
            constant[i] = True
            continue
        train = own
        if own.size < min_samples:
            lo, hi = lower[i] / root_scale, upper[i] / root_scale
            gap = np.maximum(np.maximum(lo - Xs, Xs - hi), 0.0)
            dist = np.einsum("nd,nd->n", gap, gap)
            dist[own] = -1.0  # own samples first
            train = np.argsort(dist, kind="stable")[:min_samples]
        u = (X[train] - center[i]) * inv_half[i]
        coef[i] = _fit_quadratic(quadratic_features(u), target[train], variant, ridge, seed)
    return LeafModels(
        leaves=leaves, center=center, inv_half_width=inv_half, coef=coef, constant=constant, variant=variant
    )


def predict(models: LeafModels, nodes: TreeNodes, points: np.ndarray) -> np.ndarray:
    """f_hat at points (n, d) (numpy reference implementation; the exported evaluator is compiled)."""
    leaf = locate(nodes.split_dim, nodes.split_value, nodes.children, points)
    row = np.searchsorted(models.leaves, leaf)
    u = (points - models.center[row]) * models.inv_half_width[row]
    return np.einsum("np,np->n", quadratic_features(u), models.coef[row])


def sign_metrics(truth_f: np.ndarray, predicted_f: np.ndarray, threshold: float = 0.0) -> dict:
    """Counts and rates of the sign prediction "feasible iff f_hat > threshold" against the true f > 0.

    precision: share of "feasible" answers that are right (a wrong one can make the robot fall); npv: share of
    "infeasible" answers that are right; recall: share of feasible steps found.
    """
    truth = truth_f > 0
    pred = predicted_f > threshold
    tp = int(np.count_nonzero(truth & pred))
    fp = int(np.count_nonzero(~truth & pred))
    tn = int(np.count_nonzero(~truth & ~pred))
    fn = int(np.count_nonzero(truth & ~pred))
    n = tp + fp + tn + fn

    def ratio(a: int, b: int) -> float:
        return a / b if b else float("nan")

    return {"n": n, "tp": tp, "fp": fp, "tn": tn, "fn": fn, "accuracy": ratio(tp + tn, n),
            "precision": ratio(tp, tp + fp), "npv": ratio(tn, tn + fn), "recall": ratio(tp, tp + fn)}


def holdout_mask(n: int, holdout: float, seed: int) -> np.ndarray:
    """(n,) True for the samples held out (each with probability ``holdout``, drawn from ``seed``)."""
    return np.random.default_rng(seed).random(n) < holdout


def held_out_predictions(nodes: TreeNodes, X: np.ndarray, y: np.ndarray, setting: dict, *, holdout: float = 0.2,
                         seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(true f, f_hat) of the held-out samples, the models fitted with ``setting`` on the others (the split of
    :func:`compare_settings`)."""
    test = holdout_mask(X.shape[0], holdout, seed)
    models = fit_leaf_models(nodes, X[~test], y[~test], seed=seed, **setting)
    return y[test], predict(models, nodes, X[test])


def compare_settings(nodes: TreeNodes, X: np.ndarray, y: np.ndarray, settings: list[dict], *,
                     holdout: float = 0.2, seed: int = 0) -> list[dict]:
    """Held-out sign metrics of every setting (keyword arguments of :func:`fit_leaf_models`): fit on
    (1 - holdout) of the samples, test on the rest (the same split for all). Returns ``[{**setting, **metrics}]``."""
    test = holdout_mask(X.shape[0], holdout, seed)
    out = []
    for setting in settings:
        models = fit_leaf_models(nodes, X[~test], y[~test], seed=seed, **setting)
        out.append({**setting, **sign_metrics(y[test], predict(models, nodes, X[test]))})
    return out


def f_beta(metrics: dict, beta: float) -> float:
    """F_beta score of "feasible" answers: (1 + b^2) P R / (b^2 P + R); beta < 1 weighs precision more (a wrongly
    accepted step can make the robot fall, a wrongly refused one costs a detour). 0 when P or R is undefined or 0."""
    p, r = metrics["precision"], metrics["recall"]
    if not (np.isfinite(p) and np.isfinite(r)) or p + r == 0:
        return 0.0
    b2 = beta * beta
    return (1 + b2) * p * r / (b2 * p + r)


def best_setting(table: list[dict], beta: float = 0.5) -> dict:
    """The row of :func:`compare_settings` with the best held-out F_beta, then precision; ties go to the earlier
    row (list the cheaper settings first)."""
    def key(i: int) -> tuple[float, float, int]:
        m = table[i]
        prec = m["precision"] if np.isfinite(m["precision"]) else -1.0
        return round(f_beta(m, beta), 6), round(prec, 6), -i

    return table[max(range(len(table)), key=key)]


def compare_variants(nodes: TreeNodes, X: np.ndarray, y: np.ndarray, *, holdout: float = 0.2,
                     seed: int = 0, **kwargs) -> dict[str, dict]:
    """Held-out sign metrics of every variant at one setting of the other arguments."""
    table = compare_settings(nodes, X, y, [dict(kwargs, variant=v) for v in VARIANTS], holdout=holdout, seed=seed)
    return {row["variant"]: {k: v for k, v in row.items() if k not in kwargs and k != "variant"} for row in table}


def evaluator_arrays(models: LeafModels, nodes: TreeNodes) -> dict[str, np.ndarray]:
    """The flattened tree and coefficient tables of :mod:`pipeline.model.evaluator`."""
    leaf_row = np.full(nodes.split_dim.size, -1, dtype=np.int32)
    leaf_row[models.leaves] = np.arange(models.leaves.size, dtype=np.int32)
    return {
        "split_dim": np.maximum(nodes.split_dim, 0),
        "split_value": np.nan_to_num(nodes.split_value, nan=0.0),
        "children": nodes.children,
        "leaf_row": leaf_row,
        "center": models.center,
        "inv_half_width": models.inv_half_width,
        "coef": models.coef,
        "lower": nodes.lower[0],
        "upper": nodes.upper[0],
    }
