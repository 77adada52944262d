"""Stage ``publish``: a versioned release of models/<name>.npz in models/registry/<name>/<version>/.

    python -m stages.publish [params.yaml]
"""

from __future__ import annotations

import json
from pathlib import Path

from pipeline import params as params_mod
from pipeline.model.registry import publish
from stages import main
from stages.evaluate import METRICS
from stages.export import model_path

REGISTRY = Path("models/registry")


def run(params_path: str | Path | None = None, version: str | None = None) -> Path:
    cfg = params_mod.model_params(params_path, version=version)
    metrics = json.loads(METRICS.read_text()) if METRICS.exists() else None
    return publish(model_path(params_path), metrics, REGISTRY, cfg.name, cfg.version,
                   params=params_mod.load_yaml(params_path), dvc_remote=cfg.dvc_remote)


def describe(folder: Path) -> str:
    return f"published {folder}"


if __name__ == "__main__":
    main(run, describe)
