"""Online footstep correction, the paper's Fig. 4 analogue: a hand-guided reference asks for a landing at every
step; a landing the model rejects is corrected to the accepted one closest to it on the segment toward the closest
accepted nominal landing (a small lattice near a step in place, asked nearest first), found by bisection on the
model to 1 cm, then moved 3 cm back toward the nominal landing; all of it in one compiled call.

The scripted reference (:func:`guided_reference`) is a velocity of the hand (m/s) over time: walk forward, step
sideways, then sudden pulls that ask for strides the robot cannot make. Each step lasts one step period; the
desired landing puts the swing sole where the stance (soles ``stance_width`` apart) would be after the hand moved
for two step periods (a step moves the feet's midpoint by half the swing sole's displacement).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from pipeline import validation
from pipeline.model.evaluator import value_one
from pipeline.planner.astar import LEFT, RIGHT, Plan, acceptance_threshold, check_talos_model

NOMINAL_LANDINGS = np.array([(x, y) for x in np.arange(-0.10, 0.201, 0.05) for y in (0.15, 0.20, 0.25, 0.30)])
"""Landings (x_e, y_e) relative to the support sole, m, that a correction falls back toward (near a step in place)."""


RESOLUTION = 0.01
"""m: the bisection stops when the interval between the accepted and the rejected landing is this short (the
back-off below moves three times as far)."""
BACKOFF = 0.03
"""m: a corrected landing is moved this far back from the model's frontier toward the nominal one. The bisection
lands on the model's own frontier, where its errors are (a corrected step of the guided walk had f = -0.0003
without it)."""


def correct_step(model, step: np.ndarray, nominal_landings: np.ndarray = NOMINAL_LANDINGS,
                 resolution: float = RESOLUTION, conservative: bool = True,
                 backoff: float = BACKOFF) -> tuple[np.ndarray, float, int]:
    """The step (4,) itself if the model accepts it; else, among ``nominal_landings`` (k, 2) from the same swing
    start, the accepted one closest to the desired landing (asked nearest first, up to the first accepted), and
    from it the accepted step closest to the desired one on the segment between them, to ``resolution`` m,
    then ``backoff`` m back toward the nominal landing (if that point is accepted too). Returns (step (4,), its
    f_hat, model queries). A rejected step is corrected in one compiled call (:func:`_correct` over the evaluator's
    tables, ``Evaluator.kernel``): no Python between the queries.
    ``ValueError`` if no nominal landing is accepted."""
    threshold = acceptance_threshold(model, conservative)
    step = np.asarray(step, dtype=np.float64)
    if step.shape != (4,):
        raise ValueError(f"a step to correct is 4 numbers (x_s, y_s, x_e, y_e), got shape {step.shape}")
    resolution, backoff, nominal_landings = _checked(resolution, backoff, nominal_landings)
    value = model.predict(step)  # ValueError for non-finite numbers
    if value > threshold:  # kept: one query, no more work
        return step, float(value), 1
    best = np.empty(4)
    value, queries = _correct(np.ascontiguousarray(step), nominal_landings, resolution, backoff, threshold, best,
                              *model.kernel)
    if queries < 0:
        raise ValueError(f"no nominal landing is accepted from the swing start {step[:2].tolist()}: nothing to "
                         "correct toward")
    return best, float(value), int(queries)


def _checked(resolution, backoff, nominal_landings) -> tuple[float, float, np.ndarray]:
    """The correction's settings, checked: resolution (m, > 0), backoff (m, >= 0), nominal landings (k, 2) finite."""
    resolution = validation.positive("resolution", resolution)
    backoff = validation.non_negative("backoff", backoff)
    try:
        landings = np.ascontiguousarray(nominal_landings, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError("nominal_landings must be a (k, 2) array of landings (x_e, y_e), m") from None
    if landings.ndim != 2 or landings.shape[1] != 2 or landings.shape[0] == 0 or not np.all(np.isfinite(landings)):
        raise ValueError(f"nominal_landings must be a non-empty (k, 2) array of finite landings (x_e, y_e), m; got "
                         f"shape {landings.shape}")
    return resolution, backoff, landings


MAX_HALVINGS = 60
"""The bisection halves the segment at most this often (2^-60 of it), whatever the resolution asked."""


@numba.njit(cache=True)
def _correct(step, nominal_landings, resolution, backoff, threshold, best, *kernel):  # pragma: no cover - compiled
    """The correction of a rejected ``step`` (4,) into ``best`` (4,): the nominal landings (k, 2) asked nearest to
    the desired landing first (ties: in their order), so that the first accepted is the closest; returns (its f_hat,
    queries, the step's own included), queries -1 when none is accepted."""
    best[:] = step
    distance = np.empty(nominal_landings.shape[0])
    for i in range(distance.size):
        distance[i] = math.hypot(nominal_landings[i, 0] - step[2], nominal_landings[i, 1] - step[3])  # no overflow
    order = np.argsort(distance, kind="mergesort")  # stable
    k = nominal_landings.shape[0]
    trial = step.copy()
    pick, nominal_value = -1, 0.0
    for rank in range(k):
        i = order[rank]
        trial[2], trial[3] = nominal_landings[i, 0], nominal_landings[i, 1]
        v = value_one(trial, *kernel)
        if v > threshold:
            pick, nominal_value = rank, v
            break
    if pick < 0:
        return np.nan, -1
    nominal = step.copy()
    nominal[2], nominal[3] = nominal_landings[order[pick], 0], nominal_landings[order[pick], 1]
    best[:] = nominal
    best_value = nominal_value
    length = math.hypot(step[2] - nominal[2], step[3] - nominal[3])
    lo, hi = 0.0, 1.0  # t = 0: nominal (accepted), 1: rejected
    asked = 0
    while (hi - lo) * length > resolution and asked < MAX_HALVINGS:
        t = 0.5 * (lo + hi)
        if t == lo or t == hi:  # the interval cannot shrink any more
            break
        asked += 1
        for j in range(4):
            trial[j] = nominal[j] + t * (step[j] - nominal[j])
        v = value_one(trial, *kernel)
        if v > threshold:
            lo, best_value = t, v
            best[:] = trial
        else:
            hi = t
    back = max(0.0, lo - backoff / length) if length > 0 else 0.0
    for j in range(4):
        trial[j] = nominal[j] + back * (step[j] - nominal[j])
    v = value_one(trial, *kernel)
    if v > threshold:
        best_value = v
        best[:] = trial
    return best_value, 3 + pick + asked


def guided_reference(duration: float = 15.0, period: float = 0.88) -> tuple[np.ndarray, np.ndarray]:
    """The scripted hand: (times (s,), velocity (s, 2) m/s) at each step: walk forward at 0.2 m/s, step left at
    0.15 m/s, a sudden pull forward at 0.7 m/s, one to the right at 0.5 m/s, then forward at 0.25 m/s."""
    t = np.arange(0.0, duration, period)
    v = np.zeros((t.size, 2))
    v[t < 4.0] = [0.2, 0.0]
    v[(t >= 4.0) & (t < 7.0)] = [0.0, 0.15]
    v[(t >= 7.0) & (t < 8.6)] = [0.7, 0.0]
    v[(t >= 8.6) & (t < 10.2)] = [0.0, -0.5]
    v[t >= 10.2] = [0.25, 0.0]
    return t, v


@dataclass
class Correction:
    """A guided walk: ``desired`` and ``executed`` (s, 2) landings (world, m), the executed steps as a
    :class:`pipeline.planner.astar.Plan` (``plan``), ``corrected`` (s,) bool, ``decision_us`` (s,) time per
    decision, µs, ``queries`` (s,) model queries per decision, ``requested`` (s, 4) the desired steps in the
    model's frame (x_s, y_s, x_e, y_e, m; a right-foot step mirrored), as :func:`correct_step` was asked."""

    desired: np.ndarray
    executed: np.ndarray
    plan: Plan
    corrected: np.ndarray
    decision_us: np.ndarray
    queries: np.ndarray
    requested: np.ndarray


def guided_walk(model, velocity: np.ndarray, period: float = 0.88, stance_width: float = 0.17,
                resolution: float = RESOLUTION, conservative: bool = True) -> Correction:
    """Walk the hand's ``velocity`` (s, 2) m/s, one step per entry, alternating feet (left first), correcting every
    desired landing the model rejects (:func:`correct_step`)."""
    if getattr(model, "lower", np.zeros(0)).size != 4:
        raise ValueError("the online correction needs a model of the 4-D step space (x_s, y_s, x_e, y_e); "
                         "turning-step models are not supported by it yet")
    check_talos_model(model)
    velocity = np.asarray(velocity, dtype=np.float64).reshape(-1, 2)
    validation.positive("period", period)
    resolution = _checked(resolution, BACKOFF, NOMINAL_LANDINGS)[0]
    feet = np.array([[0.0, stance_width], [0.0, 0.0]])
    history, swing_of, steps, values, requested = [feet.copy()], [], [], [], []
    desired_all, executed_all, corrected, times, queries = [], [], [], [], []
    swing = LEFT
    model.warm()  # the compiled kernels loaded before the first timed decision, then a corrected step's own
    best = np.empty(4)
    _correct(np.array([0.0, stance_width, 2.0, stance_width]), NOMINAL_LANDINGS, resolution, BACKOFF,
             acceptance_threshold(model, conservative), best, *model.kernel)
    for v in velocity:
        support = feet[1 - swing]
        side = 1.0 if swing == LEFT else -1.0
        mid_goal = feet.mean(axis=0) + 2 * period * v  # where the hand takes the stance in two steps
        desired = mid_goal + [0.0, side * stance_width / 2]
        to_model = np.array([1.0, side])
        step = np.r_[(feet[swing] - support) * to_model, (desired - support) * to_model]
        requested.append(step)
        t0 = time.perf_counter()
        chosen, value, asked = correct_step(model, step, NOMINAL_LANDINGS, resolution, conservative)
        times.append(1e6 * (time.perf_counter() - t0))
        landing = support + chosen[2:] * to_model
        corrected.append(bool(not np.array_equal(chosen, step)))
        desired_all.append(desired)
        executed_all.append(landing)
        queries.append(asked)
        feet = feet.copy()
        feet[swing] = landing
        history.append(feet.copy())
        swing_of.append(swing)
        steps.append(chosen)
        values.append(value)
        swing = RIGHT if swing == LEFT else LEFT
    plan = Plan(feet=np.array(history), swing=np.array(swing_of, dtype=int), steps=np.array(steps).reshape(-1, 4),
                f_hat=np.array(values), reached=True, reason="", expansions=0, checks=int(np.sum(queries)),
                seconds=float(np.sum(times)) * 1e-6, goal=tuple(history[-1].mean(axis=0).tolist()))
    return Correction(np.array(desired_all), np.array(executed_all), plan, np.array(corrected),
                      np.array(times), np.array(queries), np.array(requested).reshape(-1, 4))
