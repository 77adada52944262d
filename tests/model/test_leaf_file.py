"""The leaf-model file: what the fit stage writes is what the export stage reads; foreign files are refused."""

import h5py
import numpy as np
import pytest

from pipeline.model.leaf_file import read_leaf_models, write_leaf_models
from pipeline.model.leaf_models import LeafModels


def _models(rng):
    return LeafModels(leaves=np.array([1, 2]), center=rng.random((2, 4)), inv_half_width=rng.random((2, 4)),
                      coef=rng.random((2, 15)), constant=np.array([True, False]), variant="svr")


def test_round_trip(tmp_path, rng):
    models = _models(rng)
    nodes = {
        "lower": rng.random((3, 4)),
        "split_dim": np.array([0, -1, -1]),
        "children": np.array([[1, 2], [-1, -1], [-1, -1]]),
    }
    setting = {"variant": "svr", "clip": 0.1, "min_samples": None, "ridge": 1e-3}
    path = write_leaf_models(tmp_path / "leaf.h5", models, nodes, setting, "data/tree.h5", {"initial": 3})
    back = read_leaf_models(path)
    for k in ("leaves", "center", "inv_half_width", "coef", "constant"):
        np.testing.assert_array_equal(getattr(back.models, k), getattr(models, k))
    assert back.models.variant == "svr"
    assert set(back.nodes) == set(nodes) and all(np.array_equal(back.nodes[k], nodes[k]) for k in nodes)
    assert back.fit_setting == setting and back.tree_identity == {"initial": 3}
    assert str(back.tree_path) == "data/tree.h5"


def test_foreign_newer_and_incomplete_files_are_refused(tmp_path, rng):
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f.attrs["schema"] = "blink.tree"
    with pytest.raises(ValueError, match="not a blink leaf-models file"):
        read_leaf_models(foreign)
    path = write_leaf_models(tmp_path / "leaf.h5", _models(rng), {}, {}, "t.h5", {})
    with h5py.File(path, "a") as f:
        f.attrs["schema_version"] = 2
    with pytest.raises(ValueError, match="leaf-models schema version 2, this blink reads 1"):
        read_leaf_models(path)
    with h5py.File(path, "a") as f:
        f.attrs["schema_version"] = 1
        del f["coef"]
    with pytest.raises(ValueError, match=r"missing dataset\(s\) or attribute\(s\) coef"):
        read_leaf_models(path)
