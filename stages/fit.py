"""Stage ``fit``: local models in the leaves of data/tree.h5 -> data/leaf_models.h5 and reports/fit.json.

Every setting of the params grid (clip x min_samples, and every variant lsq, svr, logit with ``variant: auto``) is
compared on held-out samples; the best (F_beta with [model].selection_beta, then precision, then the earlier in the
grid) is refitted on all samples and recorded (data/leaf_models.h5 ``fit_setting``, the evaluator's header,
reports/fit.json).

    python -m stages.fit [params.yaml]
"""

from __future__ import annotations

import json
from pathlib import Path

from pipeline import params as params_mod
from pipeline.fileio import json_safe
from pipeline.model.leaf_file import write_leaf_models
from pipeline.model.leaf_models import (
    VARIANTS,
    best_setting,
    compare_settings,
    fit_leaf_models,
    held_out_predictions,
)
from pipeline.model.metrics import confusion, conservative_threshold
from pipeline.sampling.tree_file import read_tree
from stages import main

MODELS = Path("data/leaf_models.h5")
REPORT = Path("reports/fit.json")


def run(params_path: str | Path | None = None) -> dict:
    cfg = params_mod.model_params(params_path)
    tree_path = Path(params_mod.refine_params(params_path).out)
    identity, nodes, samples = read_tree(tree_path)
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
    write_leaf_models(MODELS, models, nodes, chosen, tree_path, identity, conservative)
    report = {"variant": variant, "setting": chosen, "held_out": table, "leaves": int(models.leaves.size),
              "constant_leaves": int(models.constant.sum()), "samples": int(y.size),
              "conservative_threshold": conservative,
              "held_out_conservative": confusion(truth, predicted, conservative).as_dict()}
    REPORT.parent.mkdir(parents=True, exist_ok=True)
    REPORT.write_text(json.dumps(json_safe(report), indent=2) + "\n")
    return report


def describe(r: dict) -> str:
    s = r["setting"]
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
