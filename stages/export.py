"""Stage ``export``: data/fit/ -> models/<name>.npz, the compact evaluator (numpy + numba to load).

    python -m stages.export [params.yaml]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline import __version__
from pipeline import params as params_mod
from pipeline.fileio import locks_output, output_lock, sha256_file
from pipeline.model.evaluator import Evaluator, write_evaluator
from pipeline.model.leaf_file import read_leaf_models
from pipeline.model.leaf_models import evaluator_arrays
from pipeline.model.registry import step_description
from stages import main
from stages.fit import MODELS, STEP_MODEL


def model_path(params_path: str | Path | None = None) -> Path:
    return Path("models") / f"{params_mod.model_params(params_path).name}.npz"


FORMATS = ("npz", "c")


def run(params_path: str | Path | None = None, *, format: str = "npz", model: str | Path | None = None,
        out: str | Path | None = None, robot: str | None = None) -> dict:
    """``format`` npz: export models/<name>.npz from the fit, its header naming the robot (params [robot] or
    ``robot``). ``format`` c: also write the C99 header of an evaluator
    (``model``, default: the one just exported) to ``out`` (default: models/<stem of the model>.h)."""
    if format not in FORMATS:
        raise ValueError(f"unknown format {format!r}; choose npz or c")
    if format == "npz":
        if model is not None or out is not None:
            raise ValueError("--model and --out go with --format c (the npz goes to models/<name>.npz)")
        return _export_npz(params_path, robot)
    from pipeline.model.c_export import write_c_header

    stem = Path(model).stem if model is not None else model_path(params_path).stem
    target = Path(out) if out is not None else Path("models") / f"{stem}.h"
    if target.suffix != ".h" or not target.stem.isidentifier():
        raise ValueError(f"{target}: a C header's name is a C identifier followed by .h")
    result = {} if model is not None else _export_npz(params_path, robot)
    source = Path(model) if model is not None else result["path"]
    evaluator = Evaluator.load(source)
    with output_lock(target):
        write_c_header(evaluator, target)
    return {**result, "header": target, "source": source, "checksum": evaluator.checksum}


@locks_output(lambda params_path=None, robot=None: model_path(params_path))
def _export_npz(params_path: str | Path | None = None, robot: str | None = None) -> dict:
    from pipeline.robot.description import shipped_names
    from pipeline.robot.model import load_robot
    from pipeline.sampling.tree_file import read_sample_identity

    cfg = params_mod.model_params(params_path)
    all_params = params_mod.load_yaml(params_path)
    robot = load_robot(params_mod.robot_params(params_path, name=robot).name)
    tree = Path(params_mod.refine_params(params_path).out)
    if tree.exists():  # the robot the training steps were walked by, not only the one the params name
        walked = load_robot(read_sample_identity(tree).get("robot", "talos")).name
        if walked != robot.name:
            raise ValueError(f"{tree} holds steps walked by {walked}, not {robot.name}: export would mislabel them")
    other = [n for n in shipped_names() if n != robot.name and cfg.name.startswith(f"{n}_")]
    if other:
        raise ValueError(f"[model].name {cfg.name} names {other[0]}'s model, this one is {robot.name}'s: set "
                         f"[model].name (e.g. {robot.name}_step)")
    published = {
        "name": cfg.name,
        "robot": robot.name,
        "robot_model": robot.card(),
        "params": {k: all_params.get(k) for k in ("robot", "gait", "oracle", "sample", "refine", "model")},
        "blink_version": __version__,
    }  # no creation time: the same inputs give a byte-identical evaluator (the date is in the model card)
    out = model_path(params_path)
    if cfg.kind == "steps":
        if not STEP_MODEL.exists():
            raise ValueError(f"{STEP_MODEL} does not exist: run `blink fit` first (with model.kind steps)")
        fitted = Evaluator.load(STEP_MODEL)
        header = {**fitted.header, **published, **step_description(int(fitted.lower.size)),
                  "threshold": cfg.threshold}
        header.pop("schema", None)
        header.pop("schema_version", None)
        checksum = write_evaluator(out, fitted.arrays(), header)
        return {"path": out, "checksum": checksum, "leaves": header["leaves"]}
    if not MODELS.exists():
        raise ValueError(f"{MODELS} does not exist: run `blink fit` first (with model.kind leaves)")
    leaf = read_leaf_models(MODELS)
    models = leaf.models
    header = {
        "dim": int(models.center.shape[1]),
        "threshold": cfg.threshold,
        "conservative_threshold": leaf.conservative_threshold if np.isfinite(leaf.conservative_threshold) else None,
        **published,
        **step_description(int(models.center.shape[1])),
        "kind": "leaves",
        "variant": models.variant,
        "fit_setting": leaf.fit_setting,
        "leaves": int(models.leaves.size),
        "training": {"tree_file": str(leaf.tree_path), "tree_sha256": _fitted_tree_sha256(leaf),
                     "tree_identity": leaf.tree_identity},
    }
    checksum = write_evaluator(out, evaluator_arrays(models, leaf.nodes), header)
    return {"path": out, "checksum": checksum, "leaves": header["leaves"]}


def _fitted_tree_sha256(leaf) -> str:
    """The hash of the tree the leaf models were fitted in, as `fit` recorded it (older files: the file now)."""
    if leaf.tree_sha256 is not None:
        return leaf.tree_sha256
    if not leaf.tree_path.is_file():
        raise ValueError(f"{leaf.tree_path}, the tree these leaf models were fitted in, is gone: run `blink fit` again")
    return sha256_file(leaf.tree_path)


def describe(r: dict) -> str:
    lines = [f"{r['path']}: {r['leaves']} leaves, sha256 {r['checksum']}"] if "path" in r else []
    if "header" in r:
        lines.append(f"{r['header']}: C99 header of {r['source']} ({r['header'].stat().st_size / 1e6:.1f} MB; "
                     f"{r['header'].stem}_f(x), {r['header'].stem}_feasible(x))")
    return "\n".join(lines)


if __name__ == "__main__":
    main(run, describe)
