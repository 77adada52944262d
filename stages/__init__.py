"""Thin stage entry points: read params.yaml, call the library, write data/, models/, reports/.

Each module has ``run(params_path) -> dict`` (used by the ``blink`` CLI) and a ``__main__`` block (used by
``dvc repro``).
"""
