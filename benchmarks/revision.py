"""A git revision of this repository checked out in a temporary worktree, for benchmarks that time the previous
implementation beside the current one in the same run (its ``pipeline`` imported with ``PYTHONPATH`` = the
worktree; a worktree starts without numba's cache, so time it only after an untimed first call)."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def worktree(revision: str) -> Iterator[Path]:
    """The path of a detached worktree of ``revision``, removed on exit."""
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "baseline"
        added = subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(tree), revision],
                               capture_output=True, text=True)
        if added.returncode != 0:
            raise SystemExit(f"cannot check out revision {revision!r}: {added.stderr.strip().splitlines()[-1]}")
        try:
            yield tree
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)], check=False,
                           capture_output=True)


def python_in(tree: Path, *args: str) -> str:
    """Run ``python *args`` with the ``pipeline`` of the worktree ``tree`` (cwd and PYTHONPATH); its stdout.
    SystemExit with its stderr if it fails."""
    out = subprocess.run([sys.executable, *args], cwd=tree, capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(tree)})
    if out.returncode != 0:
        raise SystemExit(f"the baseline revision's run failed:\n{out.stderr}")
    return out.stdout


def alternate(rounds: int) -> Iterator[tuple[int, str]]:
    """(round, "previous" or "current") for ``rounds`` rounds, each side first in every other round."""
    for r in range(rounds):
        for who in ("previous", "current") if r % 2 == 0 else ("current", "previous"):
            yield r, who
