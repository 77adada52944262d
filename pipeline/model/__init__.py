"""The product: leaf models, the compact evaluator, its evaluation and the model registry.

Importing this package loads the evaluator only (numpy and numba).
"""

from pipeline.model.evaluator import Evaluator, EvaluatorFileError

__all__ = ["Evaluator", "EvaluatorFileError"]
