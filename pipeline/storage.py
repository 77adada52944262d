"""Generic HDF5 helpers: open with a one-line error, schema checks, atomic writes, SHA-256 seals.

Every writer writes to a temporary file in the destination folder and renames it into place, so a crash never
leaves a half-written file under the final name. Each file format has its reader and writer next to its schema
and version (e.g. :mod:`pipeline.gait.trajectory_file`); layouts are documented in ``docs/data_formats.md``.

Every file :func:`atomic_h5` writes is sealed: its first 4 096 bytes (an HDF5 user block, which HDF5 skips) hold
the SHA-256 of the rest of the file and of each dataset's raw bytes (HDF5 stores small datasets raw: a flipped byte
would otherwise read as another number, and a flipped byte of its structure can make the library loop).
:func:`open_h5` checks the seal before HDF5 reads anything: a mismatch is a ``ValueError`` naming the file and the
damaged dataset. Files without a seal (other tools' walk files, files written before the seal) are read as they
are.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
import zlib
from collections.abc import Iterator
from pathlib import Path

import h5py

from pipeline.fileio import make_readable


def open_h5(path: str | Path) -> h5py.File:
    """Open an HDF5 file for reading after checking its seal (:func:`verify_seal`); ``ValueError`` in one line if
    it is missing, damaged or not HDF5."""
    try:
        verify_seal(path)
        return h5py.File(path, "r")
    except OSError as exc:
        raise ValueError(f"{path}: not a readable HDF5 file ({exc})") from None


USERBLOCK = 4096
"""Bytes before the HDF5 superblock (an HDF5 user block, ignored by HDF5 readers) that hold the seal."""
MAGIC = b"BLINK-SEAL 1\n"


def _data_ranges(path: str | Path) -> list[tuple[str, int, int]]:
    """(dataset name, file offset, bytes) of the raw data of every dataset (each chunk of a chunked one)."""
    ranges: list[tuple[str, int, int]] = []

    def visit(name: str, obj) -> None:
        if not isinstance(obj, h5py.Dataset):
            return
        if obj.chunks:
            for i in range(obj.id.get_num_chunks()):
                info = obj.id.get_chunk_info(i)
                ranges.append((name, int(info.byte_offset), int(info.size)))
        elif obj.id.get_offset() is not None:
            ranges.append((name, int(obj.id.get_offset()), int(obj.id.get_storage_size())))

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return ranges


def seal_file(path: str | Path) -> None:
    """Write the seal into the user block of a closed file: the SHA-256 of every byte after it, and a table of the
    datasets' byte ranges with a digest of each (zlib JSON, left out if it does not fit) to name what is damaged."""
    ranges = _data_ranges(path)
    with open(path, "r+b") as fh:
        table = []
        for name, off, size in ranges:  # one range at a time: a 10 M-sample file is never held twice in memory
            fh.seek(off)
            table.append([name, off, size, hashlib.sha256(fh.read(size)).hexdigest()[:16]])
        fh.seek(USERBLOCK)
        whole = hashlib.sha256()
        for block in iter(lambda: fh.read(1 << 20), b""):
            whole.update(block)
        packed = zlib.compress(json.dumps(table).encode(), 9)
        head = MAGIC + whole.hexdigest().encode() + b"\n"
        if len(head) + 4 + len(packed) <= USERBLOCK:
            head += len(packed).to_bytes(4, "little") + packed
        fh.seek(0)
        fh.write(head.ljust(USERBLOCK, b"\0"))


def _damaged(head: bytes, fh) -> list[str]:
    """Names of the datasets whose bytes no longer match the seal's table ([] if none, or no usable table)."""
    try:
        at = len(MAGIC) + 65
        size = int.from_bytes(head[at: at + 4], "little")
        table = json.loads(zlib.decompress(head[at + 4: at + 4 + size]))
        names = []
        for name, off, size, digest in table:
            fh.seek(off)
            if hashlib.sha256(fh.read(size)).hexdigest()[:16] != digest and name not in names:
                names.append(name)
        return names
    except Exception:  # noqa: BLE001 - a damaged table names nothing
        return []


def verify_seal(path: str | Path) -> None:
    """``ValueError`` naming the file (and the dataset when the seal's table can tell) if a sealed file's bytes do
    not match its seal; checked before HDF5 parses anything, so a damaged structure never reaches the library.
    Files without a seal (written by other tools, or before files were sealed) pass."""
    with open(path, "rb") as fh:
        head = fh.read(USERBLOCK)
        if not head.startswith(MAGIC):
            return
        h = hashlib.sha256()
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
        if h.hexdigest().encode() == head[len(MAGIC): len(MAGIC) + 64]:
            return
        names = _damaged(head, fh)
    what = (f"dataset {', '.join(repr(n) for n in names)} does not" if names
            else "the file's structure (HDF5 metadata, attributes or the seal) does not")
    raise ValueError(f"{path}: {what} match its SHA-256 (modified or damaged file)")


def check_schema(f: h5py.File, path: str | Path, schema: str, version: int | tuple[int, ...], what: str) -> None:
    """``ValueError`` unless the open file ``f`` carries ``schema`` at ``version`` (or one of the versions)
    (``what``: e.g. "samples")."""
    if f.attrs.get("schema") != schema:
        raise ValueError(f"{path}: not a blink {what} file (schema {f.attrs.get('schema')!r})")
    found = int(f.attrs.get("schema_version", -1))
    versions = (version,) if isinstance(version, int) else tuple(version)
    if found not in versions:
        raise ValueError(f"{path}: {what} schema version {found}, this blink reads "
                         f"{' and '.join(str(v) for v in versions)}")


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (its folder made if missing) for the caller to write a new file at; on a
    clean exit the file is flushed to disk (fsync), given the usual mode of new files and renamed to ``path``, so
    that ``path`` only ever holds a complete file. ``ValueError`` in one line when the folder cannot take it or a
    write fails (the caller's too); nothing is left behind."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise ValueError(f"{path}: cannot write there ({exc.strerror or exc})") from None
    os.close(fd)
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        make_readable(tmp)
        os.replace(tmp, path)
    except OSError as exc:  # disk full, read-only or vanished folder: one line, nothing left behind
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise ValueError(f"{path}: cannot write ({exc.strerror or exc})") from None  # incl. the caller's writes
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_h5(path: str | Path) -> Iterator[h5py.File]:
    """Open a new HDF5 file that appears at ``path`` only once it is complete and sealed (write, seal, fsync,
    rename: :func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w", userblock_size=USERBLOCK) as f:
            yield f
        seal_file(tmp)
