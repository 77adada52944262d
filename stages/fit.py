"""Stage ``fit``: the model of data/tree.h5's samples -> data/fit/ and reports/fit.json.

``model.kind: steps`` (default): :func:`pipeline.model.step_model.fit_step_model` (boosted trees on step features,
chosen by cross-validation, behind a box-tree gate) -> data/fit/step_model.npz (an evaluator file without the
publishing header). ``model.kind: leaves``: the paper's leaf models -> data/fit/leaf_models.h5:
every setting of the params grid (clip x min_samples, and every variant lsq, svr, logit with ``variant: auto``) is
compared on held-out samples; the best (F_beta with [model].selection_beta, then precision, then the earlier in the
grid) is refitted on all samples and recorded (data/leaf_models.h5 ``fit_setting``, the evaluator's header,
reports/fit.json).

    python -m stages.fit [params.yaml]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from pipeline import params as params_mod
from pipeline.fileio import json_safe, locks_output, sha256_file
from pipeline.model.leaf_file import write_leaf_models
from pipeline.model.leaf_models import (
    VARIANTS,
    best_setting,
    compare_settings,
    fit_leaf_models,
    held_out_predictions,
)
from pipeline.model.metrics import confusion, conservative_threshold
from pipeline.progress import gate_progress
from pipeline.sampling.tree_file import read_tree
from stages import main

FIT = Path("data/fit")
MODELS = FIT / "leaf_models.h5"
STEP_MODEL = FIT / "step_model.npz"
REPORT = Path("reports/fit.json")


def _write_report(report: dict) -> dict:
    REPORT.parent.mkdir(parents=True, exist_ok=True)
    REPORT.write_text(json.dumps(json_safe(report), indent=2) + "\n")
    return report


def _fit_steps(cfg, tree_path: Path, tree_sha256: str, identity: dict, nodes, samples) -> dict:
    from pipeline.model.evaluator import write_evaluator
    from pipeline.model.step_model import fit_step_model

    lower, upper = nodes.lower[0], nodes.upper[0]
    with gate_progress("gate", cfg.gate_max_leaves, cfg.gate_exact_volume) as progress:
        model = fit_step_model(samples["x"], samples["f"], lower, upper, hip_offset=cfg.hip_offset,
                               learning_rates=cfg.learning_rate, max_leaf_nodes=cfg.max_leaf_nodes,
                               max_depth=cfg.max_depth,
                               probes=cfg.gate_probes, exact_volume=cfg.gate_exact_volume,
                               max_leaves=cfg.gate_max_leaves, conservative_precision=cfg.conservative_precision,
                               conservative_lower_bound=cfg.conservative_lower_bound, seed=cfg.seed,
                               progress=progress, notice=lambda message: print(f"warning: {message}", file=sys.stderr,
                                                                              flush=True))
    conservative = model.conservative_threshold
    header = {"dim": int(lower.size), "threshold": cfg.threshold,
              "conservative_threshold": conservative if np.isfinite(conservative) else None,
              **model.header(cfg.hip_offset),
              "training": {"tree_file": str(tree_path), "tree_sha256": tree_sha256,
                           "tree_identity": identity}}
    MODELS.unlink(missing_ok=True)
    write_evaluator(STEP_MODEL, model.evaluator_arrays(lower, upper), header)
    return _write_report({
        "kind": "steps", "setting": model.setting, "cross_validation": model.cross_validation,
        "leaves": header["leaves"], "exact_leaves": header["exact_leaves"], "exact_volume": model.tree.exact_volume,
        "samples": int(samples["f"].size), "conservative_threshold": conservative,
        "held_out_conservative": model.held_out_conservative})


@locks_output(lambda *args, **kwargs: FIT)
def run(params_path: str | Path | None = None) -> dict:
    cfg = params_mod.model_params(params_path)
    tree_path = Path(params_mod.refine_params(params_path).out)
    tree_sha256 = sha256_file(tree_path) if tree_path.is_file() else None  # the tree read next; missing: read_tree says
    identity, nodes, samples = read_tree(tree_path)
    if sha256_file(tree_path) != tree_sha256:
        raise ValueError(f"{tree_path} changed while it was read (a refine is writing it?): run `blink fit` again")
    FIT.mkdir(parents=True, exist_ok=True)
    if cfg.kind == "steps":
        return _fit_steps(cfg, tree_path, tree_sha256, identity, nodes, samples)
    X, y = samples["x"], samples["f"]
    variants = VARIANTS if cfg.variant == "auto" else (cfg.variant,)
    grid = [dict(variant=v, clip=c, min_samples=m, ridge=cfg.ridge)
            for c in cfg.clip for m in cfg.min_samples for v in variants]
    table = compare_settings(nodes, X, y, grid, holdout=cfg.holdout, seed=cfg.seed) if len(grid) > 1 else []
    best = best_setting(table, cfg.selection_beta) if table else grid[0]
    chosen = {k: best[k] for k in ("variant", "clip", "min_samples", "ridge")}
    variant = chosen["variant"]
    models = fit_leaf_models(nodes, X, y, seed=cfg.seed, **chosen)
    truth, predicted = held_out_predictions(nodes, X, y, chosen, holdout=cfg.holdout, seed=cfg.seed)
    conservative = conservative_threshold(truth, predicted, cfg.conservative_precision, cfg.conservative_lower_bound)
    STEP_MODEL.unlink(missing_ok=True)
    write_leaf_models(MODELS, models, nodes, chosen, tree_path, identity, conservative, tree_sha256)
    report = {"kind": "leaves", "variant": variant, "setting": chosen, "held_out": table,
              "leaves": int(models.leaves.size),
              "constant_leaves": int(models.constant.sum()), "samples": int(y.size),
              "conservative_threshold": conservative,
              "held_out_conservative": confusion(truth, predicted, conservative).as_dict()}
    return _write_report(report)


def describe(r: dict) -> str:
    s = r["setting"]
    if r["kind"] == "steps":
        cv = next((row for row in r["cross_validation"] if all(row[k] == v for k, v in s.items())), None)
        chosen = (f"cross-validated F1 {cv['f1']:.4f}, best of {len(r['cross_validation'])} settings" if cv else
                  "too few samples of one kind to cross-validate: the first setting")
        depth = "" if s.get("max_depth") is None else f", at most {s['max_depth']} deep"
        return (f"step model: boosted trees (learning rate {s['learning_rate']:g}, {s['max_leaf_nodes']} leaves per "
                f"tree{depth}; {chosen}) from {r['samples']} "
                f"samples behind a gate of {r['leaves']} boxes ({r['exact_leaves']} exact, "
                f"{100 * r['exact_volume']:.1f} % of the step box); conservative threshold "
                f"{r['conservative_threshold']:.4g} (out-of-fold)")
    kept = f"{s['variant']}, clip {s['clip']:g}, min_samples {s['min_samples'] or 'default'}"
    if r["held_out"]:
        best = next(m for m in r["held_out"] if all(m[k] == v for k, v in s.items()))
        kept += (f" (best F_beta of {len(r['held_out'])} settings on held-out samples: precision "
                 f"{best['precision']:.4f}, recall {best['recall']:.4f}, accuracy {best['accuracy']:.4f})")
    return (
        f"leaf models: {r['leaves']} leaves ({r['constant_leaves']} constant) from {r['samples']} samples; "
        f"kept {kept}; conservative threshold {r['conservative_threshold']:.4g} (chosen on held-out samples)"
    )


if __name__ == "__main__":
    main(run, describe)
