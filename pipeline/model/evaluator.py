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

``feasible(x)`` is ``predict(x) > threshold``. Queries outside [lower, upper] are infeasible: ``predict`` returns
-inf there. Non-finite queries or a wrong width raise ``ValueError``.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numba
import numpy as np

from pipeline.fileio import make_readable
from pipeline.model.ensemble import BLOCK, Ensemble, decision_block, self_looping
from pipeline.model.features import N_FEATURES, features_into

SCHEMA = "blink.evaluator"
SCHEMA_VERSION = 2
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
    header = {**header, "schema": SCHEMA, "schema_version": SCHEMA_VERSION}
    header_bytes = json.dumps(header, sort_keys=True).encode()
    checksum = _checksum(header_bytes, arrays)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, header=np.frombuffer(header_bytes, dtype=np.uint8), checksum=np.array(checksum), **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        make_readable(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return checksum


@numba.njit(cache=True, inline="always")
def _gate_value(x, box, nodes, split_value, leaves):  # pragma: no cover - compiled
    """f_hat of one step x (d,) from the gate's tables: -inf outside the box, NaN in an exact leaf (the caller
    checks that the coordinates are finite)."""
    d = x.shape[0]
    for i in range(d):
        if not (box[0, i] <= x[i] <= box[1, i]):
            return -np.inf
    node = 0
    while nodes[node, 1] >= 0:
        node = nodes[node, 1 + (x[nodes[node, 0]] >= split_value[node])]
    leaf = leaves[nodes[node, 3]]
    if leaf[0] != 0.0:
        return np.nan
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


@numba.njit(cache=True)
def _predict(points, box, nodes, split_value, leaves, out):  # pragma: no cover - compiled
    """f_hat of the polynomial leaves into out; NaN where the leaf is exact (``_exact`` fills those); returns the
    number of non-finite queries. The tables are packed (:meth:`Evaluator._pack`) because a call's cost grows with
    its array arguments, and a single query in a certain box should not pay for twelve.

    points (n, d); box (2, d) lower and upper; nodes (m, 4) int32 (split_dim, left, right, leaf_row); split_value
    (m,); leaves (L, 1 + 2 d + P) (exact flag, center, inv_half_width, coef)."""
    bad = 0
    for k in range(points.shape[0]):
        x = points[k]
        finite = True
        for i in range(x.shape[0]):
            if not np.isfinite(x[i]):
                finite = False
        if not finite:
            bad += 1
            out[k] = -np.inf
            continue
        out[k] = _gate_value(x, box, nodes, split_value, leaves)
    return bad


@numba.njit(cache=True)
def _predict_one(x, box, nodes, split_value, leaves):  # pragma: no cover - compiled
    """f_hat of one step x (d,): NaN in an exact leaf, -inf outside the box, and -2.0 for non-finite coordinates
    (the caller tells that sentinel from a leaf's own -2.0 by checking x: a compiled function cannot raise cheaply)."""
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return -2.0
    return _gate_value(x, box, nodes, split_value, leaves)


@numba.njit(cache=True)
def _exact(points, out, step, feature, threshold, value, roots, depth, baseline, hip_offset, clip):
    # pragma: no cover - compiled
    """out[k] = clip(classifier log-odds of points[k]) wherever out[k] is NaN (an exact leaf), BLOCK queries at a
    time through each tree (:func:`pipeline.model.ensemble.decision_block`)."""
    features = np.empty((BLOCK, N_FEATURES))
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
            decision_block(features, count, step, feature, threshold, value, roots, depth, baseline, result)
            for j in range(count):
                out[index[j]] = min(clip, max(-clip, result[j]))
            count = 0


class Evaluator:
    """A loaded evaluator. ``Evaluator.load(path)``, then ``predict(x)`` / ``feasible(x)`` for one step (4,) or a
    batch (n, 4) of steps (x_s, y_s, x_e, y_e) in m."""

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
        self._has_exact = bool(arrays["leaf_exact"].any())
        baseline = float(header["ensemble_baseline"])
        ensemble = Ensemble(*(arrays[k] for k in ("ens_feature", "ens_threshold", "ens_left", "ens_right",
                                                  "ens_value", "ens_roots")), baseline, N_FEATURES)
        tables = self_looping(ensemble) if self._has_exact else (np.zeros(0, np.int32), np.zeros(0, np.int32),
                                                                   np.zeros(0), np.zeros(0, np.int32))
        step, feature, threshold, depth = tables
        self._exact_args = (step, feature, threshold, arrays["ens_value"], arrays["ens_roots"], depth, baseline,
                            float(header["hip_offset"]), float(header["clip"]))
        self._one_out = np.empty(1)
        self._one_shape = (self.dim,)

    @staticmethod
    def _pack(a: dict[str, np.ndarray]) -> tuple[np.ndarray, ...]:
        """The gate's tables as ``_predict`` takes them: box (2, d), nodes (m, 4) int32, split_value (m,), leaves
        (L, 1 + 2 d + P)."""
        nodes = np.ascontiguousarray(np.column_stack([a["split_dim"], a["children"], a["leaf_row"]]), dtype=np.int32)
        leaves = np.ascontiguousarray(np.column_stack([a["leaf_exact"].astype(np.float64), a["center"],
                                                       a["inv_half_width"], a["coef"]]))
        return (np.ascontiguousarray(np.stack([a["lower"], a["upper"]])), nodes,
                np.ascontiguousarray(a["split_value"], dtype=np.float64), leaves)

    @classmethod
    def load(cls, path: str | Path) -> Evaluator:
        """Load and verify (schema, version, checksum) an evaluator file; ``EvaluatorFileError`` says what is wrong."""
        path = Path(path)
        if not path.is_file():
            raise EvaluatorFileError(f"{path}: no such evaluator file")
        try:
            with np.load(path, allow_pickle=False) as npz:
                names = ARRAYS if "leaf_exact" in npz.files else ARRAYS_V1
                missing = [k for k in ("header", "checksum", *names) if k not in npz.files]
                if missing:
                    raise EvaluatorFileError(f"{path}: not a blink evaluator (missing {', '.join(missing)})")
                header_bytes = npz["header"].tobytes()
                stored = str(npz["checksum"])
                arrays = {k: npz[k] for k in names}
        except EvaluatorFileError:
            raise
        except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
            raise EvaluatorFileError(f"{path}: not a readable evaluator file (corrupted or truncated: {exc})") from None
        try:
            header = json.loads(header_bytes)
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise EvaluatorFileError(f"{path}: unreadable header (corrupted file)") from None
        if header.get("schema") != SCHEMA:
            raise EvaluatorFileError(f"{path}: not a blink evaluator (schema {header.get('schema')!r})")
        version = header.get("schema_version")
        if version not in (1, SCHEMA_VERSION) or (version == 1) != (names == ARRAYS_V1):
            raise EvaluatorFileError(
                f"{path}: evaluator schema version {version}, this blink reads 1 and {SCHEMA_VERSION}")
        actual = _checksum(header_bytes, arrays, names)
        if actual != stored:
            raise EvaluatorFileError(f"{path}: checksum mismatch (file {stored[:12]}..., content {actual[:12]}...): "
                                     "the file was modified or damaged")
        for key in ("threshold", "conservative_threshold"):
            value = header.get(key)
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
                raise EvaluatorFileError(f"{path}: header {key} is not a number ({value!r})")
        d = int(header["dim"])
        if arrays["coef"].shape[1] != 1 + d + d * (d + 1) // 2 or arrays["center"].shape[1] != d:
            raise EvaluatorFileError(f"{path}: inconsistent shapes for dimension {d}")
        if version == 1:
            arrays, header = _without_classifier(arrays, header)
        if arrays["leaf_exact"].shape != (arrays["coef"].shape[0],):
            raise EvaluatorFileError(f"{path}: leaf_exact must have one entry per leaf")
        for key in ("ensemble_baseline", "hip_offset", "clip"):
            value = header.get(key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
                raise EvaluatorFileError(f"{path}: header {key} is not a finite number ({value!r})")
        if arrays["leaf_exact"].any():
            try:
                Ensemble(*(arrays[k] for k in ("ens_feature", "ens_threshold", "ens_left", "ens_right", "ens_value",
                                               "ens_roots")), float(header["ensemble_baseline"]), N_FEATURES).check()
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
            value = _predict_one(x, *self._args)  # the common single query: no conversion, no copy
            if value == value:
                if value == -2.0 and not np.all(np.isfinite(x)):
                    raise ValueError("queries must be finite numbers")
                return value
            arr = np.ascontiguousarray(x).reshape(1, self.dim)
            out = self._one_out
            out[0] = value
            _exact(arr, out, *self._exact_args)
            return float(out[0])
        else:
            try:
                arr = np.asarray(x, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"queries must be numbers, got {type(x).__name__}") from None
            if arr.ndim == 1:
                arr = arr.reshape(1, -1)
                if arr.shape[1] != self.dim:
                    raise ValueError(f"a query has {self.dim} coordinates; got an array of shape {np.shape(x)}")
            elif arr.ndim != 2 or arr.shape[1] != self.dim:
                raise ValueError(f"a query has {self.dim} coordinates; got an array of shape {np.shape(x)}")
            else:
                return self._batch(np.ascontiguousarray(arr))
        out = self._one_out
        if _predict(arr, *self._args, out):
            raise ValueError("queries must be finite numbers")
        if out[0] != out[0]:
            _exact(arr, out, *self._exact_args)
        return float(out[0])

    def _batch(self, arr: np.ndarray) -> np.ndarray:
        out = np.empty(arr.shape[0])
        if _predict(arr, *self._args, out):
            raise ValueError("queries must be finite numbers")
        if self._has_exact:
            _exact(arr, out, *self._exact_args)
        return out

    def feasible(self, x, conservative: bool = False):
        """f_hat > threshold (bool for one step, (n,) bool array for a batch); False outside the box.

        ``conservative=True`` uses the model's second operating point (``conservative_threshold``, chosen on held-out
        samples for a precision of 99.9 % with a one-sided 95 % lower bound of 99.5 %): fewer steps accepted, fewer
        wrongly. A model without one accepts nothing conservatively.
        """
        f = self.predict(x)
        return f > (self.conservative_threshold if conservative else self.threshold)

    def __repr__(self) -> str:
        return (f"Evaluator(dim={self.dim}, leaves={self._a['coef'].shape[0]}, threshold={self.threshold}, "
                f"checksum={self.checksum[:12]}...)")
