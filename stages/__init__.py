"""Thin stage entry points: read params.yaml, call the library, write data/, models/, reports/.

Each module has ``run(params_path) -> dict`` (used by the ``blink`` CLI) and a ``__main__`` block (used by
``dvc repro``).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

REPLACE_STALE = "--replace-stale"
"""Flag of the stages that keep resumable outputs (sample, refine, evaluate), given by dvc.yaml: DVC caches the
outputs it made, so an output of other settings is set aside (``<name>.stale.<k>``) instead of refused, and
``dvc exp run -S sample.seed=1`` works."""


def main(run: Callable[..., Any], describe: Callable[[Any], str]) -> None:
    """``__main__`` of a stage module: ``python -m stages.<name> [--replace-stale] [params.yaml]``; bad input exits 2
    in one line."""
    from pipeline.progress import announce_compilation, console
    from pipeline.signals import run_main

    def stage() -> None:
        announce_compilation()
        args = sys.argv[1:]
        options = {"replace_stale": True} if REPLACE_STALE in args else {}
        args = [a for a in args if a != REPLACE_STALE]
        try:
            result = run(args[0] if args else None, **options)
        except ValueError as exc:
            console.print(f"error: {exc}", markup=False)
            sys.exit(2)
        console.print(describe(result), markup=False)

    run_main(stage)  # dvc repro runs the stages as python -m stages.<name>: SIGTERM stops their workers too
