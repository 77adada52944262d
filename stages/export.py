"""Stage ``export``: data/leaf_models.h5 -> models/<name>.npz, the compact evaluator (numpy + numba to load).

    python -m stages.export [params.yaml]
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import h5py
import numpy as np

from pipeline import __version__
from pipeline import params as params_mod
from pipeline.evaluator import write_evaluator
from pipeline.leaf_models import LeafModels, evaluator_arrays
from stages import main
from stages.fit import MODELS


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def model_path(params_path: str | Path = params_mod.DEFAULT_PARAMS_PATH) -> Path:
    return Path("models") / f"{params_mod.model_params(params_path).name}.npz"


def run(params_path: str | Path = params_mod.DEFAULT_PARAMS_PATH) -> dict:
    cfg = params_mod.model_params(params_path)
    try:
        f = h5py.File(MODELS, "r")
    except OSError as exc:
        raise ValueError(f"{MODELS}: cannot read the leaf models ({exc}); run `blink fit` first") from None
    with f:
        if f.attrs.get("schema") != "blink.leaf_models":
            raise ValueError(f"{MODELS}: not a blink leaf-models file")
        nodes = {k: np.asarray(f["nodes"][k]) for k in f["nodes"]}
        models = LeafModels(**{k: np.asarray(f[k]) for k in ("leaves", "center", "inv_half_width", "coef", "constant")},
                            variant=str(f.attrs["variant"]))
        tree_path = Path(f.attrs["tree"])
        tree_identity = json.loads(f.attrs["tree_identity"])
    all_params = params_mod.load_yaml(params_path)
    header = {
        "dim": int(models.center.shape[1]),
        "threshold": cfg.threshold,
        "name": cfg.name,
        "robot": "talos",
        "step_fields": ["x_s", "y_s", "x_e", "y_e"],
        "units": "m, in the right (support) sole frame; left sole swings",
        "variant": models.variant,
        "leaves": int(models.leaves.size),
        "training": {"tree_file": str(tree_path), "tree_sha256": file_sha256(tree_path), "tree_identity": tree_identity},
        "params": {k: all_params.get(k) for k in ("gait", "oracle", "sample", "refine", "model")},
        "blink_version": __version__,
    }  # no creation time: the same inputs give a byte-identical evaluator (the date is in the model card)
    out = model_path(params_path)
    checksum = write_evaluator(out, evaluator_arrays(models, nodes), header)
    return {"path": out, "checksum": checksum, "leaves": header["leaves"]}


def describe(r: dict) -> str:
    return f"{r['path']}: {r['leaves']} leaves, sha256 {r['checksum']}"


if __name__ == "__main__":
    main(run, describe)
