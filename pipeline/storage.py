"""Generic HDF5 helpers: open with a one-line error, schema checks, atomic writes.

Every writer writes to a temporary file in the destination folder and renames it into place, so a crash never
leaves a half-written file under the final name. Each file format has its reader and writer next to its schema
and version (e.g. :mod:`pipeline.gait.trajectory_file`); layouts are documented in ``docs/data_formats.md``.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import h5py

from pipeline.fileio import make_readable


def open_h5(path: str | Path) -> h5py.File:
    """Open an HDF5 file for reading; ``ValueError`` in one line if it is missing or not HDF5."""
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise ValueError(f"{path}: not a readable HDF5 file ({exc})") from None


def check_schema(f: h5py.File, path: str | Path, schema: str, version: int, what: str) -> None:
    """``ValueError`` unless the open file ``f`` carries ``schema`` at ``version`` (``what``: e.g. "samples")."""
    if f.attrs.get("schema") != schema:
        raise ValueError(f"{path}: not a blink {what} file (schema {f.attrs.get('schema')!r})")
    found = int(f.attrs.get("schema_version", -1))
    if found != version:
        raise ValueError(f"{path}: {what} schema version {found}, this blink reads {version}")


@contextlib.contextmanager
def atomic_h5(path: str | Path) -> Iterator[h5py.File]:
    """Open a new HDF5 file that appears at ``path`` only once it is complete (write, fsync, rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            yield f
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        make_readable(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
