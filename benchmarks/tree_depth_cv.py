"""The step classifier's depth bound against its accuracy: 3-fold cross-validated F1 on walked samples for trees of
bounded and unbounded depth, and the steps the evaluator's exact query takes (the sum of the trees' depths).

    python benchmarks/tree_depth_cv.py SAMPLES [--samples N]

SAMPLES: a tree file (``data/tree.h5``) or an ``.npz`` with ``x`` and ``f`` (e.g. ``benchmarks/active_learning.py
--out``). The folds are those of :func:`pipeline.model.step_model.fit_step_model` (stratified, shuffled, seed 0);
no test set is read: this is the selection evidence of docs/results.md, session 10.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pipeline.model.classifier import StepClassifier
from pipeline.model.ensemble import self_looping
from pipeline.model.metrics import confusion
from pipeline.params import ModelParams

SETTINGS = ((None, 100, 0.2), (7, 100, 0.2), (8, 100, 0.2), (8, 100, 0.3), (10, 100, 0.2), (10, 100, 0.3),
            (8, 150, 0.2), (8, 150, 0.3))
"""(max_depth, trees, learning rate): the 0.4.0 recipe first."""


def load(path: str, n: int | None) -> tuple[np.ndarray, np.ndarray]:
    if path.endswith(".npz"):
        with np.load(path) as data:
            x, f = data["x"], data["f"]
    else:
        from pipeline.sampling.tree_file import read_tree

        _, _, samples = read_tree(path)
        x, f = samples["x"], samples["f"]
    return (x[:n], f[:n]) if n else (x, f)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("samples")
    parser.add_argument("--samples", dest="n", type=int, default=None, help="the first N samples only")
    args = parser.parse_args()
    from sklearn.model_selection import StratifiedKFold

    x, f = load(args.samples, args.n)
    hip = ModelParams().hip_offset
    folds = list(StratifiedKFold(3, shuffle=True, random_state=0).split(x, f > 0))
    print(f"{args.samples}: {f.size} samples, {100 * np.mean(f > 0):.1f} % feasible, {x.shape[1]}-D")
    for depth, trees, rate in SETTINGS:
        t0 = time.perf_counter()
        per_fold, steps = [], []
        for train, held in folds:
            clf = StepClassifier(hip, learning_rate=rate, max_iter=trees, max_leaf_nodes=63, max_depth=depth)
            clf.fit(x[train], f[train])
            per_fold.append(confusion(f[held], clf.decision_function(x[held])))
            steps.append(int(self_looping(clf.ensemble())[1].sum()))
        print(f"  {trees} trees, depth {'none' if depth is None else depth:>4}, learning rate {rate}: CV F1 "
              f"{np.mean([c.f1 for c in per_fold]):.4f}, precision {np.mean([c.precision.value for c in per_fold]):.4f}"
              f", recall {np.mean([c.recall.value for c in per_fold]):.4f}; {np.mean(steps):.0f} steps per exact query "
              f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
