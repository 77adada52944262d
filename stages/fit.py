"""Stage ``fit``: local models in the leaves of data/tree.h5 -> data/leaf_models.h5 and reports/fit.json.

With ``variant: auto`` both variants (lsq, svr) are compared on held-out samples and the better (accuracy, then
precision, then the cheaper lsq) is refitted on all samples.

    python -m stages.fit [params.yaml]
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pipeline import params as params_mod
from pipeline.leaf_models import compare_variants, fit_leaf_models
from pipeline.refinement import read_tree
from pipeline.storage import atomic_h5, json_safe
from stages import main

MODELS = Path("data/leaf_models.h5")
REPORT = Path("reports/fit.json")


def choose_variant(comparison: dict[str, dict]) -> str:
    """Best held-out accuracy, then precision; ties go to lsq (listed first, the cheaper fit)."""
    def key(v: str) -> tuple[float, float]:
        m = comparison[v]
        return tuple(round(m[k], 6) if np.isfinite(m[k]) else -1.0 for k in ("accuracy", "precision"))

    return max(comparison, key=key)


def run(params_path: str | Path = params_mod.DEFAULT_PARAMS_PATH) -> dict:
    cfg = params_mod.model_params(params_path)
    tree_path = Path(params_mod.refine_params(params_path).out)
    identity, nodes, samples = read_tree(tree_path)
    X, y = samples["x"], samples["f"]
    kwargs = dict(min_samples=cfg.min_samples, clip=cfg.clip, ridge=cfg.ridge)
    comparison = compare_variants(nodes, X, y, holdout=cfg.holdout, seed=cfg.seed, **kwargs)
    variant = choose_variant(comparison) if cfg.variant == "auto" else cfg.variant
    models = fit_leaf_models(nodes, X, y, variant=variant, seed=cfg.seed, **kwargs)
    with atomic_h5(MODELS) as f:
        f.attrs["schema"] = "blink.leaf_models"
        f.attrs["schema_version"] = 1
        f.attrs["variant"] = variant
        f.attrs["tree"] = str(tree_path)
        f.attrs["tree_identity"] = json.dumps(identity, sort_keys=True)
        g = f.create_group("nodes")
        for k, v in nodes.items():
            g[k] = v
        for k in ("leaves", "center", "inv_half_width", "coef", "constant"):
            f[k] = getattr(models, k)
    report = {"variant": variant, "held_out": comparison, "leaves": int(models.leaves.size),
              "constant_leaves": int(models.constant.sum()), "samples": int(y.size)}
    REPORT.parent.mkdir(parents=True, exist_ok=True)
    REPORT.write_text(json.dumps(json_safe(report), indent=2) + "\n")
    return report


def describe(r: dict) -> str:
    held = ", ".join(f"{v}: accuracy {m['accuracy']:.4f} precision {m['precision']:.4f}" for v, m in r["held_out"].items())
    return (f"leaf models: {r['leaves']} leaves ({r['constant_leaves']} constant) from {r['samples']} samples; "
            f"held out {held}; kept {r['variant']}")


if __name__ == "__main__":
    main(run, describe)
