"""Dependency-free file helpers (standard library only): file modes, checksums, JSON-safe values.

Kept apart from :mod:`pipeline.storage` (h5py) so that loading an evaluator needs numpy and numba only.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path


def make_readable(path: str | Path) -> None:
    """Give a file made by ``mkstemp`` (mode 0600) the usual mode of new files (0666 minus the umask)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def fsync_path(path: str | Path) -> None:
    """Flush a file's or a folder's content (a folder: its entries) to disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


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


class OutputLockedError(ValueError):
    """Another process is writing the same output (a one-line error of the CLI, exit 2)."""


def _holder(fd: int) -> str:
    os.lseek(fd, 0, os.SEEK_SET)
    text = os.read(fd, 64).decode(errors="replace").strip()
    return text or "unknown"


@contextlib.contextmanager
def output_lock(path: str | Path) -> Iterator[Path]:
    """Hold the exclusive lock of the output ``path`` while writing it: ``<path>.lock`` holds the writer's PID
    under an ``flock``, so a second writer is refused at once with :class:`OutputLockedError` naming that PID.
    The kernel releases the lock when its holder dies (even by SIGKILL): a lock file left behind is simply taken
    over by the next writer. Yields the lock file's path; removes it on exit."""
    lock = Path(f"{path}.lock")
    made = _missing_folders(lock.parent)
    while True:
        try:
            lock.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as exc:  # before any work: a folder that cannot be written is bad input
            raise ValueError(f"{path}: cannot write there ({exc.strerror or exc})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise OutputLockedError(f"{path} is being written by another process (PID {holder}): wait for it to "
                                    "finish or stop it") from None
        try:
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # its previous holder removed that file after we opened it: lock the current one
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield lock
    finally:
        with contextlib.suppress(FileNotFoundError):
            lock.unlink()
        os.close(fd)
        _remove_empty(made)  # a run that failed before writing leaves no empty folder behind


def check_writable(folder: str | Path) -> Path:
    """Check that a file can be written in ``folder``: ``ValueError`` in one line if not (called before long work
    whose results would otherwise be lost at the end). The folders it makes for the test are removed again, so
    that a command failing later leaves none behind: the writers make their own."""
    folder = Path(folder)
    made = _missing_folders(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise ValueError(f"{folder}: cannot write there ({exc.strerror or exc})") from None
    finally:
        _remove_empty(made)
    return folder


def _missing_folders(folder: Path) -> list[Path]:
    """``folder`` and its ancestors that do not exist yet, the deepest first: what a ``mkdir(parents=True)`` makes."""
    return [p for p in (folder, *folder.parents) if not p.exists()]


def _remove_empty(folders: list[Path]) -> None:
    """Remove those of ``folders`` (the deepest first) that are empty; the others stay."""
    for folder in folders:
        with contextlib.suppress(OSError):
            folder.rmdir()


def locks_output(output_of: Callable[..., str | Path]) -> Callable:
    """Decorator: hold :func:`output_lock` of ``output_of(*args, **kwargs)`` while the function runs."""

    def decorate(function: Callable) -> Callable:
        @functools.wraps(function)
        def locked(*args, **kwargs):
            with output_lock(output_of(*args, **kwargs)):
                return function(*args, **kwargs)

        return locked

    return decorate


def json_safe(value):
    """``value`` with NaN and infinities replaced by None, so that it is valid JSON (DVC metrics)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
