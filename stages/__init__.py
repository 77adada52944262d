"""Thin stage entry points: read params.yaml, call the library, write data/, models/, reports/.

Each module has ``run(params_path) -> dict`` (used by the ``blink`` CLI) and a ``__main__`` block (used by
``dvc repro``).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any


def main(run: Callable[..., Any], describe: Callable[[Any], str]) -> None:
    """``__main__`` of a stage module: ``python -m stages.<name> [params.yaml]``; bad input exits 2 in one line."""
    from pipeline.progress import console

    try:
        result = run(sys.argv[1] if len(sys.argv) > 1 else None)
    except ValueError as exc:
        console.print(f"error: {exc}", markup=False)
        sys.exit(2)
    console.print(describe(result), markup=False)
