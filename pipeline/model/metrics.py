"""How sure we are: confusion counts of "feasible iff f_hat > threshold" with binomial confidence intervals.

Every rate comes with its Wilson score interval (two-sided, 95 % by default) and precision also with its one-sided
Clopper-Pearson lower bound, the figure a safety claim needs ("at least 99.5 % of accepted steps are feasible, with
95 % confidence"). Gross false accepts count accepted steps whose true f is below ``-gross`` (clearly infeasible,
not a frontier rounding).

:func:`conservative_threshold` picks the smallest threshold whose precision on held-out samples reaches a target
with its Clopper-Pearson lower bound: the second operating point of a published model.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

GROSS = 0.1
"""A false accept with true f below -GROSS is gross (f is normalised: 0.1 is e.g. 5 mm of ZMP margin)."""


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Two-sided Wilson score interval of a binomial proportion; (nan, nan) for no trials."""
    if trials <= 0:
        return float("nan"), float("nan")
    z = stats.norm.ppf(0.5 + confidence / 2)
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * np.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return float(max(0.0, centre - half)), float(min(1.0, centre + half))


def clopper_pearson_lower(successes: int, trials: int, confidence: float = 0.95) -> float:
    """One-sided Clopper-Pearson (exact) lower bound of a binomial proportion at ``confidence``; nan for none."""
    if trials <= 0:
        return float("nan")
    if successes <= 0:
        return 0.0
    return float(stats.beta.ppf(1 - confidence, successes, trials - successes + 1))


@dataclass(frozen=True)
class Rate:
    """A proportion with its Wilson interval: value = successes / trials."""

    successes: int
    trials: int
    value: float
    low: float
    high: float

    @classmethod
    def of(cls, successes: int, trials: int, confidence: float = 0.95) -> Rate:
        low, high = wilson_interval(successes, trials, confidence)
        return cls(int(successes), int(trials), successes / trials if trials else float("nan"), low, high)

    def __str__(self) -> str:
        return f"{100 * self.value:.2f} % [{100 * self.low:.2f}, {100 * self.high:.2f}]"


@dataclass(frozen=True)
class Confusion:
    """Counts and rates of a sign prediction against the true f on a test set.

    Attributes:
        tp, fp, tn, fn: counts ("positive" = feasible, true f > 0; predicted feasible iff f_hat > threshold).
        precision, npv, recall, accuracy: :class:`Rate` with Wilson intervals.
        precision_lower: one-sided Clopper-Pearson lower bound of precision.
        gross_false_accepts: accepted steps with true f < -GROSS; worst_accepted_f: smallest true f accepted.
    """

    threshold: float
    tp: int
    fp: int
    tn: int
    fn: int
    precision: Rate
    npv: Rate
    recall: Rate
    accuracy: Rate
    precision_lower: float
    gross_false_accepts: int
    worst_accepted_f: float

    @property
    def f1(self) -> float:
        p, r = self.precision.value, self.recall.value
        return 2 * p * r / (p + r) if p + r > 0 else 0.0

    def as_dict(self) -> dict:
        return {**asdict(self), "f1": self.f1}

    def summary(self) -> str:
        return (f"precision {self.precision} (one-sided 95 % lower bound {100 * self.precision_lower:.2f} %), "
                f"NPV {self.npv}, recall {self.recall}, gross false accepts {self.gross_false_accepts}")


def confusion(true_f: np.ndarray, predicted_f: np.ndarray, threshold: float = 0.0,
              confidence: float = 0.95) -> Confusion:
    """:class:`Confusion` of "feasible iff predicted_f > threshold" against ``true_f > 0`` (both (n,))."""
    true_f, predicted_f = np.asarray(true_f, dtype=np.float64), np.asarray(predicted_f, dtype=np.float64)
    if true_f.shape != predicted_f.shape or true_f.ndim != 1:
        raise ValueError(f"confusion: true_f and predicted_f must be (n,) arrays, got {true_f.shape}, "
                         f"{predicted_f.shape}")
    truth, pred = true_f > 0, predicted_f > threshold
    tp, fp = int(np.sum(truth & pred)), int(np.sum(~truth & pred))
    tn, fn = int(np.sum(~truth & ~pred)), int(np.sum(truth & ~pred))
    accepted = true_f[pred]
    return Confusion(
        threshold=float(threshold), tp=tp, fp=fp, tn=tn, fn=fn,
        precision=Rate.of(tp, tp + fp, confidence), npv=Rate.of(tn, tn + fn, confidence),
        recall=Rate.of(tp, tp + fn, confidence), accuracy=Rate.of(tp + tn, tp + fp + tn + fn, confidence),
        precision_lower=clopper_pearson_lower(tp, tp + fp, confidence),
        gross_false_accepts=int(np.sum(accepted < -GROSS)),
        worst_accepted_f=float(accepted.min()) if accepted.size else float("nan"),
    )


def conservative_threshold(true_f: np.ndarray, predicted_f: np.ndarray, precision: float = 0.999,
                           lower_bound: float = 0.995, confidence: float = 0.95) -> float:
    """Smallest threshold t >= 0 at which "f_hat > t" reaches ``precision`` on the given (held-out) samples with
    a one-sided Clopper-Pearson lower bound >= ``lower_bound``; +inf if no threshold does.

    Candidates are the predicted values themselves (the only places where the decision changes), scanned from low
    to high; the answer keeps the most recall of the thresholds that qualify.
    """
    true_f, predicted_f = np.asarray(true_f, dtype=np.float64), np.asarray(predicted_f, dtype=np.float64)
    order = np.argsort(-predicted_f, kind="stable")  # accept from the most confident down
    good = np.cumsum(true_f[order] > 0)
    accepted = np.arange(1, order.size + 1)
    values = predicted_f[order]
    best = np.inf
    for k in range(order.size - 1, -1, -1):  # k + 1 accepted: threshold just below values[k]
        if values[k] < 0 or (k + 1 < order.size and values[k + 1] == values[k]):
            continue
        if good[k] / accepted[k] >= precision and clopper_pearson_lower(int(good[k]), int(accepted[k]),
                                                                         confidence) >= lower_bound:
            below = values[k + 1] if k + 1 < order.size else -np.inf
            best = float(max(0.0, 0.5 * (values[k] + below)) if np.isfinite(below) else 0.0)
            break
    return best
