"""Tree files: the nodes written are the nodes read, as TreeNodes; missing or mismatched node arrays are refused."""

import h5py
import numpy as np
import pytest

from pipeline.sampling import analytic
from pipeline.sampling.samples_file import ARRAYS
from pipeline.sampling.tree import BoxTree
from pipeline.sampling.tree_file import NODE_ARRAYS, read_tree, write_tree
from tests.conftest import edit_sealed


@pytest.fixture
def tree_file(tmp_path):
    rng = np.random.default_rng(1)
    X = rng.random((60, 4))
    y = analytic.ball(4)(X)
    tree = BoxTree(np.zeros(4), np.ones(4), k_max=8)
    tree.insert(X, y)
    n = X.shape[0]
    given = {"id": np.arange(n), "source": np.zeros(n, dtype=np.int8), "round": np.full(n, -1, dtype=np.int32),
             "x": X, "f": y, "messages": np.array([""] * n, dtype=object)}
    samples = {k: given.get(k, np.zeros(n)) for k in ("id", "source", "round", *ARRAYS, "messages")}
    path = tmp_path / "tree.h5"
    write_tree(path, {"run": 1}, {"samples": 1}, np.zeros(4), np.ones(4), 8, tree.node_arrays(), samples)
    return path, tree


def test_nodes_round_trip(tree_file):
    path, tree = tree_file
    identity, nodes, _ = read_tree(path)
    assert identity == {"run": 1}
    for k, a in tree.node_arrays().arrays().items():
        np.testing.assert_array_equal(getattr(nodes, k), a, err_msg=k)
        assert getattr(nodes, k).dtype == a.dtype, k
    np.testing.assert_array_equal(nodes.leaves, tree.leaves())
    with h5py.File(path) as f:
        assert sorted(f["nodes"]) == sorted(NODE_ARRAYS)


def test_missing_or_mismatched_node_arrays_are_refused(tree_file):
    path, _ = tree_file
    with edit_sealed(path) as f:
        children = f["nodes/children"][...]
        del f["nodes/children"]
        f["nodes/children"] = children[:-1]
    with pytest.raises(ValueError, match=r"tree.h5: tree nodes: 'children' must be \(m, 2\)"):
        read_tree(path)
    with edit_sealed(path) as f:
        del f["nodes/parent"]
    with pytest.raises(ValueError, match="missing dataset 'parent' in group 'nodes'"):
        read_tree(path)
