"""Models against each other at equal budgets, on one fresh test set, with Wilson intervals.

For every training file (a samples file of `blink sample` or a tree file of `blink refine`, optionally cut to its
first N samples) and every model, fits on the training samples and reports precision, NPV and recall on the test
set with 95 % Wilson intervals, the one-sided Clopper-Pearson lower bound of precision, F1 and the gross false
accepts (true f < -0.1), the precision at 96 % recall and every model's precision at the recall the ``steps`` model
reaches at its threshold (thresholds set on the test set itself: measures of how well the models rank steps, for
comparison only; a step model's f_hat is clipped log-odds, tied at +-3 in its certain boxes, so its precision at a
recall above its own is that of a threshold inside a plateau and means little). Models, each tuned on its training
samples only:

* ``leaves``: the box tree (k_max 8) with leaf models, the setting chosen on held-out samples as ``blink fit`` does
  (variant lsq / svr / logit x clip x min_samples, best F_0.5);
* ``hgb``: scikit-learn HistGradientBoostingClassifier, learning rate and leaf count by 3-fold CV (F1);
* ``svc``: RBF SVC on standardised inputs, C and gamma by 3-fold CV (F1) on at most 6 000 of the samples, then
  refitted on all (skipped above ``--svc-max`` samples: its fit grows with the square of n);
* ``steps``: the published model's recipe: :class:`pipeline.model.classifier.StepClassifier` (boosted trees on step
  features; learning rate and leaf count by 3-fold CV, F1) behind its gate (:func:`pipeline.model.gate.gate`),
  written as an evaluator file and queried through :class:`pipeline.model.evaluator.Evaluator`; the line also gives
  the evaluator's leaves, the share of exact leaves, its disagreement with the classifier on the test steps and its
  query speed (one core: a batch of 10^6 uniform steps, and the median of 20 000 single queries).

    python benchmarks/bench_models.py --test NAME=TEST.h5 [--test NAME=TEST.h5 ...] NAME=TRAIN.h5[:N] ...
        [--models leaves,hgb,svc,steps] [--json OUT.json] [--params PRESET]

The test files must come from a seed and distribution never used for training or selection (e.g. `blink sample
--seed 777001 --budget 20000 --out test.h5`).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.model.ensemble import decision_function
from pipeline.model.evaluator import Evaluator, write_evaluator
from pipeline.model.features import step_features
from pipeline.model.leaf_models import best_setting, compare_settings, fit_leaf_models, predict
from pipeline.model.metrics import confusion
from pipeline.model.step_model import fit_step_model
from pipeline.sampling.samples_file import read_samples
from pipeline.sampling.tree import BoxTree
from pipeline.sampling.tree_file import read_tree
from pipeline.storage import open_h5


def load(spec: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(X, f, lower, upper) of a samples or tree file (or the ``.npz`` of ``benchmarks/active_learning.py``), cut
    to its first N samples with ``PATH:N``."""
    path, _, count = spec.partition(":")
    if path.endswith(".npz"):
        with np.load(path, allow_pickle=False) as npz:
            n = int(count) if count else npz["f"].size
            return npz["x"][:n], npz["f"][:n], npz["lower"], npz["upper"]
    with open_h5(path) as f:
        is_tree = "nodes" in f
    if is_tree:
        _, nodes, samples = read_tree(path)
        lower, upper = nodes.lower[0], nodes.upper[0]
    else:
        identity, samples = read_samples(path)
        lower, upper = np.array(identity["lower"]), np.array(identity["upper"])
    n = int(count) if count else samples["f"].size
    return samples["x"][:n], samples["f"][:n], lower, upper


def leaves(X, y, lower, upper):
    tree = BoxTree(lower, upper, k_max=8)
    tree.insert(X, y)
    nodes = tree.node_arrays()
    grid = [dict(variant=v, clip=c, min_samples=m) for c in (1.0, 0.25, 0.1, 0.05) for m in (None, 60)
            for v in ("lsq", "svr", "logit")]
    best = best_setting(compare_settings(nodes, X, y, grid), 0.5)
    setting = {k: best[k] for k in ("variant", "clip", "min_samples")}
    models = fit_leaf_models(nodes, X, y, **setting)
    return (lambda x: predict(models, nodes, x)), setting


def hgb(X, y, lower, upper):
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.model_selection import GridSearchCV

    search = GridSearchCV(HistGradientBoostingClassifier(random_state=0, max_iter=300),
                          {"learning_rate": [0.05, 0.1, 0.2], "max_leaf_nodes": [31, 63]}, cv=3, scoring="f1")
    search.fit(X, y > 0)
    return search.best_estimator_.decision_function, search.best_params_


def svc(X, y, lower, upper):
    from sklearn.model_selection import GridSearchCV
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    scaler = StandardScaler().fit(X)
    Z = scaler.transform(X)
    sub = np.random.default_rng(0).permutation(len(y))[:6000]
    search = GridSearchCV(SVC(), {"C": [1, 10, 100, 1000], "gamma": [0.5, 1, 2, 4]}, cv=3, scoring="f1")
    search.fit(Z[sub], y[sub] > 0)
    model = SVC(**search.best_params_).fit(Z, y > 0)
    return (lambda x: model.decision_function(scaler.transform(x))), search.best_params_


RECIPE = {"hip_offset": 0.085}
"""The step model's recipe: Talos's hip offset (m; tests/model/test_features.py checks it against the robot model)
and fit_step_model's defaults, or a preset's model section with ``--params``."""


def recipe_of(params_path: str) -> dict:
    """fit_step_model's arguments from a params file's model section (a robot's hip offset, its grid and gate)."""
    from pipeline.params import model_params

    cfg = model_params(params_path)
    return {"hip_offset": cfg.hip_offset, "learning_rates": cfg.learning_rate, "max_leaf_nodes": cfg.max_leaf_nodes,
            "max_depth": cfg.max_depth, "probes": cfg.gate_probes, "exact_volume": cfg.gate_exact_volume,
            "max_leaves": cfg.gate_max_leaves, "seed": cfg.seed}


def classifier_of(model):
    """The step model's classifier alone (its compiled trees), to count where the gate differs from it."""
    return lambda x: decision_function(model.ensemble, step_features(x, RECIPE["hip_offset"]))


def steps(X, y, lower, upper):
    model = fit_step_model(X, y, lower, upper, **RECIPE)
    path = Path(tempfile.mkdtemp()) / "steps.npz"
    write_evaluator(path, model.evaluator_arrays(lower, upper),
                    {"dim": int(lower.size), "threshold": 0.0, **model.header(RECIPE["hip_offset"])})
    ev = Evaluator.load(path)
    uniform = lower + (upper - lower) * np.random.default_rng(12345).random((1_000_000, lower.size))
    ev.predict(uniform[:10])
    t1 = time.perf_counter()
    ev.predict(uniform)
    batch = uniform.shape[0] / (time.perf_counter() - t1)
    single = []
    for i in range(20000):
        t2 = time.perf_counter()
        ev.predict(uniform[i])
        single.append(time.perf_counter() - t2)
    setting = {**model.setting, "leaves": int(model.tree.coef.shape[0]),
               "exact_volume": round(model.tree.exact_volume, 4),
               "batch_per_s": round(batch), "single_us": round(1e6 * float(np.median(single)), 2),
               "classifier": classifier_of(model)}
    return ev.predict, setting


MODELS = {"leaves": leaves, "hgb": hgb, "svc": svc, "steps": steps}


def precision_at_recall(f, score, recall: float = 0.96) -> float:
    """Precision when the threshold is set so that the share ``recall`` of the feasible test steps is accepted."""
    positive = np.asarray(f) > 0
    order = np.argsort(-np.asarray(score), kind="stable")
    hits = np.cumsum(positive[order])
    k = int(np.searchsorted(hits, recall * positive.sum()))
    return float(hits[k] / (k + 1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--test", action="append", required=True, help="NAME=PATH, repeatable")
    ap.add_argument("train", nargs="+", help="NAME=PATH[:N]")
    ap.add_argument("--models", default="leaves,hgb,svc,steps")
    ap.add_argument("--svc-max", type=int, default=20000, help="skip svc above this many samples")
    ap.add_argument("--leaves-max", type=int, default=20000, help="skip leaves above this many samples")
    ap.add_argument("--json", default=None)
    ap.add_argument("--params", default=None,
                    help="a params file or preset whose model section gives the steps model's recipe (e.g. "
                         "presets/g1.yaml: G1's hip offset); default Talos's")
    args = ap.parse_args()
    if args.params is not None:
        RECIPE.clear()
        RECIPE.update(recipe_of(args.params))
    tests = {}
    for spec in args.test:
        name, _, path = spec.partition("=")
        _, t = read_samples(path)
        tests[name] = (t["x"], t["f"])
        print(f"test set {name} ({path}): {t['f'].size} steps, {np.mean(t['f'] > 0):.1%} feasible")
    rows = []
    limits = {"svc": args.svc_max, "leaves": args.leaves_max}
    for spec in args.train:
        name, _, path = spec.partition("=")
        X, y, lower, upper = load(path)
        scores: dict[tuple[str, str], np.ndarray] = {}
        for model in args.models.split(","):
            if y.size > limits.get(model, np.inf):
                print(f"{name:10s} n={y.size:6d} {model:7s} skipped (more than {limits[model]} samples)")
                continue
            t0 = time.perf_counter()
            scorer, setting = MODELS[model](X, y, lower, upper)
            seconds = time.perf_counter() - t0
            classifier = setting.pop("classifier", None) if isinstance(setting, dict) else None
            for test_name, (test_x, test_f) in tests.items():
                score = scorer(test_x)
                scores[(model, test_name)] = score
                c = confusion(test_f, score)
                p96 = precision_at_recall(test_f, score)
                extra = ""
                if classifier is not None:
                    differ = np.count_nonzero((score > 0) != (classifier(test_x) > 0))
                    extra = f", disagrees with its classifier on {differ}"
                print(f"{name:10s} n={y.size:6d} {model:7s} on {test_name:8s} {c.summary()}, F1 {c.f1:.4f}, "
                      f"precision at 96 % recall {100 * p96:.2f} %{extra} [{setting}] ({seconds:.0f} s)", flush=True)
                rows.append({"train": name, "samples": int(y.size), "model": model, "test": test_name,
                             "setting": str(setting), "precision_at_recall_96": p96, **c.as_dict()})
        for test_name, (_, test_f) in tests.items():  # every model at the recall the steps model reaches
            if ("steps", test_name) not in scores:
                continue
            recall = confusion(test_f, scores[("steps", test_name)]).recall.value
            line = ", ".join(f"{model} {100 * precision_at_recall(test_f, score, recall):.2f} %"
                             for (model, t), score in scores.items() if t == test_name)
            print(f"{name:10s} n={y.size:6d} on {test_name}: precision at the steps model's recall "
                  f"{100 * recall:.2f} %: {line}")
            for row in rows:
                if row["train"] == name and row["samples"] == y.size and row["test"] == test_name:
                    row["precision_at_steps_recall"] = precision_at_recall(test_f, scores[(row["model"], test_name)],
                                                                           recall)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1, default=float)


if __name__ == "__main__":
    main()
