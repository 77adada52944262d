"""The published model's recipe (``model.kind: steps``): classifier on step features, its gate, its thresholds.

1. :class:`pipeline.model.classifier.StepClassifier` on every walked sample (label f > 0), its learning rate and
   leaf count chosen by 3-fold stratified cross-validation on those samples (best mean F1; ties: the earlier in the
   grid), every tree at most ``max_depth`` levels deep (the evaluator's cost per exact query is trees x depth);
2. the out-of-fold log-odds of the chosen setting give the conservative operating point
   (:func:`pipeline.model.metrics.conservative_threshold`): held-out samples never seen by the fold's model, from the
   training distribution (uniform + tree samples, most of them near the frontier, harder than uniform steps);
3. :func:`pipeline.model.gate.gate` puts the box tree in front of the classifier fitted on all samples, with the
   samples as anchors; the evaluator answers the gate's constants in certain boxes and the classifier's clipped
   log-odds in the others.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pipeline.model.classifier import StepClassifier
from pipeline.model.ensemble import Ensemble
from pipeline.model.gate import GatedTree, gate
from pipeline.model.metrics import confusion, conservative_threshold

CLIP = 3.0
"""Log-odds are clipped to [-CLIP, CLIP] in the evaluator (p = 0.95): the gate's constants and the exact leaves."""


@dataclass(frozen=True)
class StepModel:
    """A fitted step model: the gate, the classifier's trees, the thresholds and the selection table.

    Attributes:
        tree: the gate (box tree in the evaluator's layout).
        ensemble: the classifier's trees.
        setting: the chosen ``{"learning_rate", "max_leaf_nodes", "max_depth"}``.
        cross_validation: one row per grid setting: its mean F1, precision and recall over the folds.
        conservative_threshold: the second operating point (inf: none qualifies).
        held_out_conservative: confusion counts of the out-of-fold log-odds at that threshold (as a dict).
    """

    tree: GatedTree
    ensemble: Ensemble
    setting: dict
    cross_validation: list[dict]
    conservative_threshold: float
    held_out_conservative: dict

    def evaluator_arrays(self, lower: np.ndarray, upper: np.ndarray) -> dict[str, np.ndarray]:
        return self.tree.arrays() | self.ensemble.arrays() | {"lower": lower, "upper": upper}

    def header(self, hip_offset: float) -> dict:
        return {"ensemble_baseline": self.ensemble.baseline, "hip_offset": hip_offset, "clip": CLIP,
                "kind": "steps", "fit_setting": self.setting, "leaves": int(self.tree.coef.shape[0]),
                "exact_leaves": int(self.tree.exact.sum()), "exact_volume": self.tree.exact_volume}


def _fold_mean(values: list[float]) -> float:
    """The mean over the folds where the rate is defined (NaN: a fold without a predicted or a true positive),
    NaN if it is defined in none (numpy's nanmean would warn)."""
    defined = [v for v in values if v == v]
    return float(np.mean(defined)) if defined else float("nan")


def fit_step_model(x: np.ndarray, f: np.ndarray, lower: np.ndarray, upper: np.ndarray, *, hip_offset: float,
                   learning_rates=(0.1, 0.2, 0.3), max_leaf_nodes=(31, 63), max_depth: int | None = 8,
                   probes: int = 256,
                   exact_volume: float = 0.02, max_leaves: int = 100_000, conservative_precision: float = 0.999,
                   conservative_lower_bound: float = 0.995, seed: int = 0,
                   progress: Callable[[int, float], None] | None = None,
                   notice: Callable[[str], None] | None = None) -> StepModel:
    """Fit the model of the module docstring on walked steps x (n, 4) (m) with their f (n,); ``progress`` is
    the gate's (:func:`pipeline.model.gate.gate`). ``notice`` is told, before the gate is built (its longest part),
    when the classifier cannot be trusted: too few samples of one kind to cross-validate, or a cross-validated F1
    of 0 (no held-out feasible step recognised)."""
    from sklearn.model_selection import StratifiedKFold

    x = np.asarray(x, dtype=np.float64)
    f = np.asarray(f, dtype=np.float64)
    labels = f > 0
    minority = int(min(labels.sum(), (~labels).sum()))
    if minority == 0:
        raise ValueError("the samples hold only feasible or only infeasible steps: sample more (or a larger box)")
    table: list[dict] = []
    if minority < 2:  # too few of one kind to cross-validate: the first setting, no held-out threshold
        setting = {"learning_rate": learning_rates[0], "max_leaf_nodes": max_leaf_nodes[0], "max_depth": max_depth}
        conservative, held_out = float("inf"), {}
    else:
        folds = list(StratifiedKFold(min(3, minority), shuffle=True, random_state=seed).split(x, labels))
        best, best_oof = None, None
        for lr in learning_rates:
            for leaf_nodes in max_leaf_nodes:
                oof = np.empty(f.size)
                for train, held in folds:
                    clf = StepClassifier(hip_offset, learning_rate=lr, max_leaf_nodes=leaf_nodes, max_depth=max_depth,
                                         seed=seed)
                    oof[held] = clf.fit(x[train], f[train]).decision_function(x[held])
                per_fold = [confusion(f[held], oof[held]) for _, held in folds]
                row = {"learning_rate": lr, "max_leaf_nodes": leaf_nodes, "max_depth": max_depth,
                       "f1": _fold_mean([c.f1 for c in per_fold]),
                       "precision": _fold_mean([c.precision.value for c in per_fold]),
                       "recall": _fold_mean([c.recall.value for c in per_fold])}
                table.append(row)
                if best is None or row["f1"] > best["f1"]:
                    best, best_oof = row, oof
        setting = {k: best[k] for k in ("learning_rate", "max_leaf_nodes", "max_depth")}
        clipped = np.clip(best_oof, -CLIP, CLIP)
        conservative = conservative_threshold(f, clipped, conservative_precision, conservative_lower_bound)
        held_out = confusion(f, clipped, conservative).as_dict()
    if notice is not None:
        feasible = int(labels.sum())
        if minority < 2:
            notice(f"only {minority} sample(s) of one kind ({feasible} feasible of {f.size}): too few to "
                   "cross-validate, so nothing measures this model; sample more (blink refine --budget N)")
        elif not best["f1"] > 0:
            notice(f"the classifier recognised no held-out feasible step (cross-validated F1 {best['f1']:.2f}; "
                   f"{feasible} feasible of {f.size} samples): nothing shows that the model accepts feasible "
                   "steps; sample more (blink refine --budget N)")
    clf = StepClassifier(hip_offset, seed=seed, **setting).fit(x, f)
    tree = gate(clf.decision_function, lower, upper, probes=probes, clip=CLIP, exact_volume=exact_volume,
                max_leaves=max_leaves, seed=seed, anchors=x, progress=progress)
    return StepModel(tree, clf.ensemble(), setting, table, conservative, held_out)
