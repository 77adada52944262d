"""The box tree: structure invariants, the paper's definitions, determinism, and learning analytic frontiers."""

from dataclasses import replace

import numpy as np
import pytest

from pipeline.sampling import analytic
from pipeline.sampling.tree import BoxTree, TreeNodes, default_k_max, nearest_sample_sign, refine


def _grown_tree(d=2, n=400, seed=0, k_max=6):
    rng = np.random.default_rng(seed)
    f = analytic.ball(d)
    tree = BoxTree(np.zeros(d), np.ones(d), k_max=k_max)
    for _ in range(4):
        X = rng.random((n // 4, d))
        tree.insert(X, f(X))
    return tree


def test_leaves_partition_the_box_and_hold_their_samples():
    tree = _grown_tree()
    leaves = tree.leaves()
    assert tree.volume(leaves).sum() == pytest.approx(1.0)
    nodes = tree.node_arrays()
    seen = []
    for leaf in leaves:
        idx = tree.leaf_samples(leaf)
        seen += idx.tolist()
        lo, hi = nodes.lower[leaf], nodes.upper[leaf]
        assert np.all((tree.X[idx] >= lo) & (tree.X[idx] <= hi))
        assert idx.size <= tree.k_max
    assert sorted(seen) == list(range(tree.X.shape[0]))
    # Halving, cycling through the dimensions: a node at depth k splits dimension k mod d at its middle.
    inner = np.flatnonzero(nodes.split_dim >= 0)
    assert np.all(nodes.split_dim[inner] == nodes.depth[inner] % 2)
    mid = 0.5 * (nodes.lower[inner, nodes.split_dim[inner]] + nodes.upper[inner, nodes.split_dim[inner]])
    np.testing.assert_allclose(nodes.split_value[inner], mid)
    located = tree.locate(tree.X)
    for leaf in leaves:
        assert set(np.flatnonzero(located == leaf).tolist()) == set(tree.leaf_samples(leaf).tolist())


def test_frontier_regular_and_confidence_follow_the_definitions():
    tree = _grown_tree()
    frontier, regular = set(tree.frontier_leaves().tolist()), set(tree.regular_leaves().tolist())
    assert frontier.isdisjoint(regular) and frontier | regular == set(tree.leaves().tolist())
    nodes = tree.node_arrays()
    for leaf in tree.leaves():
        y = tree.y[tree.leaf_samples(leaf)]
        vol = np.prod(nodes.upper[leaf] - nodes.lower[leaf])  # root is the unit cube
        both = y.size == 0 or (np.any(y > 0) and np.any(y <= 0))
        assert (leaf in frontier) == both
        conf = tree.confidence([leaf])[0]
        if y.size == 0:
            parent = nodes.parent[leaf]
            assert conf == pytest.approx(tree.inherited([leaf])[0])
            assert tree.inherited([leaf])[0] >= 0 and parent >= 0
        elif both:
            assert conf == pytest.approx(y.size / vol)
        else:
            assert conf == pytest.approx(y.size / vol * np.abs(y).min())


def test_empty_child_inherits_half_its_parent_confidence():
    tree = BoxTree([0, 0], [1, 1], k_max=2)
    # Three samples on the left half, mixed signs: the root splits along x; the right child is empty.
    tree.insert([[0.1, 0.1], [0.2, 0.5], [0.3, 0.9]], [1.0, -1.0, 1.0])
    left, right = tree.node_arrays().children[0]
    root_conf = 3 / 1.0  # frontier: samples / volume
    assert tree.confidence([right])[0] == pytest.approx(root_conf / 2)
    assert right in tree.frontier_leaves()


def test_rho_boost_one_picks_frontier_leaves_first():
    tree = _grown_tree()
    rng = np.random.default_rng(0)
    picks = tree.pick_leaves(5, 1.0, rng)
    frontier = tree.frontier_leaves()
    conf = tree.confidence(frontier)
    expected = frontier[np.argsort(conf, kind="stable")][:5]
    assert picks == expected.tolist()
    regular = tree.regular_leaves()
    picks = tree.pick_leaves(3, 0.0, rng)
    assert picks == regular[np.argsort(tree.confidence(regular), kind="stable")][:3].tolist()


def test_farthest_point_sampling_keeps_away_from_existing_samples():
    tree = BoxTree([0, 0], [1, 1], k_max=100)
    tree.insert([[0.1, 0.1], [0.9, 0.9], [0.1, 0.9]], [1.0, 1.0, 1.0])
    p = tree.farthest_point(0, np.random.default_rng(0), 200, [])
    assert np.linalg.norm(p - [0.9, 0.1]) < 0.2  # the empty corner


def test_busy_leaves_count_as_already_picked():
    tree = _grown_tree()
    frontier = tree.frontier_leaves()
    ordered = frontier[np.argsort(tree.confidence(frontier), kind="stable")].tolist()
    busy = set(ordered[:2])
    assert tree.pick_leaves(3, 1.0, np.random.default_rng(0), busy) == ordered[2:5]
    # Every leaf busy: the rule as if none were.
    everything = set(tree.leaves().tolist())
    assert tree.pick_leaves(3, 1.0, np.random.default_rng(0), everything) == ordered[:3]


def test_busy_leaves_wait_until_both_sets_are_exhausted_then_the_rule_starts_over():
    """The plain rule's wrap with busy leaves counted as picked: the wanted set's free leaves, then the other set's,
    then from the lowest confidence of the wanted set again, busy leaves included."""
    tree = _grown_tree()
    frontier, regular = tree.frontier_leaves(), tree.regular_leaves()
    f_order = frontier[np.argsort(tree.confidence(frontier), kind="stable")].tolist()
    r_order = regular[np.argsort(tree.confidence(regular), kind="stable")].tolist()
    busy = set(f_order[1:]) | set(r_order[1:])  # one free leaf in each set
    picks = tree.pick_leaves(4, 1.0, np.random.default_rng(0), busy)
    assert picks == [f_order[0], r_order[0], f_order[0], f_order[1]]
    # Past the wrap the other set stays exhausted: once the frontier has been gone through again, the picks wrap once
    # more to its lowest leaf, not to the regular set's second.
    n = len(f_order)
    picks = tree.pick_leaves(n + 3, 1.0, np.random.default_rng(0), busy)
    assert picks == [f_order[0], r_order[0], *f_order, f_order[0]]
    assert tree.pick_leaves(4, 1.0, np.random.default_rng(0)) == f_order[:4]  # nothing busy: the plain rule


def test_proposal_keeps_away_from_the_points_in_flight():
    """One leaf (the root), samples in three corners, one point in flight in the fourth: the new point is the
    candidate farthest from all four, the candidates being the ones the tree's random stream draws (one draw
    for the pick, then 400 x 2 for the candidates)."""
    tree = BoxTree([0, 0], [1, 1], k_max=100)
    tree.insert([[0.1, 0.1], [0.9, 0.9], [0.1, 0.9]], [1.0, -1.0, 1.0])
    flight = np.array([[0.95, 0.05]])
    point, leaves = tree.propose(1, 1.0, np.random.default_rng(5), candidates=400, in_flight=flight)
    rng = np.random.default_rng(5)
    rng.random()
    cand = rng.random((400, 2))
    existing = np.array([[0.1, 0.1], [0.9, 0.9], [0.1, 0.9], [0.95, 0.05]])
    nearest = np.min(((cand[:, None, :] - existing[None]) ** 2).sum(axis=2), axis=1)
    np.testing.assert_array_equal(point[0], cand[np.argmax(nearest)])
    assert leaves.tolist() == [0]
    alone, _ = tree.propose(1, 1.0, np.random.default_rng(5), candidates=400)
    assert np.linalg.norm(alone[0] - flight[0]) < 0.2 < np.linalg.norm(point[0] - flight[0])  # that corner, without


class _Later:
    """Values handed back later, as a pool of workers does; counts the calls still pending."""

    waiting = 0

    def __init__(self, values):
        self.values = values
        _Later.waiting += 1

    def result(self):
        _Later.waiting -= 1
        return self.values


def test_lookahead_is_the_same_tree_whether_f_answers_now_or_later():
    f = analytic.thin_shell(3)
    now = refine(f, np.zeros(3), np.ones(3), 400, batch=8, seed=4, lookahead=True)
    seen = []

    def later(points):
        seen.append(_Later.waiting)  # how many rounds were handed out and not waited for, when this one is
        return _Later(f(points))

    after = refine(later, np.zeros(3), np.ones(3), 400, batch=8, seed=4, lookahead=True)
    np.testing.assert_array_equal(now.X, after.X)
    np.testing.assert_array_equal(now.y, after.y)
    # The initial 9 points are waited for at once; then each round is handed out while the previous one is pending.
    assert seen[:2] == [0, 0] and set(seen[2:]) == {1} and _Later.waiting == 0
    assert now.X.shape[0] == 400
    plain = refine(f, np.zeros(3), np.ones(3), 400, batch=8, seed=4)
    assert not np.array_equal(plain.X, now.X)


def test_lookahead_is_the_same_tree_when_answers_come_from_threads_at_random_times():
    import concurrent.futures
    import time

    f = analytic.ball(3)
    delays = np.random.default_rng(0)
    now = refine(f, np.zeros(3), np.ones(3), 300, batch=8, seed=6, lookahead=True)

    def slow(points):
        time.sleep(float(delays.random()) * 2e-3)
        return f(points)

    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        later = refine(lambda p: pool.submit(slow, p), np.zeros(3), np.ones(3), 300, batch=8, seed=6,
                       lookahead=True)
    np.testing.assert_array_equal(now.X, later.X)
    np.testing.assert_array_equal(now.y, later.y)


def test_lookahead_calls_off_the_round_queued_behind_a_failed_one():
    cancelled = []

    class Pending:
        def __init__(self, values, fail):
            self.values, self.fail = values, fail

        def result(self):
            if self.fail:
                raise RuntimeError("a worker died")
            return self.values

        def cancel(self):
            cancelled.append(self)

    f = analytic.ball(2)
    calls = []

    def flaky(points):
        calls.append(Pending(f(points), fail=len(calls) == 3))
        return calls[-1]

    with pytest.raises(RuntimeError, match="a worker died"):
        refine(flaky, np.zeros(2), np.ones(2), 200, batch=4, seed=0, lookahead=True)
    assert calls[4] in cancelled  # the round handed out behind the one that failed


def test_refine_is_deterministic_for_a_seed_and_batch():
    f = analytic.thin_shell(3)
    a = refine(f, np.zeros(3), np.ones(3), 300, batch=7, seed=3)
    b = refine(f, np.zeros(3), np.ones(3), 300, batch=7, seed=3)
    np.testing.assert_array_equal(a.X, b.X)
    assert a.X.shape == (300, 3) and a.y.shape == (300,)
    c = refine(f, np.zeros(3), np.ones(3), 300, batch=7, seed=4)
    assert not np.array_equal(a.X, c.X)


def test_refine_accepts_existing_samples_and_any_dimension():
    for d in (1, 8):
        f = analytic.ball(d)
        X0 = np.random.default_rng(0).random((20, d))
        tree = refine(f, np.zeros(d), np.ones(d), 50, initial=(X0, f(X0)), batch=5)
        assert tree.X.shape == (70, d)
        np.testing.assert_array_equal(tree.X[:20], X0)
        np.testing.assert_allclose(tree.y, f(tree.X))


def _uniform_tree(f, d, n):
    X = np.random.default_rng(5).random((n, d))
    tree = BoxTree(np.zeros(d), np.ones(d))
    tree.insert(X, f(X))
    return tree


@pytest.mark.parametrize("name", sorted(analytic.FUNCTIONS))
def test_2d_learns_the_sign_away_from_the_frontier_and_samples_near_it(name):
    f = analytic.FUNCTIONS[name](2)
    tree = refine(f, np.zeros(2), np.ones(2), 1500, batch=16, seed=1)
    test = np.random.default_rng(123).random((20000, 2))
    value = f(test)
    away = np.abs(value) > 0.02  # at least 2 cm (in unit-cube terms) from the frontier: f is 1-Lipschitz
    assert np.mean(nearest_sample_sign(tree, test[away]) == (value[away] > 0)) > 0.995
    assert np.mean(tree.predict_sign(test[away]) == (value[away] > 0)) > 0.97  # leaf-majority rule
    # Concentration: share of the tree's samples within 0.01 of the frontier, against the share uniform sampling
    # gets, which is the volume of that band (Monte Carlo on 20 000 independent uniform points).
    assert np.mean(np.abs(tree.y) < 0.01) > 2.0 * np.mean(np.abs(value) < 0.01)


@pytest.mark.parametrize("name", sorted(analytic.FUNCTIONS))
@pytest.mark.parametrize("d, budget, delta", [(3, 2500, 0.04), (4, 4000, 0.06), (6, 4000, 0.1)])
def test_higher_dimensions_are_no_worse_than_uniform_sampling(name, d, budget, delta):
    """At these budgets the frontier boxes of 3-6-D problems are still large, so the gain is small (see
    benchmarks/bench_tree.py); the tree must at least match uniform sampling away from the frontier."""
    f = analytic.FUNCTIONS[name](d)
    tree = refine(f, np.zeros(d), np.ones(d), budget, batch=16, seed=1)
    test = np.random.default_rng(123).random((20000, d))
    value = f(test)
    away = np.abs(value) > delta
    acc_tree = np.mean(nearest_sample_sign(tree, test[away]) == (value[away] > 0))
    acc_uniform = np.mean(nearest_sample_sign(_uniform_tree(f, d, budget), test[away]) == (value[away] > 0))
    assert acc_tree > 0.94
    assert acc_tree >= acc_uniform - 0.005


@pytest.mark.parametrize("kwargs, message", [
    (dict(budget=0), "budget"),
    (dict(budget=-3), "budget"),
    (dict(rho_boost=1.5), "rho_boost"),
    (dict(rho_boost=float("nan")), "rho_boost"),
    (dict(lower=[0, 1], upper=[1, 1]), "lower bound must be < upper"),
    (dict(lower=np.zeros(9), upper=np.ones(9)), "1 to 8"),
    (dict(batch=0), "batch"),
])
def test_bad_parameters(kwargs, message):
    args = dict(f=analytic.ball(2), lower=[0, 0], upper=[1, 1], budget=10)
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        refine(**args)


def test_bad_f_is_refused_and_nothing_inserted():
    seen = []

    def wrong_shape(x):
        return np.zeros((x.shape[0], 2))

    with pytest.raises(ValueError, match="shape"):
        refine(wrong_shape, [0, 0], [1, 1], 10)

    def nan_later(x):
        seen.append(x.shape[0])
        out = analytic.ball(2)(x)
        if len(seen) > 1:
            out[0] = np.nan
        return out

    trees = []
    with pytest.raises(ValueError, match="non-finite"):
        refine(nan_later, [0, 0], [1, 1], 30, batch=4, on_round=lambda t, *a: trees.append(t))
    assert trees and trees[-1].X.shape[0] == 5  # the initial points only: the bad round was not inserted
    tree = BoxTree([0, 0], [1, 1])
    with pytest.raises(ValueError, match="non-finite"):
        tree.insert([[0.5, 0.5]], [np.inf])
    assert tree.X.shape[0] == 0


def test_default_k_max():
    assert default_k_max(4) == 8 and default_k_max(2) == 4


def test_farthest_point_keeps_away_from_the_neighbours_samples_with_a_margin():
    """1-D, leaf [0, 0.5] holding 0.1, its neighbour [0.5, 1] holding 0.51 and more: the leaf's own samples only
    put the new point at the face (0.5, next to 0.51); with the neighbours' samples in view the farthest point of
    [0, 0.5] from {0.1, 0.51} is the midpoint 0.305."""
    tree = BoxTree(np.zeros(1), np.ones(1), k_max=2)
    tree.insert(np.array([[0.1], [0.51], [0.8], [0.9]]), np.array([1.0, 1.0, 1.0, 1.0]))
    left = int(tree.locate(np.array([[0.1]]))[0])
    lo, hi = tree.leaf_bounds(left)
    assert (lo[0], hi[0]) == (0.0, 0.5) and tree.leaf_samples(left).size == 1
    own = tree.farthest_point(left, np.random.default_rng(0), 2000, [], margin=0.0)
    wide = tree.farthest_point(left, np.random.default_rng(0), 2000, [], margin=0.5)
    assert own[0] == pytest.approx(0.5, abs=1e-3)
    assert wide[0] == pytest.approx(0.305, abs=1e-3)


def test_node_arrays_are_tree_nodes_with_the_documented_shapes():
    tree = _grown_tree(d=3)
    nodes = tree.node_arrays()
    m = tree.n_nodes
    assert isinstance(nodes, TreeNodes)
    assert nodes.lower.shape == nodes.upper.shape == (m, 3) and nodes.children.shape == (m, 2)
    assert nodes.split_dim.dtype == nodes.children.dtype == nodes.parent.dtype == nodes.depth.dtype == np.int64
    np.testing.assert_array_equal(nodes.leaves, tree.leaves())
    assert np.all(np.isnan(nodes.split_value[nodes.leaves])) and nodes.parent[0] == -1 and nodes.depth[0] == 0
    assert list(nodes.arrays()) == ["lower", "upper", "split_dim", "split_value", "children", "parent", "depth"]
    nodes.lower[0] = 7.0  # a copy: the tree is not changed
    assert tree.node_arrays().lower[0, 0] == 0.0


def test_tree_nodes_refuse_arrays_that_do_not_fit():
    nodes = _grown_tree().node_arrays()
    with pytest.raises(ValueError, match="'children' must be \\(m, 2\\)"):
        replace(nodes, children=nodes.children[:, :1])
    with pytest.raises(ValueError, match="'upper' must be \\(m, d\\)"):
        replace(nodes, upper=nodes.upper[:-1])
    split_dim = nodes.split_dim.copy()
    split_dim[nodes.leaves[0]] = 0
    with pytest.raises(ValueError, match="leaves of 'split_dim'"):
        replace(nodes, split_dim=split_dim)
