"""QP sequence files (HDF5, schema ``blink.qp_sequence`` version 1): :func:`write_qp_sequence` and
:func:`read_qp_sequence`, layout in ``docs/data_formats.md``.

Datasets carry qpsolvers' names: ``P`` (K, n, n), ``q`` (K, n), and those of ``G`` (K, m, n) / ``h`` (K, m),
``A`` (K, p, n) / ``b`` (K, p), ``lb`` / ``ub`` (K, n) the sequence has (+-inf for free variables). Attributes:
``name`` and ``formulation`` (JSON: the paper and the generator's parameters). Any HDF5 reader opens them
(h5py, MATLAB's ``h5read``, HDFView).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pipeline.mpc.qpsets.sequence import FIELDS, QPSequence
from pipeline.storage import atomic_h5, check_schema, open_h5

SCHEMA = "blink.qp_sequence"
SCHEMA_VERSION = 1


def write_qp_sequence(sequence: QPSequence, path: str | Path) -> Path:
    """Write ``sequence`` to ``path`` atomically (sealed, gzip-compressed per QP)."""
    path = Path(path)
    with atomic_h5(path) as f:
        f.attrs.update({"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "name": sequence.name,
                        "formulation": json.dumps(sequence.formulation)})
        for key in FIELDS:
            data = getattr(sequence, key)
            if data is not None:
                f.create_dataset(key, data=data, chunks=(1,) + data.shape[1:], compression="gzip",
                                 compression_opts=4, shuffle=True)
    return path


def read_qp_sequence(path: str | Path) -> QPSequence:
    """Read and validate a QP sequence file: ``ValueError`` in one line naming the file and the field for a foreign
    schema, a missing ``P`` / ``q``, non-numeric or non-finite matrices, or shapes that do not fit together."""
    path = Path(path)
    with open_h5(path) as f:
        check_schema(f, path, SCHEMA, SCHEMA_VERSION, "QP sequence")
        arrays = {}
        for key in FIELDS:
            if key not in f:
                if key in ("P", "q"):
                    raise ValueError(f"{path}: missing field {key!r}")
                arrays[key] = None
                continue
            try:
                arrays[key] = np.asarray(f[key], dtype=np.float64)
            except (TypeError, ValueError, OSError):
                raise ValueError(f"{path}: field {key!r} must hold numbers, got {f[key].dtype}") from None
            finite = np.isfinite(arrays[key]) if key not in ("lb", "ub") else ~np.isnan(arrays[key])
            if not finite.all():
                raise ValueError(f"{path}: field {key!r} has non-finite entries")
        name = str(f.attrs.get("name", path.stem))
        try:
            formulation = json.loads(f.attrs.get("formulation", "{}"))
        except (TypeError, json.JSONDecodeError):
            raise ValueError(f"{path}: attribute 'formulation' is not JSON") from None
    if arrays["q"].ndim != 2:
        raise ValueError(f"{path}: field 'q' must be (K, n), got {arrays['q'].shape}")
    try:
        return QPSequence(name=name, formulation=formulation, **arrays)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
