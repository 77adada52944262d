"""Honest evaluation of an evaluator: fresh uniform test steps with their true f, a baseline at the same budget,
latency, and precision/recall against the number of training samples.

The baseline is an RBF support-vector classifier (scikit-learn SVC, standardised inputs) trained on the same
number of uniformly drawn samples as the tree model used.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from pipeline.model.evaluator import Evaluator
from pipeline.model.leaf_models import fit_leaf_models, predict, sign_metrics
from pipeline.sampling.tree import BoxTree

NEAR_FRONTIER = 0.25
"""Test steps with |true f| below this are "near the frontier" (f is normalised: 0.25 is e.g. 1.25 cm of ZMP
margin or 2.5 deg of joint margin)."""


def svc_baseline(X: np.ndarray, y: np.ndarray, C: float = 10.0) -> Callable[[np.ndarray], np.ndarray]:
    """Fit the RBF SVC baseline on the sign of y; returns a function giving its decision value (> 0 feasible)."""
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    labels = y > 0
    if labels.all() or not labels.any():
        constant = 1.0 if labels.all() else -1.0
        return lambda Q: np.full(len(Q), constant)
    model = make_pipeline(StandardScaler(), SVC(C=C, kernel="rbf", gamma="scale"))
    model.fit(X, labels)
    return model.decision_function


def classification_report(true_f: np.ndarray, predicted: np.ndarray, threshold: float = 0.0) -> dict:
    """:func:`sign_metrics` on all test steps and on those near the frontier."""
    out = sign_metrics(true_f, predicted, threshold)
    near = np.abs(true_f) < NEAR_FRONTIER
    out["near_frontier"] = sign_metrics(true_f[near], predicted[near], threshold)
    return out


def latency(evaluator: Evaluator, queries: np.ndarray, repeats: int = 20000, batch: int = 200_000) -> dict:
    """Median single-query time (us) over ``repeats`` calls and the throughput (steps/s) of one batch of ``batch``
    steps on numba's threads (every core unless limited)."""
    one = queries[0].copy()
    evaluator.predict(one)
    times = []
    for i in range(repeats):
        q = queries[i % len(queries)]
        t0 = time.perf_counter()
        evaluator.predict(q)
        times.append(time.perf_counter() - t0)
    big = queries[np.arange(batch) % len(queries)]
    evaluator.predict(big)  # a batch this large takes the parallel kernels: load them before the clock
    t0 = time.perf_counter()
    evaluator.predict(big)
    elapsed = time.perf_counter() - t0
    return {"single_query_us": 1e6 * statistics.median(times), "batch_steps_per_s": batch / elapsed}


def leaf_model_fitter(lower: np.ndarray, upper: np.ndarray, k_max: int, **fit_kwargs):
    """``fit(X, y) -> predict`` of the tree's leaf models: the tree of a prefix is the tree of those samples (a node
    splits iff it holds more than k_max samples, so the structure depends only on the set, not on the order)."""
    def fit(X: np.ndarray, y: np.ndarray):
        tree = BoxTree(lower, upper, k_max=k_max)
        tree.insert(X, y)
        nodes = tree.node_arrays()
        models = fit_leaf_models(nodes, X, y, **fit_kwargs)
        return lambda x: predict(models, nodes, x)
    return fit


def classifier_fitter(hip_offset: float, **setting):
    """``fit(X, y) -> predict`` of :class:`pipeline.model.classifier.StepClassifier` with ``setting``, clipped as the
    evaluator clips; a prefix with one kind of step only predicts that kind everywhere."""
    from pipeline.model.classifier import StepClassifier
    from pipeline.model.step_model import CLIP

    def fit(X: np.ndarray, y: np.ndarray):
        if np.all(y > 0) or np.all(y <= 0):
            value = CLIP if np.all(y > 0) else -CLIP
            return lambda x: np.full(len(x), value)
        clf = StepClassifier(hip_offset, **setting).fit(X, y)
        return lambda x: np.clip(clf.decision_function(x), -CLIP, CLIP)
    return fit


def learning_curve(X: np.ndarray, y: np.ndarray, fit, X_uniform: np.ndarray, y_uniform: np.ndarray,
                   test_x: np.ndarray, test_f: np.ndarray, sizes: list[int], threshold: float = 0.0) -> list[dict]:
    """Precision and recall of the model refitted on the first n samples (in the order the sampler drew them) by
    ``fit(X, y) -> predict`` and of the SVC baseline on the first n uniform samples (at most all of them:
    ``svc_samples``), for every n in ``sizes``."""
    rows = []
    for n in sizes:
        ours = sign_metrics(test_f, fit(X[:n], y[:n])(test_x), threshold)
        base = sign_metrics(test_f, svc_baseline(X_uniform[:n], y_uniform[:n])(test_x))
        rows.append({"samples": int(n), "tree": ours, "svc_uniform": base,
                     "svc_samples": int(min(n, len(y_uniform)))})
    return rows


def headline(metrics: dict) -> dict:
    """The flat numbers a reader compares across runs (``dvc metrics show``) from the evaluate stage's metrics:
    precision (with its Wilson 95 % lower bound), NPV, recall and accuracy of both operating points, the SVC
    baseline's, the evaluator's latency and the sample counts. NaN where undefined."""
    points = metrics["operating_points"]
    out = {}
    for name, point in (("model", points["default"]), ("conservative", points["conservative"])):
        for key in ("precision", "npv", "recall", "accuracy"):
            out[f"{name}_{key}"] = point[key]["value"]
        out[f"{name}_precision_low"] = point["precision"]["low"]
        out[f"{name}_gross_false_accepts"] = point["gross_false_accepts"]
    for key in ("precision", "npv", "recall"):
        out[f"svc_{key}"] = metrics["baseline_svc_uniform"][key]
    out["latency_us"] = metrics["latency"]["single_query_us"]
    out["batch_steps_per_s"] = metrics["latency"]["batch_steps_per_s"]
    for key in ("training_samples", "test_samples"):
        out[key] = metrics[key]
    out["baseline_samples"] = metrics.get("baseline_samples", metrics["training_samples"])
    return out


def curve_rows(curve: list[dict]) -> list[dict]:
    """One flat row per budget of a :func:`learning_curve` (``dvc plots``: x = samples)."""
    return [{"samples": row["samples"],
             **{f"model_{k}": row["tree"][k] for k in ("precision", "npv", "recall")},
             **{f"svc_{k}": row["svc_uniform"][k] for k in ("precision", "npv", "recall")}} for row in curve]
