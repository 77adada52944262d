"""The step classifier: gradient-boosted trees on step features, the model the compact evaluator is distilled from.

``StepClassifier`` is a small scikit-learn style estimator: validated parameters, ``fit(x, f)`` on walked steps
(label f > 0), ``decision_function(x)`` (log-odds of feasible, > 0 feasible). It wraps scikit-learn's
``HistGradientBoostingClassifier`` over :func:`pipeline.model.features.step_features`. It answers in tens of
microseconds per step (hundreds of trees), too slow for a planner's inner loop; :mod:`pipeline.model.distill`
turns its decision into the box tree of quadratics of the evaluator.
"""

from __future__ import annotations

import numpy as np

from pipeline import validation
from pipeline.model.features import step_features


class StepClassifier:
    """Gradient-boosted classifier of f > 0 on step features.

    Args:
        hip_offset: m, lateral pelvis-to-hip-joint distance of the robot (features).
        learning_rate: boosting shrinkage, in (0, 1].
        max_iter: boosting rounds (trees), >= 1.
        max_leaf_nodes: leaves per tree, >= 2.
        max_depth: levels per tree at most (None: no limit, the leaf count alone bounds the tree). The compiled
            evaluator descends every tree as deep as its deepest leaf, so the depth bound is its cost per query.
        seed: seed of the estimator's random choices.
    """

    def __init__(self, hip_offset: float, *, learning_rate: float = 0.1, max_iter: int = 100,
                 max_leaf_nodes: int = 63, max_depth: int | None = None, seed: int = 0):
        self.hip_offset = validation.positive("hip_offset", hip_offset)
        self.learning_rate = validation.positive("learning_rate", learning_rate)
        if self.learning_rate > 1:
            raise ValueError(f"learning_rate must be in (0, 1], got {learning_rate}")
        self.max_iter = validation.positive_int("max_iter", max_iter)
        self.max_leaf_nodes = validation.positive_int("max_leaf_nodes", max_leaf_nodes)
        if self.max_leaf_nodes < 2:
            raise ValueError(f"max_leaf_nodes must be at least 2, got {max_leaf_nodes}")
        self.max_depth = None if max_depth is None else validation.positive_int("max_depth", max_depth)
        self.seed = validation.non_negative_int("seed", seed)
        self._model = None

    def fit(self, x, f) -> StepClassifier:
        """Fit on steps x (n, 4) (m) with their f (n,); both classes must be present."""
        from sklearn.ensemble import HistGradientBoostingClassifier

        x = np.asarray(x, dtype=np.float64)
        labels = np.asarray(f, dtype=np.float64).reshape(-1) > 0
        if x.shape[0] != labels.size:
            raise ValueError(f"fit needs as many values as steps, got {x.shape[0]} steps and {labels.size} values")
        if labels.all() or not labels.any():
            raise ValueError("fit needs feasible and infeasible steps; the samples hold only one kind")
        self._model = HistGradientBoostingClassifier(
            learning_rate=self.learning_rate, max_iter=self.max_iter, max_leaf_nodes=self.max_leaf_nodes,
            max_depth=self.max_depth, early_stopping=False,
            random_state=self.seed).fit(step_features(x, self.hip_offset), labels)
        return self

    def decision_function(self, x) -> np.ndarray:
        """(n,) log-odds that each step of x (n, 4) is feasible; > 0 is the classifier's "feasible"."""
        if self._model is None:
            raise RuntimeError("StepClassifier: call fit first")
        return self._model.decision_function(step_features(x, self.hip_offset))

    def ensemble(self):
        """The fitted trees as an :class:`pipeline.model.ensemble.Ensemble` (for the compiled evaluator)."""
        from pipeline.model.ensemble import from_sklearn

        if self._model is None:
            raise RuntimeError("StepClassifier: call fit first")
        return from_sklearn(self._model)
