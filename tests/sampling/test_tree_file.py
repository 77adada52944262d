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


def _round_rows(n: int = 16) -> dict:
    rng = np.random.default_rng(7)
    return {"x": rng.random((n, 4)), "f": rng.normal(size=n), "terms": rng.normal(size=(n, 7)),
            "margins": rng.normal(size=(n, 7)), "ticks": rng.integers(-1, 600, (n, 7)).astype(np.int32),
            "limiting": rng.integers(0, 7, n).astype(np.int8), "ik_residual": rng.random(n) * 1e-9,
            "status": (np.arange(n) % 5 == 0).astype(np.int8),
            "messages": np.array(["" if i % 5 else f"evaluation raised: step {i} ünïcode" for i in range(n)],
                                 dtype=object)} | _with_error_rows(n)


def _with_error_rows(n: int) -> dict:
    """Rows that failed, as the oracle writes them: f -1, NaN terms, margins and residual, and -0.0 once."""
    error = np.arange(n) % 5 == 0
    terms = np.where(error[:, None], np.nan, np.random.default_rng(8).normal(size=(n, 7)))
    terms[1, 0] = -0.0
    return {"f": np.where(error, -1.0, np.random.default_rng(9).normal(size=n)), "terms": terms,
            "margins": np.where(error[:, None], np.nan, 0.25), "ik_residual": np.where(error, np.nan, 1e-10)}


def test_a_round_file_gives_back_its_rows_and_refuses_anything_else(tmp_path):
    from pipeline.sampling.samples_file import read_round, write_round
    from pipeline.sampling.tree_file import ROUND_SCHEMA

    rows = _round_rows()
    path = tmp_path / "round_0000000.npz"
    write_round(path, ROUND_SCHEMA, rows)
    back = read_round(path, ROUND_SCHEMA)
    assert sorted(back) == sorted(rows)
    for k, a in rows.items():
        assert back[k].dtype == a.dtype and back[k].shape == a.shape, k
        if k == "messages":
            assert back[k].tolist() == a.tolist()
        else:
            assert back[k].tobytes() == a.tobytes(), k  # bit for bit: NaN, -0.0 and all
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary file left
    assert read_round(path, "blink.samples.chunk") is None  # another schema
    assert read_round(tmp_path / "absent.npz", ROUND_SCHEMA) is None
    data = path.read_bytes()
    for cut in (0, 10, len(data) // 2, len(data) - 1):  # a torn or damaged file is redone, never half read
        path.write_bytes(data[:cut])
        assert read_round(path, ROUND_SCHEMA) is None, cut
    write_round(path, ROUND_SCHEMA, {k: v[:0] for k, v in rows.items()})  # an empty round
    assert read_round(path, ROUND_SCHEMA)["f"].shape == (0,)
    np.save(tmp_path / "plain.npy", rows["f"])  # foreign files under a round's name: redone, never a traceback
    (tmp_path / "plain.npy").rename(path)
    assert read_round(path, ROUND_SCHEMA) is None
    path.write_bytes(b"PK\x03\x04" + bytes(200))
    assert read_round(path, ROUND_SCHEMA) is None


def test_messages_are_stored_as_every_samples_file_can_hold_them():
    # HDF5 strings end at a NUL and numpy's unicode arrays drop trailing ones; UTF-8 has no lone surrogates:
    # such characters are written out as escapes, so that a journal and the final file say the same.
    from pipeline.sampling.samples_file import storable_message

    assert storable_message("RuntimeError: singular") == "RuntimeError: singular"
    assert storable_message("ünïcode") == "ünïcode"
    assert storable_message("a\x00") == "a\\x00" and storable_message("a\x00b") == "a\\x00b"
    assert storable_message("\ud800x") == "\\ud800x"
    for message in ("a\x00", "\ud800x"):
        stored = storable_message(message)
        assert stored.encode("utf-8").decode("utf-8") == stored and "\x00" not in stored
        assert np.array([stored], dtype=str)[0] == stored


def test_a_round_file_in_a_folder_that_cannot_take_it_is_one_line_error(tmp_path):
    from pipeline.sampling.samples_file import write_round

    (tmp_path / "a_file").write_text("")
    with pytest.raises(ValueError, match="cannot write there"):
        write_round(tmp_path / "a_file" / "round_0000000.npz", "blink.tree.round", _round_rows())
    assert [p.name for p in tmp_path.iterdir()] == ["a_file"]
