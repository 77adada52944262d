"""Put a fast box tree in front of a slow classifier: boxes it is sure of answer a constant, the rest ask it.

The classifier (:class:`pipeline.model.classifier.StepClassifier`, ~10 us per step: hundreds of trees) knows where
the frontier of {f > 0} is; a planner needs about a microsecond. Most of the step box is far from the frontier, and
querying the classifier costs no walked step, so a box tree can learn where the classifier's answer is certain:

* every box gets ``probes`` uniform points and the ``anchors`` that lie in it (the walked samples the classifier was
  trained on: adaptive sampling put them along the frontier, including its thin parts that uniform probes miss),
  labelled with the classifier's log-odds s;
* a box is **certain** when all its points have one sign with |s| >= ``confident``; it answers the mean of its
  clipped values, a constant;
* uncertain boxes are halved (longest side relative to the root box, at its middle; points in a half are kept and
  topped up to ``probes`` uniform ones), largest first, until their total volume is at most ``exact_volume`` of the
  step box or the tree has ``max_leaves`` leaves; boxes larger than ``2 ** -min_depth`` of the root are always
  split. The uncertain boxes left are **exact** leaves: the evaluator runs the classifier's trees there.

So the evaluator's answer is the classifier's own (clipped) log-odds wherever the classifier is unsure, and a
constant of the same sign where ``probes`` + anchors found it sure; the share of test steps where the two differ is
measured by the fit stage on fresh points (docs/results.md). A small region of the other sign inside a certain box
that no probe and no training sample touched is the one way the copy can be wrong.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pipeline import validation
from pipeline.model.leaf_models import n_features


@dataclass(frozen=True)
class GatedTree:
    """A box tree in the evaluator's layout (m nodes, L leaves, d dimensions, P quadratic coefficients).

    Attributes:
        split_dim (m,) int, split_value (m,), children (m, 2) int (-1, -1 at leaves), leaf_row (m,) int (-1 at inner
        nodes); center, inv_half_width (L, d); coef (L, P) (constants: only coef[:, 0] is non-zero);
        exact (L,) bool: the leaf asks the classifier.
        exact_volume: share of the step box covered by exact leaves.
        teacher_queries: classifier evaluations spent.
    """

    split_dim: np.ndarray
    split_value: np.ndarray
    children: np.ndarray
    leaf_row: np.ndarray
    center: np.ndarray
    inv_half_width: np.ndarray
    coef: np.ndarray
    exact: np.ndarray
    exact_volume: float
    teacher_queries: int

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in ("split_dim", "split_value", "children", "leaf_row", "center",
                                              "inv_half_width", "coef")} | {"leaf_exact": self.exact}


def gate(
    teacher: Callable[[np.ndarray], np.ndarray],
    lower,
    upper,
    *,
    probes: int = 256,
    clip: float = 3.0,
    confident: float = 1.0,
    exact_volume: float = 0.02,
    max_leaves: int = 100_000,
    min_depth: int = 8,
    seed: int = 0,
    anchors=None,
    progress: Callable[[int, float], None] | None = None,
) -> GatedTree:
    """Build the gate of ``teacher`` ((n, d) points -> (n,) log-odds, > 0 positive) over the box [lower, upper].

    Args:
        probes: uniform teacher queries per box (>= 1).
        clip: constants are means of values clipped to [-clip, clip] (the evaluator clips exact answers alike).
        confident: a box is certain when every point's |value| is at least this (log-odds 1: p = 0.73).
        exact_volume: stop when the uncertain boxes cover at most this share of the box.
        max_leaves: stop at this many leaves.
        min_depth: boxes larger than 2 ** -min_depth of the root are always split.
        seed: seed of the probes.
        anchors: (k, d) points probed in every box that holds them (the training samples), or None.
        progress: called as ``progress(leaves, exact_volume)`` after every batch of splits.
    """
    lo0, hi0 = validation.as_bounds(lower, upper)
    d = lo0.size
    probes = validation.positive_int("probes", probes)
    clip = validation.positive("clip", clip)
    confident = validation.non_negative("confident", confident)
    target = validation.non_negative("exact_volume", exact_volume)
    max_leaves = validation.positive_int("max_leaves", max_leaves)
    min_depth = validation.non_negative_int("min_depth", min_depth)
    rng = np.random.default_rng(seed)
    width0 = hi0 - lo0
    queries = 0

    def label(points: np.ndarray) -> np.ndarray:
        nonlocal queries
        if points.shape[0] == 0:
            return np.empty(0)
        values = np.asarray(teacher(points), dtype=np.float64).reshape(-1)
        if values.shape != (points.shape[0],) or not np.all(np.isfinite(values)):
            raise ValueError("the teacher must return one finite value per point")
        queries += points.shape[0]
        return values

    first = lo0 + width0 * rng.random((probes, d))
    uniform0 = np.ones(probes, dtype=bool)
    if anchors is not None:
        anchors = np.asarray(anchors, dtype=np.float64).reshape(-1, d)
        anchors = anchors[np.all((anchors >= lo0) & (anchors <= hi0), axis=1)]
        first = np.concatenate([first, anchors])
        uniform0 = np.r_[uniform0, np.zeros(anchors.shape[0], dtype=bool)]
    lo, hi = [lo0.copy()], [hi0.copy()]
    split_dim, split_value, children = [-1], [np.nan], [[-1, -1]]
    # Probes are kept only for leaves that may still split (uncertain, or larger than 2 ** -min_depth): a certain
    # leaf keeps its constant alone (memory: 256 probes x d x 8 bytes per leaf otherwise, 0.8 GB at 100 000 leaves).
    points = {0: (first, label(first), uniform0)}
    value = {0: float(np.clip(points[0][1], -clip, clip).mean())}
    leaf_set = {0}

    def certain(s: np.ndarray) -> bool:
        return bool(np.all(s >= confident) or np.all(s <= -confident))

    def volume(node: int) -> float:
        return float(np.prod((hi[node] - lo[node]) / width0))

    big = {0} if volume(0) > 2.0 ** -min_depth else set()
    uncertain = {0: volume(0)} if not certain(points[0][1]) else {}
    if 0 not in big and 0 not in uncertain:
        del points[0]
    while True:
        leaves = len(leaf_set)
        total = sum(uncertain.values())
        if progress is not None:
            progress(leaves, total)
        if (total <= target and not big) or leaves >= max_leaves:
            break
        batch = max(1, leaves // 20)  # about 5 % of the leaves per teacher call; ties: lower id first
        chosen = sorted(big | set(sorted(uncertain, key=lambda n: (-uncertain[n], n))[:batch]))
        chosen = chosen[: max(1, max_leaves - leaves)]
        pending = []
        for node in chosen:
            dim = int(np.argmax((hi[node] - lo[node]) / width0))
            mid = 0.5 * (lo[node][dim] + hi[node][dim])
            split_dim[node], split_value[node] = dim, mid
            p, s, uni = points.pop(node)
            uncertain.pop(node, None)
            big.discard(node)
            leaf_set.discard(node)
            del value[node]
            kids = []
            for right in (False, True):
                clo, chi = lo[node].copy(), hi[node].copy()
                (clo if right else chi)[dim] = mid
                keep = (p[:, dim] >= mid) if right else (p[:, dim] < mid)
                draw = clo + (chi - clo) * rng.random((max(0, probes - int(np.count_nonzero(keep & uni))), d))
                kids.append(len(lo))
                pending.append((len(lo), p[keep], s[keep], uni[keep], draw))
                lo.append(clo)
                hi.append(chi)
                split_dim.append(-1)
                split_value.append(np.nan)
                children.append([-1, -1])
            children[node] = kids
        fresh = label(np.concatenate([draw for *_, draw in pending]))
        offset = 0
        for child, kp, ks, ku, draw in pending:
            k = draw.shape[0]
            cs = np.concatenate([ks, fresh[offset: offset + k]])
            offset += k
            leaf_set.add(child)
            value[child] = float(np.clip(cs, -clip, clip).mean())
            size = volume(child)
            if size > 2.0 ** -min_depth:
                big.add(child)
            if not certain(cs):
                uncertain[child] = size
            if child in big or child in uncertain:
                points[child] = (np.concatenate([kp, draw]), cs, np.r_[ku, np.ones(k, dtype=bool)])

    m = len(lo)
    leaf_ids = sorted(leaf_set)
    leaf_row = np.full(m, -1, dtype=np.int64)
    leaf_row[leaf_ids] = np.arange(len(leaf_ids))
    lo_a, hi_a = np.array(lo)[leaf_ids], np.array(hi)[leaf_ids]
    coef = np.zeros((len(leaf_ids), n_features(d)))
    coef[:, 0] = [value[n] for n in leaf_ids]
    return GatedTree(
        split_dim=np.array(split_dim, dtype=np.int64),
        split_value=np.array(split_value, dtype=np.float64),
        children=np.array(children, dtype=np.int64),
        leaf_row=leaf_row,
        center=0.5 * (lo_a + hi_a),
        inv_half_width=2.0 / (hi_a - lo_a),
        coef=coef,
        exact=np.array([n in uncertain for n in leaf_ids], dtype=bool),
        exact_volume=float(sum(uncertain.values())),
        teacher_queries=queries,
    )
