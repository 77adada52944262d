"""Adaptive box tree: recursive stratified sampling that spends samples on the frontier of {f > 0}.

The method of the paper (section II-C) and of the 2010 HRP-2 study that preceded it:

* the tree divides the input box into disjoint boxes by halving; the split dimension cycles with the depth
  (depth mod d), so every box is a scaled copy of the root's shape. A leaf splits when it holds more than
  ``k_max`` samples (children that still hold more split again, down to ``max_depth``);
* leaves are **frontier** boxes (samples of both signs, or no sample) or **regular** boxes (one sign only), the
  sign being f > 0 (feasible) versus f <= 0;
* confidence (``confidence="original"``): regular leaf (samples / volume) x min |f| over its samples; frontier leaf
  samples / volume; an empty leaf inherits half the confidence its parent had when it split. Volumes are relative
  to the root box;
  Known behaviour of this rule: a regular leaf holding one sample with a tiny |f| (right next to the frontier)
  keeps a low confidence however many samples it gets, since min |f| can only decrease; it is refined a few
  levels deeper than its neighbours (clusters of a few dozen samples in 2-D). A variant that moved such
  "uncertifiable" regular leaves to the frontier set was tried and was worse on the benchmark; it was dropped;
* each pick: with probability ``rho_boost`` the frontier set, otherwise the regular set (the other one if that set
  is empty); in that set the leaf of **lowest confidence** gets a new sample, placed by approximate **farthest
  point sampling**: ``candidates`` uniform points in the box, keep the one farthest (in coordinates scaled to the
  box) from the samples already in the leaf (the parent's samples for an empty leaf).

Batches: f is evaluated ``batch`` points at a time so that parallel workers stay busy. A round makes ``batch``
picks in sequence against the tree as it is at the start of the round; a leaf already picked in the round is not
picked again while the chosen set has another leaf (otherwise it is, and its farthest-point sampling then also
keeps away from the round's earlier points in it). The result depends only on the seed, the batch size and the
inputs: the random stream is consumed in a fixed order.

Lookahead (``refine(..., lookahead=True)``, opt-in): round r + 1 is proposed from the tree as it is before round r's
values are in, round r's points counting as the new round's own (their leaves already picked, the farthest-point
sampling keeping away from them); a pool of workers then evaluates round r + 1 while the tree inserts round r and
proposes round r + 2. A variant of the rule, not an implementation detail: its trees differ from the plain rule's
(``benchmarks/bench_lookahead.py`` compares their accuracy).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from pipeline import validation

CONFIDENCE_RULES = ("original",)
MAX_DIM = 8


def default_k_max(dim: int) -> int:
    """2 d. Small leaves concentrate the samples at the frontier fastest (``benchmarks/bench_tree.py``: in 4-D at
    4000 samples, 23 % of the samples within 0.04 of the frontier with k_max = 4, 10 % with k_max = 30, 15 % for
    uniform sampling); leaf models borrow their neighbours' samples where a leaf has too few."""
    return 2 * dim


@dataclass(frozen=True, eq=False)
class TreeNodes:
    """The nodes of a box tree, as a structure of arrays: m nodes in creation order (node 0 the root), d dimensions.

    Attributes:
        lower, upper: (m, d) float64, the node boxes (in the units of the tree's input box).
        split_dim: (m,) int64, the dimension an inner node halves; -1 at leaves.
        split_value: (m,) float64, where it halves it (points with x[split_dim] >= split_value go right); NaN at
            leaves.
        children: (m, 2) int64, the (left, right) child ids of an inner node; (-1, -1) at leaves.
        parent: (m,) int64, the parent id; -1 at the root.
        depth: (m,) int64, 0 at the root.

    The content of a tree file's group ``nodes`` (:mod:`pipeline.sampling.tree_file`), in field order. ``ValueError``
    for arrays whose shapes do not fit together or whose leaves disagree (split_dim -1 exactly where children are).
    """

    lower: np.ndarray
    upper: np.ndarray
    split_dim: np.ndarray
    split_value: np.ndarray
    children: np.ndarray
    parent: np.ndarray
    depth: np.ndarray

    def __post_init__(self) -> None:
        m = self.split_dim.shape[0] if self.split_dim.ndim == 1 else -1
        d = self.lower.shape[1] if self.lower.ndim == 2 else -1
        shapes = {"split_dim": ((m,), "(m,)"), "lower": ((m, d), "(m, d)"), "upper": ((m, d), "(m, d)"),
                  "split_value": ((m,), "(m,)"), "children": ((m, 2), "(m, 2)"), "parent": ((m,), "(m,)"),
                  "depth": ((m,), "(m,)")}
        for name, (shape, text) in shapes.items():
            if getattr(self, name).shape != shape or m < 1 or d < 1:
                raise ValueError(f"tree nodes: {name!r} must be {text} for m >= 1 nodes in d >= 1 dimensions, got "
                                 f"{getattr(self, name).shape} (split_dim {self.split_dim.shape}, lower "
                                 f"{self.lower.shape})")
        if not np.array_equal(self.split_dim < 0, self.children[:, 0] < 0):
            raise ValueError("tree nodes: the leaves of 'split_dim' (-1) and of 'children' (-1) differ")

    @property
    def leaves(self) -> np.ndarray:
        """Node ids of the leaves, increasing."""
        return np.flatnonzero(self.children[:, 0] < 0)

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays by name, in field order (the order a file stores them in)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass
class _Nodes:
    """Growable per-node arrays (structure of arrays)."""

    lower: np.ndarray
    upper: np.ndarray
    split_dim: np.ndarray
    split_value: np.ndarray
    children: np.ndarray
    parent: np.ndarray
    depth: np.ndarray
    inherited: np.ndarray
    count: np.ndarray
    n_pos: np.ndarray
    min_abs: np.ndarray
    volume: np.ndarray


class BoxTree:
    """The tree: disjoint boxes, their samples, the frontier/regular sets and the confidences.

    Attributes:
        lower, upper: (d,) root box.
        k_max: a leaf splits when it holds more than ``k_max`` samples.
        max_depth: leaves at this depth never split.
        X: (n, d) every sample inserted, in insertion order; y: (n,) its f values.
    """

    def __init__(self, lower, upper, *, k_max: int | None = None, max_depth: int | None = None,
                 confidence: str = "original"):
        lo, hi = validation.as_bounds(lower, upper)
        d = lo.size
        if d > MAX_DIM:
            raise ValueError(f"BoxTree supports 1 to {MAX_DIM} dimensions, got {d}")
        if confidence not in CONFIDENCE_RULES:
            raise ValueError(f"confidence must be one of {', '.join(CONFIDENCE_RULES)}, got {confidence!r}")
        self.lower, self.upper, self.dim = lo, hi, d
        self.k_max = validation.positive_int("k_max", k_max if k_max is not None else default_k_max(d))
        self.max_depth = validation.positive_int("max_depth", max_depth if max_depth is not None else 12 * d)
        self.confidence_rule = confidence
        self._n_nodes = 0
        self._nodes = self._alloc(64)
        self._leaf_samples: dict[int, list[int]] = {}
        self._X = np.empty((256, d))
        self._y = np.empty(256)
        self._n = 0
        self._new_node(lo, hi, parent=-1, depth=0, inherited=0.0)

    # ----------------------------------------------------------------------------------------- storage
    def _alloc(self, capacity: int) -> _Nodes:
        d = self.dim
        return _Nodes(
            lower=np.empty((capacity, d)), upper=np.empty((capacity, d)),
            split_dim=np.full(capacity, -1, dtype=np.int64), split_value=np.full(capacity, np.nan),
            children=np.full((capacity, 2), -1, dtype=np.int64), parent=np.full(capacity, -1, dtype=np.int64),
            depth=np.zeros(capacity, dtype=np.int64), inherited=np.zeros(capacity),
            count=np.zeros(capacity, dtype=np.int64), n_pos=np.zeros(capacity, dtype=np.int64),
            min_abs=np.full(capacity, np.inf), volume=np.zeros(capacity),
        )

    def _new_node(self, lo, hi, parent: int, depth: int, inherited: float) -> int:
        if self._n_nodes == self._nodes.count.size:
            bigger = self._alloc(2 * self._n_nodes)
            for name in bigger.__dataclass_fields__:
                getattr(bigger, name)[: self._n_nodes] = getattr(self._nodes, name)[: self._n_nodes]
            self._nodes = bigger
        i = self._n_nodes
        nd = self._nodes
        nd.lower[i], nd.upper[i] = lo, hi
        nd.parent[i], nd.depth[i], nd.inherited[i] = parent, depth, inherited
        nd.volume[i] = np.prod((nd.upper[i] - nd.lower[i]) / (self.upper - self.lower))
        self._n_nodes += 1
        self._leaf_samples[i] = []
        return i

    @property
    def X(self) -> np.ndarray:
        """(n, d) all samples, in insertion order."""
        return self._X[: self._n]

    @property
    def y(self) -> np.ndarray:
        """(n,) f at the samples."""
        return self._y[: self._n]

    @property
    def n_nodes(self) -> int:
        return self._n_nodes

    def node_arrays(self) -> TreeNodes:
        """The tree's nodes as they are now (copies of the arrays)."""
        nd, m = self._nodes, self._n_nodes
        return TreeNodes(**{f.name: getattr(nd, f.name)[:m].copy() for f in fields(TreeNodes)})

    # ----------------------------------------------------------------------------------------- sets
    def leaves(self) -> np.ndarray:
        """Node ids of the leaves, increasing."""
        return np.flatnonzero(self._nodes.children[: self._n_nodes, 0] < 0)

    def _is_frontier(self, nodes: np.ndarray) -> np.ndarray:
        """Empty leaves or leaves with samples of both signs."""
        nd = self._nodes
        count, pos = nd.count[nodes], nd.n_pos[nodes]
        return (count == 0) | ((pos > 0) & (pos < count))

    def frontier_leaves(self) -> np.ndarray:
        """Leaves with samples of both signs, or none."""
        leaves = self.leaves()
        return leaves[self._is_frontier(leaves)]

    def regular_leaves(self) -> np.ndarray:
        """Leaves whose samples all have the same sign."""
        leaves = self.leaves()
        return leaves[~self._is_frontier(leaves)]

    def volume(self, nodes: np.ndarray) -> np.ndarray:
        """Volumes of ``nodes`` relative to the root box."""
        return self._nodes.volume[nodes]

    def confidence(self, nodes: np.ndarray) -> np.ndarray:
        """Confidence of the leaves ``nodes`` (see the module docstring)."""
        nodes = np.asarray(nodes, dtype=np.int64)
        nd = self._nodes
        count = nd.count[nodes]
        density = count / self.volume(nodes)
        regular = ~self._is_frontier(nodes)
        out = np.where(regular, density * np.where(regular, nd.min_abs[nodes], 0.0), density)
        return np.where(count == 0, nd.inherited[nodes], out)

    def inherited(self, nodes: np.ndarray) -> np.ndarray:
        """The confidence each of ``nodes`` inherited when its parent split (half the parent's; 0 for the root):
        an empty leaf's confidence."""
        return self._nodes.inherited[np.asarray(nodes, dtype=np.int64)].copy()

    def leaf_samples(self, leaf: int) -> np.ndarray:
        """Indices into X / y of the samples in ``leaf``."""
        return np.asarray(self._leaf_samples.get(int(leaf), []), dtype=np.int64)

    def leaf_bounds(self, leaf: int) -> tuple[np.ndarray, np.ndarray]:
        return self._nodes.lower[leaf].copy(), self._nodes.upper[leaf].copy()

    # ----------------------------------------------------------------------------------------- queries
    def locate(self, points) -> np.ndarray:
        """Leaf id containing each of ``points`` (n, d) (points outside the root go to the nearest boundary leaf)."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        if p.shape[1] != self.dim:
            raise ValueError(f"points must have {self.dim} coordinates, got shape {p.shape}")
        nd = self._nodes
        node = np.zeros(p.shape[0], dtype=np.int64)
        active = nd.children[node, 0] >= 0
        while active.any():
            idx = np.flatnonzero(active)
            cur = node[idx]
            dims = nd.split_dim[cur]
            go_right = p[idx, dims] >= nd.split_value[cur]
            node[idx] = nd.children[cur, go_right.astype(np.int64)]
            active[idx] = nd.children[node[idx], 0] >= 0
        return node

    def predict_sign(self, points) -> np.ndarray:
        """Leaf-majority rule: True where most samples of the point's leaf are feasible (ties and empty leaves:
        the nearest sample's sign, in coordinates scaled to the root box)."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        leaves = self.locate(p)
        nd = self._nodes
        count, pos = nd.count[leaves], nd.n_pos[leaves]
        out = 2 * pos > count
        undecided = 2 * pos == count
        if undecided.any():
            out[undecided] = nearest_sample_sign(self, p[undecided])
        return out

    # ----------------------------------------------------------------------------------------- updates
    def insert(self, X, y) -> None:
        """Add samples X (m, d), y (m,) and split the leaves that now hold more than ``k_max``.

        Raises ``ValueError`` for shapes that do not match or non-finite values (nothing is inserted then).
        """
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        y = np.asarray(y, dtype=np.float64).reshape(-1)
        if X.shape[1] != self.dim or X.shape[0] != y.size:
            raise ValueError(f"insert needs X (m, {self.dim}) and y (m,), got {X.shape} and {y.shape}")
        if not np.all(np.isfinite(X)) or not np.all(np.isfinite(y)):
            raise ValueError("insert: non-finite sample or value; nothing inserted")
        if np.any(X < self.lower) or np.any(X > self.upper):
            raise ValueError("insert: sample outside the tree's box; nothing inserted")
        m = X.shape[0]
        if self._n + m > self._X.shape[0]:
            cap = max(2 * self._X.shape[0], self._n + m)
            self._X = np.concatenate([self._X[: self._n], np.empty((cap - self._n, self.dim))])
            self._y = np.concatenate([self._y[: self._n], np.empty(cap - self._n)])
        first = self._n
        self._X[first: first + m], self._y[first: first + m] = X, y
        self._n += m
        leaves = self.locate(X)
        touched = []
        for i, leaf in enumerate(leaves.tolist()):
            self._leaf_samples[leaf].append(first + i)
            touched.append(leaf)
        for leaf in dict.fromkeys(touched):
            self._refresh(leaf)
            self._split_if_needed(leaf)

    def _refresh(self, leaf: int) -> None:
        idx = self._leaf_samples[leaf]
        nd = self._nodes
        values = self._y[idx]
        nd.count[leaf] = len(idx)
        nd.n_pos[leaf] = int(np.count_nonzero(values > 0))
        nd.min_abs[leaf] = float(np.abs(values).min()) if len(idx) else np.inf

    def _split_if_needed(self, leaf: int) -> None:
        stack = [leaf]
        nd = self._nodes
        while stack:
            node = stack.pop()
            if len(self._leaf_samples[node]) <= self.k_max or nd.depth[node] >= self.max_depth:
                continue
            dim = int(nd.depth[node] % self.dim)
            lo, hi = nd.lower[node].copy(), nd.upper[node].copy()
            mid = 0.5 * (lo[dim] + hi[dim])
            inherited = 0.5 * float(self.confidence(np.array([node]))[0])
            left_hi, right_lo = hi.copy(), lo.copy()
            left_hi[dim], right_lo[dim] = mid, mid
            depth = int(nd.depth[node]) + 1
            left = self._new_node(lo, left_hi, node, depth, inherited)
            right = self._new_node(right_lo, hi, node, depth, inherited)
            nd = self._nodes  # may have been reallocated
            nd.split_dim[node], nd.split_value[node] = dim, mid
            nd.children[node] = (left, right)
            samples = self._leaf_samples.pop(node)
            goes_right = self._X[samples, dim] >= mid
            self._leaf_samples[left] = [s for s, r in zip(samples, goes_right) if not r]
            self._leaf_samples[right] = [s for s, r in zip(samples, goes_right) if r]
            nd.count[node] = len(samples)  # keep the parent's stats (for the record)
            for child in (left, right):
                self._refresh(child)
                stack.append(child)

    # ----------------------------------------------------------------------------------------- sampling
    def pick_leaves(self, count: int, rho_boost: float, rng: np.random.Generator,
                    busy: frozenset[int] | set[int] = frozenset()) -> list[int]:
        """``count`` leaves for the next round (see the module docstring for the rule). Leaves in ``busy`` (those of
        a round still being evaluated) count as already picked in this round: a set without other leaves hands the
        pick to the other set, and once both are exhausted the picks start again from the lowest confidence, busy
        leaves included, as the plain rule does within a round."""
        leaves = self.leaves()
        conf = self.confidence(leaves)
        frontier = self._is_frontier(leaves)
        def lowest(among: np.ndarray | None) -> dict[bool, list[int]]:
            """Per set, its ``count`` leaves of lowest confidence (of those ``among`` selects; None: all), ties by
            node id (leaves are sorted by id): a round takes at most ``count`` from each set, so only those are
            ordered (the head of a stable full sort)."""
            front, regular = (frontier, ~frontier) if among is None else (frontier & among, ~frontier & among)
            return {True: _lowest(leaves[front], conf[front], count),
                    False: _lowest(leaves[regular], conf[regular], count)}

        # With busy leaves the order over all leaves is only needed at a wrap, rarely: made then.
        every = None if busy else lowest(None)
        order = every if every is not None else lowest(
            ~np.isin(leaves, np.fromiter(busy, dtype=np.int64, count=len(busy))))
        position = {True: 0, False: 0}
        chosen: list[int] = []
        for _ in range(count):
            want = bool(rng.random() < rho_boost)
            for which in (want, not want):
                if position[which] < len(order[which]):
                    chosen.append(order[which][position[which]])
                    position[which] += 1
                    break
            else:  # both sets exhausted in this round: start again from the lowest confidence
                if every is None:  # busy leaves included from now on, both sets counted as exhausted
                    order = every = lowest(None)
                    position = {True: len(every[True]), False: len(every[False])}
                which = want if order[want] else not want
                position[which] = 0
                chosen.append(order[which][0])
                position[which] = 1
        return chosen

    def farthest_point(self, leaf: int, rng: np.random.Generator, candidates: int, extra: list[np.ndarray],
                       margin: float = 0.0) -> np.ndarray:
        """A new point in ``leaf``: of ``candidates`` uniform draws, the farthest from the samples in the leaf's box
        grown by ``margin`` box widths on every side (0: the leaf's own samples only, which pushes new points onto
        the faces, next to the neighbours' samples)."""
        lo, hi = self._nodes.lower[leaf], self._nodes.upper[leaf]
        cand = lo + (hi - lo) * rng.random((candidates, self.dim))
        if margin > 0.0:
            grow = margin * (hi - lo)
            X = self._X[: self._n]
            idx = np.flatnonzero(np.all((X >= lo - grow) & (X <= hi + grow), axis=1)).tolist()
        else:
            idx = self._leaf_samples[leaf]
        if not idx and self._nodes.parent[leaf] >= 0:
            parent = int(self._nodes.parent[leaf])
            idx = [s for child in self._nodes.children[parent] for s in self._leaf_samples.get(int(child), [])]
        existing = [self._X[idx]] if idx else []
        existing += [e[None, :] for e in extra]
        if not existing:
            return cand[0]
        pts = np.concatenate(existing)
        scale = hi - lo
        diff = (cand[:, None, :] - pts[None, :, :]) / scale
        nearest = np.min(np.einsum("cpd,cpd->cp", diff, diff), axis=1)
        return cand[int(np.argmax(nearest))]

    def propose(self, count: int, rho_boost: float, rng: np.random.Generator, candidates: int = 40,
                margin: float = 0.0, in_flight: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Points (count, d) for the next round and the leaves they were drawn for.

        ``in_flight`` (k, d): points of a round not inserted yet (still being evaluated). Their leaves count as
        already picked in this round, and the farthest-point sampling keeps away from them as from the round's own
        earlier points."""
        busy = np.empty((0, self.dim)) if in_flight is None else np.asarray(in_flight, dtype=np.float64)
        busy_leaves = frozenset(self.locate(busy).tolist()) if busy.shape[0] else frozenset()
        leaves = self.pick_leaves(count, rho_boost, rng, busy_leaves)
        points: list[np.ndarray] = []
        per_leaf: dict[int, list[np.ndarray]] = {}
        for leaf in leaves:
            if leaf not in per_leaf:  # the points in flight in the leaf's box (grown by the margin) count as its own
                per_leaf[leaf] = list(busy[self._in_box(busy, leaf, margin)]) if busy.shape[0] else []
            p = self.farthest_point(leaf, rng, candidates, per_leaf[leaf], margin)
            per_leaf[leaf].append(p)
            points.append(p)
        return np.array(points), np.array(leaves, dtype=np.int64)

    def _in_box(self, points: np.ndarray, leaf: int, margin: float) -> np.ndarray:
        """Which of ``points`` (k, d) lie in ``leaf``'s box grown by ``margin`` box widths on every side."""
        lo, hi = self._nodes.lower[leaf], self._nodes.upper[leaf]
        grow = margin * (hi - lo)
        return np.all((points >= lo - grow) & (points <= hi + grow), axis=1)


def _lowest(ids: np.ndarray, values: np.ndarray, count: int) -> list[int]:
    """The ``count`` ids of lowest value in increasing value, ties by position: the head of a stable argsort."""
    if ids.size > count:
        kth = np.partition(values, count - 1)[count - 1]
        keep = np.flatnonzero(values <= kth)  # in position order; the stable sort keeps ties in it
        ids, values = ids[keep], values[keep]
    return ids[np.argsort(values, kind="stable")][:count].tolist()


def nearest_sample_sign(tree: BoxTree, points: np.ndarray) -> np.ndarray:
    """True where the nearest sample (coordinates scaled to the root box) is feasible."""
    import scipy.spatial

    scale = tree.upper - tree.lower
    kd = scipy.spatial.cKDTree(tree.X / scale)
    _, idx = kd.query(np.atleast_2d(points) / scale)
    return tree.y[idx] > 0


def _checked(answer, points: np.ndarray) -> np.ndarray:
    """f's answer for ``points``, waited for if it is pending (anything with ``result()``), checked: shape (n,),
    finite."""
    values = np.asarray(answer.result() if hasattr(answer, "result") else answer, dtype=np.float64)
    if values.shape != (points.shape[0],):
        raise ValueError(f"f returned shape {values.shape} for {points.shape[0]} points; expected ({points.shape[0]},)")
    bad = ~np.isfinite(values)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"f returned a non-finite value {values[i]} at {points[i].tolist()}; nothing inserted")
    return values


class Rounds:
    """Evaluate f on a round of points, insert them into ``tree``, count them (``used``) and report them to
    ``on_round(tree, round index, points, values)``: the loop body every sampler shares."""

    def __init__(self, tree: BoxTree, f: Callable, on_round: Callable | None) -> None:
        self.tree, self.f, self.on_round = tree, f, on_round
        self.used = 0
        self.index = 0

    def __call__(self, points: np.ndarray) -> None:
        self.finish(points, self.f(points))

    def finish(self, points: np.ndarray, answer) -> None:
        """Insert ``points`` with f's ``answer`` for them (values, or pending values: waited for here)."""
        values = _checked(answer, points)
        self.tree.insert(points, values)
        self.used += points.shape[0]
        if self.on_round is not None:
            self.on_round(self.tree, self.index, points, values)
        self.index += 1

    def start(self, initial, budget: int, rng: np.random.Generator) -> None:
        """Insert given samples ``(X, y)``, or evaluate ``initial`` uniform points (None: min(budget, 2^d + 1))."""
        tree = self.tree
        if isinstance(initial, tuple):
            tree.insert(*initial)
            return
        n0 = min(budget, 2 ** tree.dim + 1) if initial is None else validation.positive_int("initial", initial)
        self(tree.lower + (tree.upper - tree.lower) * rng.random((min(n0, budget), tree.dim)))


def refine(
    f: Callable[[np.ndarray], object],
    lower,
    upper,
    budget: int,
    *,
    rho_boost: float = 0.5,
    k_max: int | None = None,
    batch: int = 1,
    seed: int = 0,
    initial=None,
    candidates: int = 40,
    fps_margin: float = 0.0,
    confidence: str = "original",
    max_depth: int | None = None,
    on_round: Callable[[BoxTree, int, np.ndarray, np.ndarray], None] | None = None,
    lookahead: bool = False,
) -> BoxTree:
    """Build a :class:`BoxTree` by adaptive sampling of ``f`` in the box [lower, upper].

    Args:
        f: vectorised callable, (n, d) points -> (n,) finite values (or, with ``lookahead``, pending ones); f > 0 is
            the "positive" (feasible) side.
        lower, upper: (d,) box, 1 <= d <= 8.
        budget: number of evaluations of f made here (initial uniform points included; given samples not).
        rho_boost: probability of sampling the frontier set rather than the regular set, in [0, 1].
        k_max: split threshold (default 2 d).
        batch: points evaluated per call of f (one round).
        seed: seed of every random choice.
        initial: None (``min(budget, 2 ** d + 1)`` uniform points first), an int (that many uniform points), or
            ``(X, y)`` samples already evaluated (inserted as they are).
        candidates: uniform candidates per farthest-point sampling.
        fps_margin: the farthest-point sampling keeps away from the samples in the leaf's box grown by this many
            box widths on every side (0: only the leaf's own samples).
        on_round: called after each round with (tree, round index, points, values).
        lookahead: propose each round from the tree one round behind, before the previous round's values are in
            (its points count as the round's own: their leaves already picked, the farthest-point sampling keeping
            away from them). ``f`` may then answer with pending values (an object with ``result()``, and
            ``cancel()`` if it can be called off, such as a ``concurrent.futures.Future``), and evaluates round r + 1
            while the tree is busy with round r: no wait between rounds.

    Raises:
        ValueError: bad parameters, or f returning the wrong shape or non-finite values (nothing inserted).
    """
    budget = validation.positive_int("budget", budget)
    if not isinstance(lookahead, (bool, np.bool_)):
        raise ValueError(f"lookahead must be true or false, got {lookahead!r}")
    rho = validation.finite("rho_boost", rho_boost)
    if not 0.0 <= rho <= 1.0:
        raise ValueError(f"rho_boost must be in [0, 1], got {rho}")
    batch = validation.positive_int("batch", batch)
    candidates = validation.positive_int("candidates", candidates)
    fps_margin = validation.non_negative("fps_margin", fps_margin)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    tree = BoxTree(lower, upper, k_max=k_max, max_depth=max_depth, confidence=confidence)
    rng = np.random.default_rng(seed)
    rounds = Rounds(tree, f, on_round)
    rounds.start(initial, budget, rng)
    if not lookahead:
        while rounds.used < budget:
            points, _ = tree.propose(min(batch, budget - rounds.used), rho, rng, candidates, fps_margin)
            rounds(points)
        return tree
    # One round ahead: round r + 1 is proposed and handed to f before round r's values are waited for, so an f that
    # answers later (a pool of workers) evaluates it while the tree proposes the next. The rule never looks at
    # whether an answer is ready, so the tree is the same for every f.
    flight = upcoming = None  # (points, f's answer) of the rounds handed to f and not inserted yet
    planned = rounds.used
    try:
        while planned < budget or flight is not None:
            upcoming = None
            if planned < budget:
                points, _ = tree.propose(min(batch, budget - planned), rho, rng, candidates, fps_margin,
                                         in_flight=None if flight is None else flight[0])
                upcoming = (points, f(points))
                planned += points.shape[0]
            if flight is not None:
                rounds.finish(*flight)
            flight = upcoming
    finally:  # after a failure, the rounds handed to f and never waited for are called off where they can be
        for handed in (flight, upcoming):
            if handed is not None and handed[1] is not None and hasattr(handed[1], "cancel"):
                handed[1].cancel()
    return tree
