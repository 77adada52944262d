"""The leaf-model file: what the fit stage writes is what the export stage reads; foreign files are refused."""

import h5py
import numpy as np
import pytest

from pipeline.model.leaf_file import read_leaf_models, write_leaf_models
from pipeline.model.leaf_models import LeafModels
from pipeline.sampling.tree import TreeNodes
from tests.conftest import edit_sealed


def _models(rng):
    return LeafModels(leaves=np.array([1, 2]), center=rng.random((2, 4)), inv_half_width=rng.random((2, 4)),
                      coef=rng.random((2, 15)), constant=np.array([True, False]), variant="svr")


def _nodes(rng):
    """A root split at x_0 = 0.5 into two leaves."""
    lower = np.array([[0.0] * 4, [0.0] * 4, [0.5, 0, 0, 0]])
    upper = np.array([[1.0] * 4, [0.5, 1, 1, 1], [1.0] * 4])
    return TreeNodes(lower=lower, upper=upper, split_dim=np.array([0, -1, -1]),
                     split_value=np.array([0.5, np.nan, np.nan]), children=np.array([[1, 2], [-1, -1], [-1, -1]]),
                     parent=np.array([-1, 0, 0]), depth=np.array([0, 1, 1]))


def test_round_trip(tmp_path, rng):
    models = _models(rng)
    nodes = _nodes(rng)
    setting = {"variant": "svr", "clip": 0.1, "min_samples": None, "ridge": 1e-3}
    path = write_leaf_models(tmp_path / "leaf.h5", models, nodes, setting, "data/tree.h5", {"initial": 3})
    back = read_leaf_models(path)
    for k in ("leaves", "center", "inv_half_width", "coef", "constant"):
        np.testing.assert_array_equal(getattr(back.models, k), getattr(models, k))
    assert back.models.variant == "svr"
    for k in ("lower", "upper", "split_dim", "split_value", "children", "parent", "depth"):
        np.testing.assert_array_equal(getattr(back.nodes, k), getattr(nodes, k), err_msg=k)
    assert back.nodes.leaves.tolist() == [1, 2]
    with h5py.File(path) as f:
        assert list(f["nodes"]) == sorted(["lower", "upper", "split_dim", "split_value", "children", "parent",
                                           "depth"])
    assert back.fit_setting == setting and back.tree_identity == {"initial": 3}
    assert str(back.tree_path) == "data/tree.h5" and back.tree_sha256 is None
    again = read_leaf_models(write_leaf_models(tmp_path / "l2.h5", models, nodes, setting, "data/tree.h5", {},
                                               tree_sha256="ab" * 32))
    assert again.tree_sha256 == "ab" * 32  # the fitted tree's hash travels to the evaluator (#13 item 5)


def test_foreign_newer_and_incomplete_files_are_refused(tmp_path, rng):
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f.attrs["schema"] = "blink.tree"
    with pytest.raises(ValueError, match="not a blink leaf-models file"):
        read_leaf_models(foreign)
    path = write_leaf_models(tmp_path / "leaf.h5", _models(rng), _nodes(rng), {}, "t.h5", {})
    with edit_sealed(path) as f:
        f.attrs["schema_version"] = 2
    with pytest.raises(ValueError, match="leaf-models schema version 2, this blink reads 1"):
        read_leaf_models(path)
    with edit_sealed(path) as f:
        f.attrs["schema_version"] = 1
        del f["coef"]
    with pytest.raises(ValueError, match=r"missing dataset\(s\) or attribute\(s\) coef"):
        read_leaf_models(path)
    with edit_sealed(path) as f:
        f["coef"] = np.zeros((2, 15))
        del f["nodes/depth"]
    with pytest.raises(ValueError, match="missing dataset 'depth' in group 'nodes'"):
        read_leaf_models(path)
