"""A git revision of this repository checked out in a temporary worktree, for benchmarks that time the previous
implementation beside the current one in the same run (its ``pipeline`` imported with ``PYTHONPATH`` = the
worktree; a worktree starts without numba's cache, so time it only after an untimed first call)."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import time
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


def blink_in(tree: Path, workdir: Path, *args: str, prelude: str = "", env: dict[str, str] | None = None
             ) -> tuple[str, float]:
    """Run ``blink ARGS --params TREE/params.yaml`` with the ``pipeline`` of ``tree`` (PYTHONPATH) in ``workdir``,
    where a command writes its reports (``blink refine`` draws reports/tree_slice.png), so that a benchmark leaves the
    repository's own alone: (its stdout, its wall clock in s). SystemExit with the end of its stderr if it fails.
    ``prelude``: Python run in the CLI's process first, with this folder (``benchmarks/``) importable there and in its
    workers (``f_trace.PRELUDE``); ``env``: more environment variables."""
    t0 = time.perf_counter()
    path = f"{tree}{os.pathsep}{Path(__file__).resolve().parent}" if prelude else str(tree)
    done = subprocess.run([sys.executable, "-c", f"{prelude}\nfrom pipeline.cli import app; app()", *args,
                           "--params", str(tree / "params.yaml")], cwd=workdir, capture_output=True, text=True,
                          env={**os.environ, **(env or {}), "PYTHONPATH": path})
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        tail = "\n".join(done.stderr.strip().splitlines()[-5:]) or "no message"
        raise SystemExit(f"blink {' '.join(args)} with the pipeline of {tree} failed:\n{tail}")
    return done.stdout, seconds


def alternate(rounds: int) -> Iterator[tuple[int, str]]:
    """(round, "previous" or "current") for ``rounds`` rounds, each side first in every other round."""
    for r in range(rounds):
        for who in ("previous", "current") if r % 2 == 0 else ("current", "previous"):
            yield r, who
