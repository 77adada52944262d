"""A fitted gradient-boosted classifier as flat arrays, and its compiled decision function (no scikit-learn).

scikit-learn's ``HistGradientBoostingClassifier`` (binary) predicts the log-odds
``baseline + sum over trees of the value of the leaf reached``, a node sending x left when
``x[feature] <= threshold``. :func:`from_sklearn` copies every tree's nodes (from the estimator's ``_predictors``
and ``_baseline_prediction``, scikit-learn internals: ``tests/model/test_ensemble.py`` checks the copy against
scikit-learn's own ``decision_function``, so a change in them fails there and not silently) into one table:

* ``feature`` (N,) int32, ``threshold`` (N,) float64, ``left``, ``right`` (N,) int32 (-1 at leaves, indices into the
  table; every tree breadth-first, so right = left + 1), ``value`` (N,) float64 (the leaf value; 0 at inner nodes);
* ``roots`` (T,) int32, the first node of every tree; ``baseline``, the constant log-odds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np


@dataclass(frozen=True)
class Ensemble:
    """Trees of a boosted binary classifier over ``n_features`` features (see the module docstring)."""

    feature: np.ndarray
    threshold: np.ndarray
    left: np.ndarray
    right: np.ndarray
    value: np.ndarray
    roots: np.ndarray
    baseline: float
    n_features: int

    def check(self) -> None:
        """``ValueError`` unless the table is a forest of valid trees (indices in range, children after parents)."""
        n = self.feature.shape[0]
        for name in ("threshold", "left", "right", "value"):
            if getattr(self, name).shape != (n,):
                raise ValueError(f"ensemble: {name} must have shape ({n},)")
        inner = self.left >= 0
        if not np.array_equal(inner, self.right >= 0):
            raise ValueError("ensemble: a node has one child")
        idx = np.arange(n)
        if np.any(self.left[inner] <= idx[inner]) or np.any(self.right[inner] <= idx[inner]) or \
                np.any(self.left[inner] >= n) or np.any(self.right[inner] >= n):
            raise ValueError("ensemble: child indices must point forward inside the table")
        if np.any(self.right[inner] != self.left[inner] + 1):
            raise ValueError("ensemble: the children of a node must be adjacent (right = left + 1)")
        if np.any((self.feature[inner] < 0) | (self.feature[inner] >= self.n_features)):
            raise ValueError("ensemble: feature index out of range")
        if self.roots.size == 0 or np.any((self.roots < 0) | (self.roots >= n)):
            raise ValueError("ensemble: root indices out of range")
        if not (np.all(np.isfinite(self.threshold[inner])) and np.all(np.isfinite(self.value))
                and np.isfinite(self.baseline)):
            raise ValueError("ensemble: non-finite thresholds or values")

    def arrays(self) -> dict[str, np.ndarray]:
        return {"ens_feature": self.feature, "ens_threshold": self.threshold, "ens_left": self.left,
                "ens_right": self.right, "ens_value": self.value, "ens_roots": self.roots}


def from_sklearn(estimator) -> Ensemble:
    """Copy a fitted binary ``HistGradientBoostingClassifier`` (numeric features, no missing values)."""
    predictors = estimator._predictors
    if any(len(per_iteration) != 1 for per_iteration in predictors):
        raise ValueError("from_sklearn: only binary classifiers (one tree per iteration)")
    feature, threshold, left, right, value, roots = [], [], [], [], [], []
    offset = 0
    for (tree,) in predictors:
        nodes = tree.nodes
        if np.any(nodes["is_categorical"]):
            raise ValueError("from_sklearn: categorical splits are not supported")
        # Breadth-first renumbering: the two children of a node are adjacent (right = left + 1), so the descent
        # can pick the child arithmetically instead of branching on the comparison.
        order = [0]
        for node in order:
            if not nodes["is_leaf"][node]:
                order += [int(nodes["left"][node]), int(nodes["right"][node])]
        order = np.array(order)
        new = np.empty(nodes.shape[0], dtype=np.int64)
        new[order] = np.arange(order.size) + offset
        nodes = nodes[order]
        leaf = nodes["is_leaf"].astype(bool)
        roots.append(offset)
        feature.append(np.where(leaf, 0, nodes["feature_idx"]).astype(np.int32))
        threshold.append(np.where(leaf, 0.0, nodes["num_threshold"]))
        left.append(np.where(leaf, -1, new[nodes["left"].astype(np.int64)]).astype(np.int32))
        right.append(np.where(leaf, -1, new[nodes["right"].astype(np.int64)]).astype(np.int32))
        value.append(np.where(leaf, nodes["value"], 0.0))
        offset += nodes.shape[0]
    ens = Ensemble(np.concatenate(feature), np.concatenate(threshold), np.concatenate(left), np.concatenate(right),
                   np.concatenate(value), np.array(roots, dtype=np.int32),
                   float(np.ravel(estimator._baseline_prediction)[0]), int(estimator.n_features_in_))
    ens.check()
    return ens


@numba.njit(cache=True)
def decision_one(features, feature, threshold, left, right, value, roots, baseline):  # pragma: no cover - compiled
    """Log-odds of one feature vector (n_features,)."""
    acc = baseline
    for t in range(roots.shape[0]):
        node = roots[t]
        while left[node] >= 0:  # right = left + 1: no branch on the comparison
            node = left[node] + (features[feature[node]] > threshold[node])
        acc += value[node]
    return acc


@numba.njit(cache=True)
def _decision(features, feature, threshold, left, right, value, roots, baseline, out):  # pragma: no cover
    for i in range(features.shape[0]):
        out[i] = decision_one(features[i], feature, threshold, left, right, value, roots, baseline)


def decision_function(ensemble: Ensemble, features: np.ndarray) -> np.ndarray:
    """(n,) log-odds of feature vectors (n, n_features)."""
    features = np.ascontiguousarray(features, dtype=np.float64)
    if features.ndim != 2 or features.shape[1] != ensemble.n_features:
        raise ValueError(f"features must be (n, {ensemble.n_features}), got {features.shape}")
    out = np.empty(features.shape[0])
    e = ensemble
    _decision(features, e.feature, e.threshold, e.left, e.right, e.value, e.roots, e.baseline, out)
    return out


TREE_NODE = np.dtype([("threshold", np.float64), ("step", np.uint32), ("feature", np.uint32)])
"""A node of the descent table (16 bytes: one load brings all a step needs): go to ``step`` + (x[feature] >
threshold). The indices are unsigned because numba indexes an array with a signed integer only after a test for a
negative index (wrap-around)."""


def self_looping(ensemble: Ensemble) -> tuple[np.ndarray, np.ndarray]:
    """The tables of :func:`decision_block`: (table (N,) of ``TREE_NODE``, depth (T,) int32). A leaf's step is its
    own index with threshold +inf, so a descent that goes on past a leaf stays on it; ``depth`` is the depth of each
    tree's deepest leaf (the number of descent steps that reaches every leaf).

    One table of 16-byte nodes, not three arrays: a single query through the trees takes 1.4x less (measured with
    the gate's queries in between, which evict the tree tables from the caches), and a compiled caller passes one
    array instead of three."""
    e = ensemble
    n = e.feature.shape[0]
    leaf = e.left < 0
    table = np.empty(n, dtype=TREE_NODE)
    table["step"] = np.where(leaf, np.arange(n), e.left)
    table["threshold"] = np.where(leaf, np.inf, e.threshold)
    table["feature"] = np.where(leaf, 0, e.feature)
    depth_of = np.zeros(n, dtype=np.int64)
    for node in range(n):  # children come after their parents (breadth-first, checked by Ensemble.check)
        if not leaf[node]:
            depth_of[e.left[node]] = depth_of[e.right[node]] = depth_of[node] + 1
    ends = np.r_[e.roots[1:], n]
    depth = np.array([depth_of[a:b].max() for a, b in zip(e.roots, ends)], dtype=np.int32)
    return table, depth


BLOCK = 8
"""Feature vectors :func:`decision_block` descends a tree with at once: independent chains of loads overlap. Fixed:
its full-block kernel is written out for eight (:func:`descend_eight`)."""


@numba.njit(cache=True, inline="always")
def descent_step(features, node, table):  # pragma: no cover - compiled
    """One branch-free descent step of a self-looping tree (:func:`self_looping`'s table): the next node, uint64."""
    at = table[node]
    return np.uint64(at.step) + np.uint64(features[at.feature] > at.threshold)


@numba.njit(cache=True)
def decision_block(features, count, table, value, roots, depth, baseline, out):
    # pragma: no cover - compiled
    """out[j] = log-odds of features[j] (BLOCK, n_features) for j < count <= BLOCK, all of them through each tree
    together, a fixed number of branch-free steps per tree (the tables of :func:`self_looping`).

    A full block keeps its BLOCK descents in eight scalars (:func:`descend_eight`); a partial block (the last of
    a batch) loops over an array. Both add the trees' values in tree order, so they give the same bits."""
    if count == BLOCK:
        _decision_full_block(features, table, value, roots, depth, baseline, out)
        return
    node = np.empty(BLOCK, dtype=np.uint64)
    acc = np.full(BLOCK, baseline)
    for t in range(roots.shape[0]):
        for j in range(count):
            node[j] = np.uint64(roots[t])
        for _ in range(depth[t]):
            for j in range(count):
                node[j] = descent_step(features[j], node[j], table)
        for j in range(count):
            acc[j] += value[node[j]]
    for j in range(count):
        out[j] = acc[j]


@numba.njit(cache=True, inline="always")
def descend_eight(f0, f1, f2, f3, f4, f5, f6, f7, n0, n1, n2, n3, n4, n5, n6, n7, steps, table):
    # pragma: no cover - compiled
    """Eight independent descents of ``steps`` branch-free steps each, node n_j with feature vector f_j, kept in
    scalars (registers: no store and reload of a node index between two steps of a chain); returns the 8 nodes."""
    for _ in range(steps):
        n0 = descent_step(f0, n0, table)
        n1 = descent_step(f1, n1, table)
        n2 = descent_step(f2, n2, table)
        n3 = descent_step(f3, n3, table)
        n4 = descent_step(f4, n4, table)
        n5 = descent_step(f5, n5, table)
        n6 = descent_step(f6, n6, table)
        n7 = descent_step(f7, n7, table)
    return n0, n1, n2, n3, n4, n5, n6, n7


@numba.njit(cache=True)
def _decision_full_block(features, table, value, roots, depth, baseline, out):
    # pragma: no cover - compiled
    """:func:`decision_block` for count == BLOCK == 8: every tree descended by the 8 vectors together."""
    f0, f1, f2, f3, f4, f5, f6, f7 = (features[0], features[1], features[2], features[3], features[4], features[5],
                                      features[6], features[7])
    acc = np.full(BLOCK, baseline)
    for t in range(roots.shape[0]):
        r = np.uint64(roots[t])
        nodes = descend_eight(f0, f1, f2, f3, f4, f5, f6, f7, r, r, r, r, r, r, r, r, depth[t], table)
        for j in range(BLOCK):
            acc[j] += value[nodes[j]]
    out[:BLOCK] = acc
