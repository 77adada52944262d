"""Models against each other at equal budgets, on one fresh test set, with Wilson intervals.

For every training file (a samples file of `blink sample` or a tree file of `blink refine`, optionally cut to its
first N samples) and every model, fits on the training samples and reports precision, NPV and recall on the test
set with 95 % Wilson intervals, the one-sided Clopper-Pearson lower bound of precision, F1 and the gross false
accepts (true f < -0.1). Models, each tuned on its training samples only:

* ``leaves``: the box tree (k_max 8) with leaf models, the setting chosen on held-out samples as ``blink fit`` does
  (variant lsq / svr / logit x clip x min_samples, best F_0.5);
* ``hgb``: scikit-learn HistGradientBoostingClassifier, learning rate and leaf count by 3-fold CV (F1);
* ``svc``: RBF SVC on standardised inputs, C and gamma by 3-fold CV (F1) on at most 6 000 of the samples, then
  refitted on all.

    python benchmarks/bench_models.py TEST.h5 NAME=TRAIN.h5[:N] [NAME=TRAIN.h5[:N] ...] [--models leaves,hgb,svc]
        [--json OUT.json]

The test file must come from a seed and distribution never used for training or selection (e.g. `blink sample
--seed 777001 --budget 20000 --out test.h5`).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from pipeline.model.leaf_models import best_setting, compare_settings, fit_leaf_models, predict
from pipeline.model.metrics import confusion
from pipeline.sampling.samples_file import read_samples
from pipeline.sampling.tree import BoxTree
from pipeline.sampling.tree_file import read_tree
from pipeline.storage import open_h5


def load(spec: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(X, f, lower, upper) of a samples or tree file, cut to its first N samples with ``PATH:N``."""
    path, _, count = spec.partition(":")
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


def leaves(X, y, lower, upper, test_x):
    tree = BoxTree(lower, upper, k_max=8)
    tree.insert(X, y)
    nodes = tree.node_arrays()
    grid = [dict(variant=v, clip=c, min_samples=m) for c in (1.0, 0.25, 0.1, 0.05) for m in (None, 60)
            for v in ("lsq", "svr", "logit")]
    best = best_setting(compare_settings(nodes, X, y, grid), 0.5)
    setting = {k: best[k] for k in ("variant", "clip", "min_samples")}
    return predict(fit_leaf_models(nodes, X, y, **setting), nodes, test_x), setting


def hgb(X, y, lower, upper, test_x):
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.model_selection import GridSearchCV

    search = GridSearchCV(HistGradientBoostingClassifier(random_state=0, max_iter=300),
                          {"learning_rate": [0.05, 0.1, 0.2], "max_leaf_nodes": [31, 63]}, cv=3, scoring="f1")
    search.fit(X, y > 0)
    return search.best_estimator_.decision_function(test_x), search.best_params_


def svc(X, y, lower, upper, test_x):
    from sklearn.model_selection import GridSearchCV
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    scaler = StandardScaler().fit(X)
    Z = scaler.transform(X)
    sub = np.random.default_rng(0).permutation(len(y))[:6000]
    search = GridSearchCV(SVC(), {"C": [1, 10, 100, 1000], "gamma": [0.5, 1, 2, 4]}, cv=3, scoring="f1")
    search.fit(Z[sub], y[sub] > 0)
    model = SVC(**search.best_params_).fit(Z, y > 0)
    return model.decision_function(scaler.transform(test_x)), search.best_params_


MODELS = {"leaves": leaves, "hgb": hgb, "svc": svc}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("test")
    ap.add_argument("train", nargs="+", help="NAME=PATH[:N]")
    ap.add_argument("--models", default="leaves,hgb,svc")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    _, test = read_samples(args.test)
    test_x, test_f = test["x"], test["f"]
    print(f"test set {args.test}: {test_f.size} steps, {np.mean(test_f > 0):.1%} feasible")
    rows = []
    for spec in args.train:
        name, _, path = spec.partition("=")
        X, y, lower, upper = load(path)
        for model in args.models.split(","):
            t0 = time.perf_counter()
            predicted, setting = MODELS[model](X, y, lower, upper, test_x)
            c = confusion(test_f, predicted)
            print(f"{name:10s} n={y.size:6d} {model:7s} {c.summary()}, F1 {c.f1:.4f} [{setting}] "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
            rows.append({"train": name, "samples": int(y.size), "model": model, "setting": str(setting),
                         **c.as_dict()})
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1, default=float)


if __name__ == "__main__":
    main()
