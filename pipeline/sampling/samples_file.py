"""Samples files (``blink.samples`` version 1, ``data/samples.h5``) and their journal chunks: schema, reader, writer.

Imports no oracle code (reading samples needs h5py and numpy only). The per-sample arrays are :data:`ARRAYS` plus
``id`` and ``messages``; the layout is in ``docs/data_formats.md``. The same rows are the journal files of
sampling (``<out>.journal/chunk_<i>.h5``, HDF5: :func:`write_rows`, :func:`read_rows`) and of refinement (one
small ``.npz`` a round, :func:`write_round`, :func:`read_round`; see :mod:`pipeline.sampling.tree_file`).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np

from pipeline import __version__
from pipeline.params import TERM_NAMES
from pipeline.storage import atomic_h5, atomic_path, check_schema, open_h5

if TYPE_CHECKING:  # pragma: no cover
    from pipeline.oracle.feasibility import FeasibilityBatch

SAMPLES_SCHEMA = "blink.samples"
SAMPLES_SCHEMA_VERSION = 1
CHUNK_SCHEMA = "blink.samples.chunk"
ARRAYS = ("x", "f", "terms", "margins", "ticks", "limiting", "ik_residual", "status")


def identity_hash(identity: dict) -> str:
    """SHA-256 of a run identity (JSON with sorted keys), hex."""
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()


def read_samples(path: str | Path) -> tuple[dict, dict[str, np.ndarray]]:
    """Identity and arrays (``id`` plus :data:`ARRAYS`, and ``messages``) of a samples file; ``ValueError`` if not
    one."""
    path = Path(path)
    with open_h5(path) as f:
        check_schema(f, path, SAMPLES_SCHEMA, SAMPLES_SCHEMA_VERSION, "samples")
        missing = [k for k in ("id", *ARRAYS, "messages") if k not in f]
        if missing:
            raise ValueError(f"{path}: missing dataset(s) {', '.join(missing)}")
        identity = json.loads(f.attrs["identity"])
        arrays = {k: np.asarray(f[k]) for k in ("id", *ARRAYS)}
        arrays["messages"] = read_messages(f["messages"])
    n = arrays["id"].size
    if any(arrays[k].shape[0] != n for k in ARRAYS) or not np.array_equal(arrays["id"], np.arange(n)):
        raise ValueError(f"{path}: inconsistent samples file (ids are not 0..{n - 1} or lengths differ)")
    return identity, arrays


def write_samples(path: str | Path, identity: dict, arrays: dict[str, np.ndarray], budget: int) -> None:
    """Write a samples file atomically (the reader is :func:`read_samples`)."""
    with atomic_h5(path) as f:
        f.attrs["schema"] = SAMPLES_SCHEMA
        f.attrs["schema_version"] = SAMPLES_SCHEMA_VERSION
        f.attrs["blink_version"] = __version__
        f.attrs["identity"] = json.dumps(identity, sort_keys=True)
        f.attrs["identity_sha256"] = identity_hash(identity)
        f.attrs["seed"] = identity["seed"]
        f.attrs["lower"] = identity["lower"]
        f.attrs["upper"] = identity["upper"]
        f.attrs["budget"] = budget
        f.attrs["term_names"] = json.dumps(list(TERM_NAMES))
        write_arrays(f, {k: arrays[k] for k in ("id", *ARRAYS, "messages")})


def write_arrays(group: h5py.Group, arrays: dict[str, np.ndarray]) -> None:
    """Per-sample arrays into an open file or group, in the given order (``messages`` as variable-length strings)."""
    for k, v in arrays.items():
        if k == "messages":
            group.create_dataset(k, data=np.asarray(v, dtype=object), dtype=h5py.string_dtype())
        else:
            group.create_dataset(k, data=v, compression="gzip" if v.size > 1024 else None)


def read_messages(dataset: h5py.Dataset) -> np.ndarray:
    """The ``messages`` dataset as an object array of str."""
    return np.array([m.decode() if isinstance(m, bytes) else m for m in dataset[...]], dtype=object)


def batch_rows(batch: FeasibilityBatch, ids: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The per-sample arrays of a batch as stored (``id`` first when given, :data:`ARRAYS`, ``messages``)."""
    out = {} if ids is None else {"id": np.asarray(ids, dtype=np.int64)}
    out.update({k: getattr(batch, k) for k in ARRAYS})
    out["ticks"] = out["ticks"].astype(np.int32)
    out["messages"] = np.array([storable_message(m) for m in batch.messages], dtype=object)
    return out


def storable_message(message: str) -> str:
    """``message`` as every file of samples can hold it, so that a journal's rows and the final file's agree: NUL
    characters written out as ``\\x00`` (HDF5 strings end at a NUL; numpy's unicode arrays drop trailing ones) and
    what UTF-8 cannot encode (lone surrogates) as backslash escapes; any other message is unchanged."""
    message = str(message)
    if "\x00" in message:
        message = message.replace("\x00", "\\x00")
    try:
        message.encode("utf-8")
    except UnicodeEncodeError:
        message = message.encode("utf-8", "backslashreplace").decode("utf-8")
    return message


def write_rows(path: Path, schema: str, rows: dict[str, np.ndarray]) -> None:
    """A journal file: ``rows`` and the ``schema`` attribute, written atomically."""
    with atomic_h5(path) as f:
        f.attrs["schema"] = schema
        f.attrs["count"] = rows["f"].size
        write_arrays(f, rows)


def write_round(path: Path, schema: str, rows: dict[str, np.ndarray]) -> None:
    """A refinement round's journal file: ``rows`` (:func:`batch_rows`) and the ``schema`` in one uncompressed
    ``.npz`` (``messages`` as a unicode array, so that it loads without pickle), written atomically
    (:func:`pipeline.storage.atomic_path`: temporary file, fsync, rename). A round of 16 takes ~0.25 ms of CPU
    besides the fsync (~0.5 ms), against ~1.5 ms besides it for the HDF5 of :func:`write_rows`: ``blink refine``
    writes one a round in a thread while its workers evaluate the next, and the HDF5 write's CPU and GIL came out of
    their time and the tree's (docs/results.md, session 19)."""
    arrays = {k: np.asarray(v) for k, v in rows.items() if k != "messages"}
    arrays["messages"] = np.array([str(m) for m in rows["messages"]], dtype=str)
    arrays["schema"] = np.array(schema)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)


def read_round(path: Path, schema: str, keys: tuple[str, ...] = ARRAYS) -> dict[str, np.ndarray] | None:
    """The rows of a round file written by :func:`write_round` (``messages`` an object array of str, as
    :func:`read_rows` gives), or None if absent, not that schema or unreadable: round files are only ever renamed
    into place complete, so anything else is simply redone."""
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as npz:
            if "schema" not in npz.files or str(npz["schema"]) != schema:
                return None
            rows = {k: npz[k] for k in keys}
            rows["messages"] = np.array([str(m) for m in npz["messages"]], dtype=object)
            return rows
    except Exception:  # missing, foreign or damaged, whatever numpy's or zipfile's parser then raises: redone
        return None


def read_rows(path: Path, schema: str, keys: tuple[str, ...] = ARRAYS) -> dict[str, np.ndarray] | None:
    """The rows of a journal file written by :func:`write_rows`, or None if absent or not that schema.

    Journal files are only ever renamed into place complete, so anything unreadable is simply redone.
    """
    try:
        with open_h5(path) as f:
            if f.attrs.get("schema") != schema:
                return None
            rows = {k: np.asarray(f[k]) for k in keys}
            rows["messages"] = read_messages(f["messages"])
            return rows
    except (OSError, KeyError, ValueError):  # damaged: redone
        return None
