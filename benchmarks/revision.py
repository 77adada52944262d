"""A git revision of this repository checked out in a temporary worktree, for benchmarks that time the previous
implementation beside the current one in the same run (its ``pipeline`` imported with ``PYTHONPATH`` = the
worktree; a worktree starts without numba's cache, so time it only after an untimed first call)."""

from __future__ import annotations

import contextlib
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def worktree(revision: str) -> Iterator[Path]:
    """The path of a detached worktree of ``revision``, removed on exit."""
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "baseline"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(tree), revision], check=True,
                       capture_output=True)
        try:
            yield tree
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)], check=False,
                           capture_output=True)
