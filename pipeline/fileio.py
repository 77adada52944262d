"""Dependency-free file helpers (standard library only): file modes, checksums, JSON-safe values.

Kept apart from :mod:`pipeline.storage` (h5py) so that loading an evaluator needs numpy and numba only.
"""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path


def make_readable(path: str | Path) -> None:
    """Give a file made by ``mkstemp`` (mode 0600) the usual mode of new files (0666 minus the umask)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def sha256_file(path: str | Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def set_aside(path: str | Path) -> Path:
    """Rename a file or folder to the first free ``<name>.stale.<k>`` beside it (k = 1, 2, ...) and return the new
    path: how a run told to replace an output made with other settings keeps the old one instead of deleting it."""
    path = Path(path)
    k = 1
    while (target := path.with_name(f"{path.name}.stale.{k}")).exists():
        k += 1
    path.rename(target)
    return target


def json_safe(value):
    """``value`` with NaN and infinities replaced by None, so that it is valid JSON (DVC metrics)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
