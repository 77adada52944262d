"""Tree files (``blink.tree`` version 1, ``data/tree.h5``): schema, reader and writer; no oracle code.

A tree file holds the nodes of the box tree (:class:`~pipeline.sampling.tree.TreeNodes`, group ``nodes``: the
datasets :data:`NODE_ARRAYS`, read by :func:`read_nodes`, written by :func:`write_nodes`) and every sample
(group ``samples``: ``id``, ``source`` (:data:`SOURCE_UNIFORM` or :data:`SOURCE_TREE`), ``round`` and the arrays
of :mod:`pipeline.sampling.samples_file`). The journal rounds of a refinement run are round files
(:func:`pipeline.sampling.samples_file.write_round`, ``.npz``) with schema :data:`ROUND_SCHEMA`. Layout in
``docs/data_formats.md``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pipeline import __version__
from pipeline.sampling.samples_file import ARRAYS, write_arrays
from pipeline.sampling.tree import TreeNodes
from pipeline.storage import atomic_h5, check_schema, open_h5

TREE_SCHEMA = "blink.tree"
TREE_SCHEMA_VERSION = 1
ROUND_SCHEMA = "blink.tree.round"
NODE_ARRAYS = ("lower", "upper", "split_dim", "split_value", "children", "parent", "depth")
SAMPLE_ARRAYS = ("id", "source", "round", *ARRAYS)
SOURCE_UNIFORM, SOURCE_TREE = 0, 1


def read_nodes(group, path: str | Path) -> TreeNodes:
    """The :class:`TreeNodes` of an HDF5 group ``nodes`` (of a tree or leaf-models file at ``path``, named in the
    errors); ``ValueError`` for a missing dataset or arrays that do not fit together."""
    missing = [k for k in NODE_ARRAYS if k not in group]
    if missing:
        raise ValueError(f"{path}: missing dataset {missing[0]!r} in group 'nodes' (needs {', '.join(NODE_ARRAYS)})")
    try:
        return TreeNodes(**{k: np.asarray(group[k]) for k in NODE_ARRAYS})
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def write_nodes(group, nodes: TreeNodes) -> None:
    """Write ``nodes`` into the HDF5 group ``group``: the datasets :data:`NODE_ARRAYS`, in that order."""
    arrays = nodes.arrays()
    for k in NODE_ARRAYS:
        group[k] = arrays[k]


def read_tree(path: str | Path) -> tuple[dict, TreeNodes, dict[str, np.ndarray]]:
    """(identity, nodes, sample arrays) of a tree file; ``ValueError`` if it is not one."""
    path = Path(path)
    with open_h5(path) as f:
        check_schema(f, path, TREE_SCHEMA, TREE_SCHEMA_VERSION, "tree")
        if "nodes" not in f:
            raise ValueError(f"{path}: missing group 'nodes'")
        nodes = read_nodes(f["nodes"], path)
        try:
            samples = {k: np.asarray(f["samples"][k]) for k in SAMPLE_ARRAYS}
        except KeyError as exc:
            raise ValueError(f"{path}: missing dataset {exc}") from None
        return json.loads(f.attrs["identity"]), nodes, samples


def read_sample_identity(path: str | Path) -> dict:
    """The identity of the initial samples a tree file grew from (its robot, gait, oracle, box)."""
    path = Path(path)
    with open_h5(path) as f:
        check_schema(f, path, TREE_SCHEMA, TREE_SCHEMA_VERSION, "tree")
        return json.loads(f.attrs["sample_identity"])


def write_tree(path: str | Path, identity: dict, sample_identity: dict, lower: np.ndarray, upper: np.ndarray,
               k_max: int, nodes: TreeNodes, samples: dict[str, np.ndarray]) -> None:
    """Write a tree file atomically: ``identity`` of the refinement run, ``sample_identity`` of its initial
    samples, the step box, the split threshold, the nodes and the samples (with ``messages``)."""
    with atomic_h5(path) as f:
        f.attrs["schema"] = TREE_SCHEMA
        f.attrs["schema_version"] = TREE_SCHEMA_VERSION
        f.attrs["blink_version"] = __version__
        f.attrs["identity"] = json.dumps(identity, sort_keys=True)
        f.attrs["sample_identity"] = json.dumps(sample_identity, sort_keys=True)
        f.attrs["lower"], f.attrs["upper"] = lower, upper
        f.attrs["k_max"] = k_max
        write_nodes(f.create_group("nodes"), nodes)
        write_arrays(f.create_group("samples"), {k: samples[k] for k in (*SAMPLE_ARRAYS, "messages")})
