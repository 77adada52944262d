"""Leaf-model files (``blink.leaf_models`` version 1, ``data/leaf_models.h5``): schema, reader and writer.

Written by the ``fit`` stage, read by the ``export`` stage. The file holds the tree's nodes (group ``nodes``, as in
the tree file: :func:`pipeline.sampling.tree_file.write_nodes`),
the :class:`~pipeline.model.leaf_models.LeafModels` arrays, and as attributes the variant, the fit setting chosen on
held-out samples (JSON), the tree file and its identity (JSON). Layout in ``docs/data_formats.md``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.model.leaf_models import LeafModels
from pipeline.sampling.tree import TreeNodes
from pipeline.sampling.tree_file import read_nodes, write_nodes
from pipeline.storage import atomic_h5, check_schema, open_h5

LEAF_MODELS_SCHEMA = "blink.leaf_models"
LEAF_MODELS_SCHEMA_VERSION = 1
MODEL_ARRAYS = ("leaves", "center", "inv_half_width", "coef", "constant")


@dataclass(frozen=True)
class LeafModelsFile:
    """The content of a leaf-models file."""

    models: LeafModels
    nodes: TreeNodes
    """The nodes of the tree the models were fitted in (as in ``data/tree.h5``)."""
    fit_setting: dict
    """variant, clip, min_samples, ridge of the fit."""
    tree_path: Path
    tree_identity: dict
    conservative_threshold: float = float("inf")
    """Second operating point chosen on held-out samples (inf: none qualifies; see pipeline.model.metrics)."""
    tree_sha256: str | None = None
    """SHA-256 of the tree file when the models were fitted (None in files written before it was recorded)."""


def write_leaf_models(path: str | Path, models: LeafModels, nodes: TreeNodes, fit_setting: dict,
                      tree_path: str | Path, tree_identity: dict,
                      conservative_threshold: float = float("inf"), tree_sha256: str | None = None) -> Path:
    """Write a leaf-models file atomically (the reader is :func:`read_leaf_models`); ``tree_sha256``: the SHA-256 of
    the tree file the models were fitted in (the fit stage records it; export copies it to the evaluator)."""
    path = Path(path)
    with atomic_h5(path) as f:
        f.attrs["schema"] = LEAF_MODELS_SCHEMA
        f.attrs["schema_version"] = LEAF_MODELS_SCHEMA_VERSION
        f.attrs["variant"] = models.variant
        f.attrs["fit_setting"] = json.dumps(fit_setting)
        f.attrs["tree"] = str(tree_path)
        if tree_sha256 is not None:
            f.attrs["tree_sha256"] = tree_sha256
        f.attrs["tree_identity"] = json.dumps(tree_identity, sort_keys=True)
        f.attrs["conservative_threshold"] = float(conservative_threshold)
        write_nodes(f.create_group("nodes"), nodes)
        for k in MODEL_ARRAYS:
            f[k] = getattr(models, k)
    return path


def read_leaf_models(path: str | Path) -> LeafModelsFile:
    """Read a file written by :func:`write_leaf_models`; ``ValueError`` in one line for foreign, newer or
    incomplete files."""
    path = Path(path)
    with open_h5(path) as f:
        check_schema(f, path, LEAF_MODELS_SCHEMA, LEAF_MODELS_SCHEMA_VERSION, "leaf-models")
        missing = [k for k in ("nodes", *MODEL_ARRAYS) if k not in f]
        missing += [k for k in ("variant", "tree", "tree_identity") if k not in f.attrs]
        if missing:
            raise ValueError(f"{path}: missing dataset(s) or attribute(s) {', '.join(missing)}")
        nodes = read_nodes(f["nodes"], path)
        models = LeafModels(**{k: np.asarray(f[k]) for k in MODEL_ARRAYS}, variant=str(f.attrs["variant"]))
        fit_setting = json.loads(f.attrs["fit_setting"]) if "fit_setting" in f.attrs else {"variant": models.variant}
        return LeafModelsFile(models, nodes, fit_setting, Path(f.attrs["tree"]), json.loads(f.attrs["tree_identity"]),
                              float(f.attrs.get("conservative_threshold", np.inf)),
                              str(f.attrs["tree_sha256"]) if "tree_sha256" in f.attrs else None)
