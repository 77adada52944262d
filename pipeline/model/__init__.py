"""The product: leaf models, the compact evaluator, its evaluation and the model registry.

Importing this package loads the evaluator and the release registry only (numpy and numba; no scikit-learn,
no Pinocchio). ``release_model("talos_step")`` is the model that ships with blink.
"""

from pipeline.model.evaluator import Evaluator, EvaluatorFileError
from pipeline.model.registry import release_folder, release_model

__all__ = ["Evaluator", "EvaluatorFileError", "release_folder", "release_model"]
