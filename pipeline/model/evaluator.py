"""The compact evaluator: a flattened tree and its leaf polynomials in one ``.npz``, answering in microseconds.

Loading needs numpy only (and numba, already a dependency, for the compiled query); nothing of scikit-learn or
Pinocchio. The file holds:

* ``split_dim`` (m,) int32, ``split_value`` (m,), ``children`` (m, 2) int32 (-1 for leaves), ``leaf_row`` (m,)
  int32 (row of a leaf in the coefficient tables, -1 for inner nodes);
* ``center``, ``inv_half_width`` (L, d) and ``coef`` (L, P): f_hat(x) = coef[leaf] . phi((x - center) *
  inv_half_width), phi = (1, u_i, u_i u_j for i <= j);
* ``lower``, ``upper`` (d,): the step box, m;
* ``leaf_exact`` (L,) uint8 and the trees of a boosted classifier (``ens_feature``, ``ens_threshold``, ``ens_left``,
  ``ens_right``, ``ens_value``, ``ens_roots``: :mod:`pipeline.model.ensemble`; header ``ensemble_baseline``,
  ``hip_offset``, ``clip``): an exact leaf answers clip(classifier log-odds of the step's features, -clip, clip)
  instead of its polynomial (:mod:`pipeline.model.gate`). Leaf-model files have no exact leaf and no trees;
* ``header``: JSON (schema ``blink.evaluator``, ``schema_version``, dim, threshold, params, training data hash,
  code version, date, ...);
* ``checksum``: SHA-256 over the header and every array (name, dtype, shape, bytes), in a fixed order.

The archive is deflate-compressed (``numpy.savez_compressed``: a 100 000-leaf step model is 1.7 MB instead of
24 MB, mostly the unused polynomial columns of constant leaves); uncompressed files of earlier versions load too.

``feasible(x)`` is ``predict(x) > threshold``. Queries outside [lower, upper] are infeasible: ``predict`` returns
-inf there. Non-finite queries or a wrong width raise ``ValueError``.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numba
import numpy as np

from pipeline.fileio import make_readable
from pipeline.model.ensemble import (
    BLOCK,
    TREE_NODE,
    Ensemble,
    decision_block,
    descend_eight,
    descent_step,
    self_looping,
)
from pipeline.model.features import N_FEATURES, N_TURNING_FEATURES, features_into, n_features

SCHEMA = "blink.evaluator"
SCHEMA_VERSION = 3
"""Version 3: models of turning steps (dim 6, their classifier on the turning features of
:mod:`pipeline.model.features`); models of dimension 4 are written as version 2, readable by earlier blink."""
ARRAYS = ("split_dim", "split_value", "children", "leaf_row", "center", "inv_half_width", "coef", "lower", "upper",
          "leaf_exact", "ens_feature", "ens_threshold", "ens_left", "ens_right", "ens_value", "ens_roots")
_DTYPES = {"split_dim": np.int32, "children": np.int32, "leaf_row": np.int32, "leaf_exact": np.uint8,
           "ens_feature": np.int32, "ens_left": np.int32, "ens_right": np.int32, "ens_roots": np.int32}


class EvaluatorFileError(ValueError):
    """The file is not a valid evaluator (corrupted, truncated, foreign, wrong version or checksum)."""


ARRAYS_V1 = ARRAYS[:9]
"""Version 1 files (blink 0.1-0.3 leaf models) hold only these; they load with no exact leaf and no trees."""


def _checksum(header: bytes, arrays: dict[str, np.ndarray], names: tuple[str, ...] = ARRAYS) -> str:
    h = hashlib.sha256()
    h.update(header)
    for name in names:
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _without_classifier(arrays: dict[str, np.ndarray], header: dict) -> tuple[dict[str, np.ndarray], dict]:
    """The arrays and header of a model with no exact leaf and no trees (leaf models; version-1 files)."""
    arrays = {**arrays, "leaf_exact": np.zeros(np.shape(arrays["coef"])[0], dtype=np.uint8)}
    arrays |= {k: np.zeros(0, dtype=_DTYPES.get(k, np.float64)) for k in ARRAYS if k.startswith("ens_")}
    return arrays, {**header, "ensemble_baseline": 0.0, "hip_offset": 1.0, "clip": 1.0}


def write_evaluator(path: str | Path, arrays: dict[str, np.ndarray], header: dict[str, Any]) -> str:
    """Write an evaluator file atomically; returns its checksum."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = dict(arrays)
    if "leaf_exact" not in arrays:  # leaf models
        arrays, header = _without_classifier(arrays, header)
    arrays = {k: np.ascontiguousarray(arrays[k], dtype=_DTYPES.get(k, np.float64)) for k in ARRAYS}
    header = {**header, "schema": SCHEMA, "schema_version": SCHEMA_VERSION if int(header["dim"]) == 6 else 2}
    header_bytes = json.dumps(header, sort_keys=True).encode()
    checksum = _checksum(header_bytes, arrays)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, header=np.frombuffer(header_bytes, dtype=np.uint8),
                                checksum=np.array(checksum), **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        make_readable(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return checksum


_POLYNOMIAL, _CONSTANT, _EXACT = -1, -2, -3
"""Leaf kinds in the first column of the packed node table (:meth:`Evaluator._pack`)."""


GATE_BLOCK = 8
"""Queries that descend the gate together (independent chains of loads overlap)."""
PARALLEL_MIN = 1 << 16
"""Batches at least this large are split over the cores (``numba.prange``); smaller ones run on one core."""
JUMP_BITS = 18
"""A query (batch or single) starts its descent from a table of grid cells of the box, 2 ** (JUMP_BITS // d) per
side (2 ** 16 cells for d = 4, 2 ** 18 for d = 6: 1 MB of start nodes): the deepest node whose box holds the whole
cell, so the first levels of the descent are one lookup. (6-D batches with 4 cells per side instead: 1.6x the
gate's time per query, ``benchmarks/bench_gated_evaluator.py``.)"""


def jump_table(box: np.ndarray, nodes: np.ndarray, split_value: np.ndarray) -> tuple[np.ndarray, ...]:
    """The gate's start nodes, for batches and single queries: jump (cells,) int32, scale (d,) cells per metre,
    bounds (d, side + 1) the cells' boundaries along each axis, m, and side, the cells per axis.

    A point x belongs to the cell c with bounds[i, c_i] <= x_i < bounds[i, c_i + 1] (the last cell closed at the
    box's upper side), and a cell's start node is where the descent of every point of the cell still takes one
    path; so starting there gives the leaf the descent from the root gives, to the bit. A boundary within 1e-9 of
    a cell width of one of the tree's split values *is* that split value (the gate's dyadic splits fall on the grid):
    then the cells on both sides descend past it.
    """
    d = box.shape[1]
    side = 1 << max(JUMP_BITS // d, 0)
    width = (box[1] - box[0]) / side
    bounds = box[0][:, None] + width[:, None] * np.arange(side + 1)
    bounds[:, side] = box[1]
    inner = nodes[:, 1] >= 0
    for i in range(d):
        splits = np.unique(split_value[inner & (nodes[:, 0] == i)])
        if splits.size and width[i] > 0:
            k = np.rint((splits - box[0, i]) / width[i]).astype(np.int64)
            near = (k > 0) & (k < side) & (np.abs(splits - bounds[i, np.clip(k, 0, side)]) <= 1e-9 * width[i])
            bounds[i, k[near]] = splits[near]
    with np.errstate(over="ignore", divide="ignore"):
        scale = np.where(width > 0, side / np.where(width > 0, box[1] - box[0], 1.0), 0.0)
    scale = np.where(np.isfinite(scale), scale, 0.0)  # a subnormal width: cell 0, moved by the boundary checks
    jump = _jump_table(np.ascontiguousarray(bounds), nodes, split_value, side)
    return jump, scale, np.ascontiguousarray(bounds), side


@numba.njit(cache=True)
def _jump_table(bounds, nodes, split_value, side):  # pragma: no cover - compiled
    d = bounds.shape[0]
    cells = side ** d
    out = np.empty(cells, dtype=np.int32)
    lo = np.empty(d)
    hi = np.empty(d)
    last = np.empty(d, dtype=np.bool_)
    for cell in range(cells):
        rest = cell
        for i in range(d):
            c = rest % side
            rest //= side
            lo[i], hi[i], last[i] = bounds[i, c], bounds[i, c + 1], c == side - 1
        node = 0
        while nodes[node, 1] >= 0:
            dim, split = nodes[node, 0], split_value[node]
            # the cell's points x satisfy lo <= x < hi (x <= hi in the last cell); left iff x < split
            if hi[dim] < split or (hi[dim] == split and not last[dim]):
                node = nodes[node, 1]
            elif lo[dim] >= split:
                node = nodes[node, 2]
            else:
                break
        out[cell] = node
    return out


@numba.njit(cache=True, inline="always")
def _start_node(x, jump, scale, bounds, side):  # pragma: no cover - compiled
    """The jump table's start node for x (d,) inside the box: its cell from the scale, moved to the neighbour where
    rounding put it on the wrong side of a boundary."""
    cell = 0
    stride = 1
    for i in range(x.shape[0]):
        c = int((x[i] - bounds[i, 0]) * scale[i])
        if c > side - 1:
            c = side - 1
        while c > 0 and x[i] < bounds[i, c]:
            c -= 1
        while c < side - 1 and x[i] >= bounds[i, c + 1]:
            c += 1
        cell += c * stride
        stride *= side
    return jump[cell]


@numba.njit(cache=True, inline="always")
def _leaf_value(x, node, nodes, split_value, leaves):  # pragma: no cover - compiled
    """f_hat of x (d,) at the gate leaf ``node``: its constant, NaN (exact leaf) or its polynomial."""
    kind = nodes[node, 0]
    if kind == _CONSTANT:  # the leaf's value sits in split_value: no access to the leaf table
        return split_value[node]
    if kind == _EXACT:
        return np.nan
    d = x.shape[0]
    leaf = leaves[nodes[node, 3]]
    p = 1 + 2 * d
    acc = leaf[p]
    p += 1
    for i in range(d):
        acc += leaf[p] * ((x[i] - leaf[1 + i]) * leaf[1 + d + i])
        p += 1
    for i in range(d):
        ui = (x[i] - leaf[1 + i]) * leaf[1 + d + i]
        for j in range(i, d):
            acc += leaf[p] * ui * ((x[j] - leaf[1 + j]) * leaf[1 + d + j])
            p += 1
    return acc


@numba.njit(cache=True, inline="always")
def _gate_value(x, box, nodes, split_value, leaves, jump, scale, bounds, side):  # pragma: no cover - compiled
    """f_hat of one step x (d,) from the gate's tables, the descent started from the jump table (:func:`jump_table`)
    as the batches start it: -inf outside the box, NaN in an exact leaf (the caller checks that the coordinates are
    finite)."""
    for i in range(x.shape[0]):
        if not (box[0, i] <= x[i] <= box[1, i]):
            return -np.inf
    return _leaf_value(x, _descend(x, _start_node(x, jump, scale, bounds, side), nodes, split_value), nodes,
                       split_value, leaves)


@numba.njit(cache=True, inline="always")
def _descend(x, node, nodes, split_value):  # pragma: no cover - compiled
    """The gate leaf of x (d,) below ``node``."""
    while nodes[node, 1] >= 0:
        node = nodes[node, 1 + (x[nodes[node, 0]] >= split_value[node])]
    return node


@numba.njit(cache=True)
def _gradient(points, box, nodes, split_value, leaves, jump, scale, bounds, side, out):  # pragma: no cover - compiled
    """d f_hat / d x (n, d) into out: the derivative of a polynomial leaf's quadratic at each point, 0 in constant
    and exact leaves (piecewise constant there) and outside the box."""
    n, d = points.shape
    for k in range(n):
        x = points[k]
        for i in range(d):
            out[k, i] = 0.0
        inside = True
        for i in range(d):
            if not (box[0, i] <= x[i] <= box[1, i]):
                inside = False
        if not inside:
            continue
        node = _start_node(x, jump, scale, bounds, side)
        while nodes[node, 1] >= 0:
            node = nodes[node, 1 + (x[nodes[node, 0]] >= split_value[node])]
        if nodes[node, 0] != _POLYNOMIAL:
            continue
        leaf = leaves[nodes[node, 3]]
        p = 2 + 2 * d  # after (unused, center, inv_half_width) and the constant
        for i in range(d):  # linear terms: coef_i u_i
            out[k, i] += leaf[p] * leaf[1 + d + i]
            p += 1
        for i in range(d):  # quadratic terms: coef_ij u_i u_j, i <= j
            ui = (x[i] - leaf[1 + i]) * leaf[1 + d + i]
            for j in range(i, d):
                uj = (x[j] - leaf[1 + j]) * leaf[1 + d + j]
                c = leaf[p]
                out[k, i] += c * uj * leaf[1 + d + i]
                out[k, j] += c * ui * leaf[1 + d + j]
                p += 1


@numba.njit(cache=True)
def _predict(points, box, nodes, split_value, leaves, jump, scale, bounds, side, out):  # pragma: no cover - compiled
    """f_hat of the gate into out, GATE_BLOCK queries at a time; NaN where the leaf is exact (``_exact`` fills
    those); returns the number of non-finite queries (their out is -inf). The tables are packed
    (:meth:`Evaluator._pack`) because a call's cost grows with its array arguments, and a single query in a certain
    box should not pay for twelve.

    points (n, d); box (2, d) lower and upper; nodes (m, 4) int32 (split_dim or, at a leaf, its kind; left; right;
    row of a polynomial leaf); split_value (m,) (a constant leaf's value at the leaf); leaves (L', 1 + 2 d + P)
    (unused, center, inv_half_width, coef) of the polynomial leaves; jump, scale, bounds, side: :func:`jump_table`."""
    n, d = points.shape
    node = np.zeros(GATE_BLOCK, dtype=np.int64)
    live = np.zeros(GATE_BLOCK, dtype=np.bool_)
    bad = 0
    for start in range(0, n, GATE_BLOCK):
        count = min(GATE_BLOCK, n - start)
        for j in range(count):
            x = points[start + j]
            live[j] = False
            finite, inside = True, True
            for i in range(d):
                if not np.isfinite(x[i]):
                    finite = False
                elif not (box[0, i] <= x[i] <= box[1, i]):
                    inside = False
            out[start + j] = -np.inf
            if not finite:
                bad += 1
            elif inside:
                node[j] = _start_node(x, jump, scale, bounds, side)
                live[j] = True
        moved = True
        while moved:
            moved = False
            for j in range(count):
                at = node[j]
                if live[j] and nodes[at, 1] >= 0:
                    node[j] = nodes[at, 1 + (points[start + j, nodes[at, 0]] >= split_value[at])]
                    moved = True
        for j in range(count):
            if live[j]:
                out[start + j] = _leaf_value(points[start + j], node[j], nodes, split_value, leaves)
    return bad


@numba.njit(cache=True, parallel=True)
def _predict_parallel(points, box, nodes, split_value, leaves, jump, scale, bounds, side, out):  # pragma: no cover
    """``_predict`` over chunks of 4096 queries on every core."""
    n = points.shape[0]
    chunks = (n + 4095) // 4096
    bad = np.zeros(chunks, dtype=np.int64)
    for c in numba.prange(chunks):
        lo, hi = c * 4096, min(n, (c + 1) * 4096)
        bad[c] = _predict(points[lo:hi], box, nodes, split_value, leaves, jump, scale, bounds, side, out[lo:hi])
    return bad.sum()


@numba.njit(cache=True)
def _predict_one(x, box, nodes, split_value, leaves):  # pragma: no cover - compiled
    """f_hat of one step x (d,): NaN in an exact leaf, -inf outside the box, and -2.0 for non-finite coordinates
    (the caller tells that sentinel from a leaf's own -2.0 by checking x: a compiled function cannot raise cheaply).
    The descent starts from the root, not from the jump table: from Python, four more arguments cost more to pass
    (~0.2 us, ``benchmarks/bench_gated_evaluator.py``) than the levels they skip; the leaf is the same."""
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return -2.0
    for i in range(x.shape[0]):
        if not (box[0, i] <= x[i] <= box[1, i]):
            return -np.inf
    return _leaf_value(x, _descend(x, 0, nodes, split_value), nodes, split_value, leaves)


@numba.njit(cache=True)
def _exact(points, out, table, value, roots, depth, baseline, hip_offset, clip):
    # pragma: no cover - compiled
    """out[k] = clip(classifier log-odds of points[k]) wherever out[k] is NaN (an exact leaf), BLOCK queries at a
    time through each tree (:func:`pipeline.model.ensemble.decision_block`)."""
    features = np.empty((BLOCK, N_FEATURES if points.shape[1] == 4 else N_TURNING_FEATURES))
    index = np.empty(BLOCK, dtype=np.int64)
    result = np.empty(BLOCK)
    count = 0
    n = points.shape[0]
    for k in range(n + 1):
        if k < n and out[k] == out[k]:
            continue
        if k < n:
            features_into(points[k], hip_offset, features[count])
            index[count] = k
            count += 1
        if count == BLOCK or (k == n and count > 0):
            decision_block(features, count, table, value, roots, depth, baseline, result)
            for j in range(count):
                out[index[j]] = min(clip, max(-clip, result[j]))
            count = 0


TREE_GROUP = 8
"""Trees :func:`exact_one` descends together for one query: independent chains of loads overlap (a full group
keeps its descents in eight scalars, as :func:`pipeline.model.ensemble.decision_block` does). Fixed: the kernel
is written out for eight (:func:`pipeline.model.ensemble.descend_eight`)."""


@numba.njit(cache=True)
def exact_one(x, table, value, roots, depth, baseline, hip_offset, clip):
    # pragma: no cover - compiled
    """clip(classifier log-odds of one step x (d,)): the trees of ``_exact``, ``TREE_GROUP`` at a time, each past
    its deepest leaf staying on it, the values added in tree order (the same bits as the blocked descent)."""
    features = np.empty(N_FEATURES if x.shape[0] == 4 else N_TURNING_FEATURES)
    features_into(x, hip_offset, features)
    acc = baseline
    trees = roots.shape[0]
    full = trees - trees % TREE_GROUP
    for first in range(0, full, TREE_GROUP):
        steps = 0
        for j in range(TREE_GROUP):
            steps = max(steps, depth[first + j])
        r = roots[first: first + TREE_GROUP]
        nodes = descend_eight(features, features, features, features, features, features, features, features,
                              np.uint64(r[0]), np.uint64(r[1]), np.uint64(r[2]), np.uint64(r[3]), np.uint64(r[4]),
                              np.uint64(r[5]), np.uint64(r[6]), np.uint64(r[7]), steps, table)
        for j in range(TREE_GROUP):
            acc += value[nodes[j]]
    for t in range(full, trees):  # the last, partial group: one tree after the other
        node = np.uint64(roots[t])
        for _ in range(depth[t]):
            node = descent_step(features, node, table)
        acc += value[node]
    return min(clip, max(-clip, acc))


@numba.njit(cache=True)
def value_one(x, box, nodes, split_value, leaves, jump, scale, bounds, side, table, value, roots, depth, baseline,
              hip_offset, clip):  # pragma: no cover - compiled
    """f_hat of one finite step x (d,) (-inf outside the box), for compiled callers (``Evaluator.kernel``): the gate,
    then the trees in an exact leaf. x must be a float64 array (no conversion here; from Python, use ``predict``)."""
    v = _gate_value(x, box, nodes, split_value, leaves, jump, scale, bounds, side)
    if v != v:
        return exact_one(x, table, value, roots, depth, baseline, hip_offset, clip)
    return v


@numba.njit(cache=True, parallel=True)
def _exact_parallel(points, out, table, value, roots, depth, baseline, hip_offset, clip):
    # pragma: no cover - compiled
    """``_exact`` over chunks of 4096 queries on every core."""
    n = points.shape[0]
    chunks = (n + 4095) // 4096
    for c in numba.prange(chunks):
        lo, hi = c * 4096, min(n, (c + 1) * 4096)
        _exact(points[lo:hi], out[lo:hi], table, value, roots, depth, baseline, hip_offset, clip)


KERNEL_HEADER = 10
"""int32 entries at the head of a packed kernel's ints (:func:`pack_kernel`): d, gate nodes, polynomial leaf rows,
leaf row width, jump cells per side, trees, tree nodes, jump cells, depth entries, :data:`KERNEL_LAYOUT`."""
KERNEL_LAYOUT = 1
"""The packed layout's version, checked by :func:`unpack_kernel`: numba's cache of a compiled caller in another
module (``pipeline.planner.correct``) keeps the unpacking it was compiled with, so a change of the layout must come
with a new version, which stale compiled code then refuses instead of reading the new arrays at the old offsets."""


def pack_kernel(kernel: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tables of :func:`value_one` (``Evaluator.kernel``) in three arrays: floats (float64: box, split values,
    leaf rows, scale, bounds, the trees' values, baseline, hip offset, clip), ints (int32: :data:`KERNEL_HEADER`
    sizes, then the gate's nodes, the jump table, the trees' roots and depths) and the trees' node table, for a
    compiled function called from Python once per decision (:mod:`pipeline.planner.correct`): numba types and
    unboxes each argument of a call (~0.5 us an array), and three arrays cost less than fifteen arguments.
    :func:`unpack_kernel` gives the tables back as views."""
    box, nodes, split_value, leaves, jump, scale, bounds, side, table, value, roots, depth, baseline, hip, clip = kernel
    floats = np.concatenate([box.ravel(), split_value, leaves.ravel(), scale, bounds.ravel(), value,
                             [baseline, hip, clip]]).astype(np.float64)
    sizes = [box.shape[1], nodes.shape[0], leaves.shape[0], leaves.shape[1], side, roots.size, value.size, jump.size,
             depth.size, KERNEL_LAYOUT]
    ints = np.concatenate([np.array(sizes, dtype=np.int64), nodes.ravel(), jump, roots, depth])
    if np.any(np.abs(ints) > np.iinfo(np.int32).max):
        raise ValueError("an evaluator table too large for 32-bit indices")
    return floats, ints.astype(np.int32), table


@numba.njit(cache=True, inline="always")
def unpack_kernel(floats, ints, table):  # pragma: no cover - compiled
    """The tables of :func:`value_one`, views into the arrays of :func:`pack_kernel`; ``RuntimeError`` if they were
    packed in another layout than this compiled code reads (a stale numba cache: see :data:`KERNEL_LAYOUT`)."""
    if ints[KERNEL_HEADER - 1] != KERNEL_LAYOUT:
        raise RuntimeError("the evaluator's tables are packed in another layout than this compiled code reads: a "
                           "stale numba cache (delete the __pycache__ folders of pipeline/)")
    d, m, rows, width = np.int64(ints[0]), np.int64(ints[1]), np.int64(ints[2]), np.int64(ints[3])
    side, trees, tree_nodes, cells = np.int64(ints[4]), np.int64(ints[5]), np.int64(ints[6]), np.int64(ints[7])
    depths = np.int64(ints[8])
    o = 0
    box = floats[o:o + 2 * d].reshape((2, d))
    o += 2 * d
    split_value = floats[o:o + m]
    o += m
    leaves = floats[o:o + rows * width].reshape((rows, width))
    o += rows * width
    scale = floats[o:o + d]
    o += d
    bounds = floats[o:o + d * (side + 1)].reshape((d, side + 1))
    o += d * (side + 1)
    value = floats[o:o + tree_nodes]
    o += tree_nodes
    baseline, hip_offset, clip = floats[o], floats[o + 1], floats[o + 2]
    o = KERNEL_HEADER
    nodes = ints[o:o + 4 * m].reshape((m, 4))
    o += 4 * m
    jump = ints[o:o + cells]
    o += cells
    roots = ints[o:o + trees]
    depth = ints[o + trees:o + trees + depths]  # none without exact leaves (the trees are then never read)
    return (box, nodes, split_value, leaves, jump, scale, bounds, side, table, value, roots, depth, baseline,
            hip_offset, clip)


def _tree_problem(a: dict[str, np.ndarray]) -> str:
    """What makes the gate's node arrays unusable ('' when nothing): a descent must end (children after their
    parent, in range), reach a leaf row that exists, and compare finite values in the box's dimensions."""
    m, d = a["split_dim"].shape[0], a["lower"].shape[0]
    children, leaf_row = a["children"], a["leaf_row"]
    if m == 0 or children.shape != (m, 2) or leaf_row.shape != (m,) or a["split_value"].shape != (m,):
        return "inconsistent node arrays"
    inner = children[:, 0] >= 0
    idx = np.arange(m)
    if not np.array_equal(inner, children[:, 1] >= 0):
        return "a node has one child"
    if np.any(children[inner] <= idx[inner, None]) or np.any(children[inner] >= m):
        return "child indices must point forward inside the node table"
    if np.any((a["split_dim"][inner] < 0) | (a["split_dim"][inner] >= d)) or \
            not np.all(np.isfinite(a["split_value"][inner])):
        return "split dimensions or values out of range"
    if np.any((leaf_row[~inner] < 0) | (leaf_row[~inner] >= a["coef"].shape[0])):
        return "leaf rows out of range"
    if not (np.all(np.isfinite(a["coef"])) and np.all(np.isfinite(a["center"])) and
            np.all(np.isfinite(a["inv_half_width"]))):
        return "non-finite leaf coefficients"
    if not (np.all(np.isfinite(a["lower"])) and np.all(np.isfinite(a["upper"])) and np.all(a["lower"] < a["upper"])):
        return "the step box must have finite lower < upper"
    return ""


class Evaluator:
    """A loaded evaluator. ``Evaluator.load(path)``, then ``predict(x)`` / ``feasible(x)`` for one step (4,) or a
    batch (n, 4) of steps (x_s, y_s, x_e, y_e) in m; a turning-step model (``dim`` 6, #15) takes (6,) or (n, 6)
    steps (x_s, y_s, theta_s, x_e, y_e, theta_e) in m and rad, and refuses 4 numbers (a step without yaw is the
    turning step with theta_s = theta_e = 0: say so explicitly)."""

    def __init__(self, arrays: dict[str, np.ndarray], header: dict[str, Any], checksum: str):
        self._a = arrays
        self.header = header
        self.checksum = checksum
        self.dim = int(header["dim"])
        self.threshold = float(header.get("threshold", 0.0))
        conservative = header.get("conservative_threshold")
        self.conservative_threshold = float("inf") if conservative is None else float(conservative)
        self.lower, self.upper = arrays["lower"], arrays["upper"]
        self._args = self._pack(arrays)
        self._batch_args = (*self._args, *jump_table(*self._args[:3]))
        self._has_exact = bool(arrays["leaf_exact"].any())
        baseline = float(header["ensemble_baseline"])
        ensemble = Ensemble(*(arrays[k] for k in ("ens_feature", "ens_threshold", "ens_left", "ens_right",
                                                  "ens_value", "ens_roots")), baseline,
                            n_features(self.dim) if self._has_exact else 0)
        table, depth = self_looping(ensemble) if self._has_exact else (np.zeros(0, TREE_NODE), np.zeros(0, np.int32))
        self._exact_args = (table, arrays["ens_value"], arrays["ens_roots"], depth, baseline,
                            float(header["hip_offset"]), float(header["clip"]))
        self._one_shape = (self.dim,)
        self.packed_kernel = pack_kernel((*self._batch_args, *self._exact_args))
        """:attr:`kernel` in three arrays (:func:`pack_kernel`), for compiled callers called once per decision."""
        self.kernel = unpack_kernel(*self.packed_kernel)  # views: the packed tables are held once
        """The tables of :func:`value_one`: ``value_one(x, *evaluator.kernel)`` is ``predict(x)`` for one finite
        step x (d,) inside numba-compiled code (a planner's inner loop, :mod:`pipeline.planner.correct`)."""
        self._args, self._batch_args, self._exact_args = self.kernel[:4], self.kernel[:8], self.kernel[8:]

    @staticmethod
    def _pack(a: dict[str, np.ndarray]) -> tuple[np.ndarray, ...]:
        """The gate's tables as ``_predict`` takes them: box (2, d); nodes (m, 4) int32 (split_dim, left, right,
        row), where a leaf's split_dim holds its kind (polynomial, constant, exact) and a constant leaf's value sits
        in split_value, so that most queries touch two small arrays; the polynomial leaves' (center,
        inv_half_width, coef) rows, renumbered."""
        nodes = np.ascontiguousarray(np.column_stack([a["split_dim"], a["children"], a["leaf_row"]]), dtype=np.int32)
        split_value = np.array(a["split_value"], dtype=np.float64)
        leaf = np.flatnonzero(nodes[:, 1] < 0)
        rows = nodes[leaf, 3]
        exact = a["leaf_exact"][rows] != 0
        constant = ~exact & np.all(a["coef"][rows, 1:] == 0.0, axis=1)
        polynomial = ~exact & ~constant
        nodes[leaf, 0] = np.where(exact, _EXACT, np.where(constant, _CONSTANT, _POLYNOMIAL))
        split_value[leaf[constant]] = a["coef"][rows[constant], 0]
        poly_rows = rows[polynomial]
        nodes[leaf[polynomial], 3] = np.arange(poly_rows.size)
        nodes[leaf[~polynomial], 3] = 0
        leaves = np.column_stack([np.zeros(poly_rows.size), a["center"][poly_rows], a["inv_half_width"][poly_rows],
                                  a["coef"][poly_rows]])
        if leaves.shape[0] == 0:
            leaves = np.zeros((1, leaves.shape[1]))
        return (np.ascontiguousarray(np.stack([a["lower"], a["upper"]])), nodes, split_value,
                np.ascontiguousarray(leaves))

    @classmethod
    def load(cls, path: str | Path) -> Evaluator:
        """Load and verify (schema, version, checksum) an evaluator file; ``EvaluatorFileError`` says what is wrong."""
        path = Path(path)
        if not path.is_file():
            raise EvaluatorFileError(f"{path}: no such evaluator file")
        try:
            with open(path, "rb") as fh:
                if fh.read(4) != b"PK\x03\x04":  # an .npz is a zip archive: anything else needs no parser's words
                    raise EvaluatorFileError(f"{path}: not a blink evaluator (not a numpy .npz archive)")
            with np.load(path, allow_pickle=False) as npz:
                names = ARRAYS if "leaf_exact" in npz.files else ARRAYS_V1
                missing = [k for k in ("header", "checksum", *names) if k not in npz.files]
                if missing:
                    raise EvaluatorFileError(f"{path}: not a blink evaluator (missing {', '.join(missing)})")
                header_bytes = npz["header"].tobytes()
                stored = str(npz["checksum"])
                arrays = {k: npz[k] for k in names}
        except (EvaluatorFileError, MemoryError):
            raise
        except Exception as exc:  # whatever a damaged archive makes zipfile, zlib or numpy's header parser raise
            raise EvaluatorFileError(f"{path}: not a readable evaluator file (corrupted or truncated: {exc})") from None
        try:
            header = json.loads(header_bytes)
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise EvaluatorFileError(f"{path}: unreadable header (corrupted file)") from None
        if header.get("schema") != SCHEMA:
            raise EvaluatorFileError(f"{path}: not a blink evaluator (schema {header.get('schema')!r})")
        version = header.get("schema_version")
        if version not in (1, 2, SCHEMA_VERSION) or (version == 1) != (names == ARRAYS_V1):
            raise EvaluatorFileError(
                f"{path}: evaluator schema version {version!r}, this blink reads 1 to {SCHEMA_VERSION}")
        actual = _checksum(header_bytes, arrays, names)
        if actual != stored:
            raise EvaluatorFileError(f"{path}: checksum mismatch (file {stored[:12]}..., content {actual[:12]}...): "
                                     "the file was modified or damaged")
        for key in ("threshold", "conservative_threshold"):
            value = header.get(key)
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
                raise EvaluatorFileError(f"{path}: header {key} is not a number ({value!r})")
        d = int(header["dim"])
        if version == SCHEMA_VERSION and d != 6:
            raise EvaluatorFileError(f"{path}: a version-{version} evaluator of dimension {d} (version {version} is "
                                     "for turning-step models, dimension 6)")
        if arrays["coef"].shape[1] != 1 + d + d * (d + 1) // 2 or arrays["center"].shape[1] != d:
            raise EvaluatorFileError(f"{path}: inconsistent shapes for dimension {d}")
        if version == 1:
            arrays, header = _without_classifier(arrays, header)
        if arrays["leaf_exact"].shape != (arrays["coef"].shape[0],):
            raise EvaluatorFileError(f"{path}: leaf_exact must have one entry per leaf")
        problem = _tree_problem(arrays)
        if problem:
            raise EvaluatorFileError(f"{path}: {problem}")
        for key in ("ensemble_baseline", "hip_offset", "clip"):
            value = header.get(key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
                raise EvaluatorFileError(f"{path}: header {key} is not a finite number ({value!r})")
        if arrays["leaf_exact"].any():
            if d not in (4, 6):
                raise EvaluatorFileError(f"{path}: a model with exact leaves has dimension 4 or 6, not {d}")
            try:
                Ensemble(*(arrays[k] for k in ("ens_feature", "ens_threshold", "ens_left", "ens_right", "ens_value",
                                               "ens_roots")), float(header["ensemble_baseline"]),
                         n_features(d)).check()
            except ValueError as exc:
                raise EvaluatorFileError(f"{path}: {exc}") from None
        return cls(arrays, header, stored)

    def arrays(self) -> dict[str, np.ndarray]:
        """Copies of the file's arrays by name (the order of ``ARRAYS``)."""
        return {k: self._a[k].copy() for k in ARRAYS}

    def predict(self, x):
        """f_hat (float for one step, (n,) array for a batch); -inf outside the box.

        Raises ``ValueError`` for a wrong number of coordinates or non-finite coordinates.
        """
        if type(x) is np.ndarray and x.shape == self._one_shape and x.dtype == np.float64:
            point = x  # the common single query: no conversion, no copy
        else:
            arr = self._queries(x)
            if arr.ndim == 2:
                return self._batch(np.ascontiguousarray(arr))
            point = np.ascontiguousarray(arr)
        value = _predict_one(point, *self._args)
        if value == -2.0 and not np.all(np.isfinite(point)):
            raise ValueError("queries must be finite numbers")
        if value != value:  # an exact leaf: the classifier's trees answer
            value = exact_one(point, *self._exact_args)
        return float(value)

    def warm(self) -> Evaluator:
        """Load the compiled kernels of ``predict`` (single, batch, and the parallel batch when numba has more than
        one thread), ``gradient`` and ``value_one`` from numba's cache (or compile them), so that the first timed
        query of a planner or a benchmark does not pay for it; returns self."""
        x = np.ascontiguousarray(self.lower, dtype=np.float64)
        self.predict(x)
        self.predict(np.stack([x, x]))
        if numba.get_num_threads() > 1:
            self.predict(np.broadcast_to(x, (PARALLEL_MIN, x.size)))
        self.gradient(x)
        value_one(x, *self.kernel)
        if self._has_exact:
            exact_one(x, *self._exact_args)
        return self

    def _queries(self, x) -> np.ndarray:
        """``x`` as a float array of one step (d,) or a batch (n, d); ``ValueError`` for anything else."""
        try:
            arr = np.asarray(x, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"queries must be numbers, got {type(x).__name__}") from None
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.dim:
            raise ValueError(f"a query has {self.dim} coordinates; got an array of shape {np.shape(x)}")
        return arr

    def _batch(self, arr: np.ndarray) -> np.ndarray:
        out = np.empty(arr.shape[0])
        parallel = arr.shape[0] >= PARALLEL_MIN and numba.get_num_threads() > 1
        if (_predict_parallel if parallel else _predict)(arr, *self._batch_args, out):
            raise ValueError("queries must be finite numbers")
        if self._has_exact:
            (_exact_parallel if parallel else _exact)(arr, out, *self._exact_args)
        return out

    def gradient(self, x) -> np.ndarray:
        """d f_hat / d x, (d,) for one step or (n, d) for a batch (per m): exact for the leaf quadratics (leaf
        models), 0 where f_hat is piecewise constant (constant leaves, the classifier's trees of exact leaves) and
        outside the box. For optimisation-based planners that use f_hat as a constraint: useful with leaf-model
        files; a step model (the shipped release) is piecewise constant, its gradient is 0 everywhere."""
        arr = self._queries(x)
        if not np.all(np.isfinite(arr)):
            raise ValueError("queries must be finite numbers")
        points = np.ascontiguousarray(np.atleast_2d(arr))
        out = np.empty_like(points)
        _gradient(points, *self._batch_args, out)
        return out[0] if arr.ndim == 1 else out

    def feasible(self, x, conservative: bool = False):
        """f_hat > threshold (bool for one step, (n,) bool array for a batch); False outside the box.

        ``conservative=True`` uses the model's second operating point (``conservative_threshold``, chosen on held-out
        samples for a precision target with a one-sided 95 % lower bound, by default 99.9 % and 99.5 %; the model
        card states the model's own): fewer steps accepted, fewer wrongly. A model without one accepts nothing
        conservatively.
        """
        f = self.predict(x)
        return f > (self.conservative_threshold if conservative else self.threshold)

    def __repr__(self) -> str:
        return (f"Evaluator(dim={self.dim}, leaves={self._a['coef'].shape[0]}, threshold={self.threshold}, "
                f"checksum={self.checksum[:12]}...)")
