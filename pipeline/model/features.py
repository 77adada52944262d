"""Step features for the classifier: the step x and the distances a leg sees.

A step x = (x_s, y_s, x_e, y_e) (m) is the swing sole's start and landing in the support-sole frame. Whether it can
be walked depends on distances more than on coordinates: how far the landing is from the swing hip (the knee
straightens at the reach limit, where f falls off a cliff), how close the swing path passes to the support foot
(collision), how long the step is. Axis-aligned classifiers (tree ensembles) see such round or oblique frontiers
only as staircases; given the distances as features they cut along them. Measured on the real f
(docs/results.md): the same gradient-boosted classifier on the same 25 000 samples accepts 2.4 times fewer
infeasible steps at equal recall with these features than with x alone.

During single support the pelvis stands over the support sole, so the swing hip is near (0, hip_offset) in the
support-sole frame, hip_offset being the lateral distance from the pelvis to a hip joint centre (Talos: 0.085 m).
The features use three such centres, at 0.5, 1 and 1.5 times hip_offset, rather than one guessed point.

A turning step x = (x_s, y_s, theta_s, x_e, y_e, theta_e) (#15) has the features of its positions (x_s, y_s, x_e,
y_e) first, in the same order, then ``TURNING_NAMES``: the two yaws and their difference, and where the toe and
heel of the turned sole are (points ``SOLE_REACH`` ahead of and behind the sole frame, along its turned x axis, at
the start and at the landing), with their distance to the support sole's frame: a turned toe or heel is what meets
the support foot first.
"""

from __future__ import annotations

import math

import numba
import numpy as np

HIP_FACTORS = (0.5, 1.0, 1.5)
NAMES = ("x_s", "y_s", "x_e", "y_e", "dx", "dy", "mid_x", "mid_y", "landing_radius", "start_radius", "length",
         *(f"{end}_to_hip{factor:g}" for factor in HIP_FACTORS for end in ("landing", "start")),
         "path_to_support", "min_y")
N_FEATURES = len(NAMES)
SOLE_REACH = 0.1
"""m, distance from the sole frame to the toe and heel points of the turning features (about half a sole)."""
TURNING_NAMES = ("theta_s", "theta_e", "dtheta",
                 *(f"{end}_{point}_{axis}" for end in ("landing", "start") for point in ("toe", "heel")
                   for axis in ("x", "y")),
                 *(f"{end}_{point}_radius" for end in ("landing", "start") for point in ("toe", "heel")))
N_TURNING_FEATURES = N_FEATURES + len(TURNING_NAMES)


def n_features(dim: int) -> int:
    """Number of features of a step of ``dim`` coordinates (4: a step, 6: a turning step)."""
    if dim == 4:
        return N_FEATURES
    if dim == 6:
        return N_TURNING_FEATURES
    raise ValueError(f"steps have 4 or 6 coordinates, got {dim}")


@numba.njit(cache=True, inline="always")
def radius(a, b):  # pragma: no cover - compiled
    """sqrt(a^2 + b^2), m: the features' distances. Not ``math.hypot``: it guards against overflow that lengths of a
    metre cannot reach, at about 7x the cost (13 of them were most of a turning step's features); the two differ
    in the last bit of about one radius in six (``tests/model/test_features.py``)."""
    return math.sqrt(a * a + b * b)


@numba.njit(cache=True)
def features_into(step, hip_offset, out):  # pragma: no cover - compiled
    """The features of one step (4,) into out (N_FEATURES,), in the order of ``NAMES``, or of a turning step (6,)
    into out (N_TURNING_FEATURES,), in the order of ``NAMES`` + ``TURNING_NAMES`` (the evaluator's kernel)."""
    if step.shape[0] == 6:
        xs, ys, xe, ye = step[0], step[1], step[3], step[4]
        _turning_into(xs, ys, step[2], xe, ye, step[5], out)
    else:
        xs, ys, xe, ye = step[0], step[1], step[2], step[3]
    out[0], out[1], out[2], out[3] = xs, ys, xe, ye
    dx, dy = xe - xs, ye - ys
    out[4], out[5], out[6], out[7] = dx, dy, 0.5 * (xe + xs), 0.5 * (ye + ys)
    out[8], out[9], out[10] = radius(xe, ye), radius(xs, ys), radius(dx, dy)
    k = 11
    for factor in (0.5, 1.0, 1.5):
        h = factor * hip_offset
        out[k], out[k + 1] = radius(xe, ye - h), radius(xs, ys - h)
        k += 2
    # distance from the support-sole origin to the swing path (the segment start -> landing)
    dd = dx * dx + dy * dy
    t = 0.0
    if dd > 0.0:
        t = min(1.0, max(0.0, -(xs * dx + ys * dy) / dd))
    out[k] = radius(xs + t * dx, ys + t * dy)
    out[k + 1] = min(ys, ye)


@numba.njit(cache=True, inline="always")
def _turning_into(xs, ys, yaw_s, xe, ye, yaw_e, out):  # pragma: no cover - compiled
    """``TURNING_NAMES`` of a turning step into out[N_FEATURES:]."""
    k = N_FEATURES
    out[k], out[k + 1], out[k + 2] = yaw_s, yaw_e, yaw_e - yaw_s
    k += 3
    r = k + 8  # the radii follow the 8 coordinates
    for x, y, yaw in ((xe, ye, yaw_e), (xs, ys, yaw_s)):
        cx, cy = SOLE_REACH * math.cos(yaw), SOLE_REACH * math.sin(yaw)
        for sign in (1.0, -1.0):  # toe, heel
            px, py = x + sign * cx, y + sign * cy
            out[k], out[k + 1] = px, py
            out[r] = radius(px, py)
            k += 2
            r += 1


@numba.njit(cache=True)
def _features(x, hip_offset, out):  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        features_into(x[i], hip_offset, out[i])


def step_features(x, hip_offset: float) -> np.ndarray:
    """Features (n, N_FEATURES) of steps x (n, 4) (m), in the order of ``NAMES``; every feature is in m. Turning
    steps x (n, 6) (m and rad) have (n, N_TURNING_FEATURES), ``NAMES`` then ``TURNING_NAMES`` (yaws in rad).

    ``hip_offset`` (m, > 0): lateral distance from the pelvis to a hip joint centre.
    """
    x = np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=np.float64)))
    if x.ndim != 2 or x.shape[1] not in (4, 6):
        raise ValueError(f"steps must be (n, 4) (x_s, y_s, x_e, y_e) or (n, 6) (x_s, y_s, theta_s, x_e, y_e, "
                         f"theta_e), got shape {x.shape}")
    if not (np.isfinite(hip_offset) and hip_offset > 0):
        raise ValueError(f"hip_offset must be a positive length in m, got {hip_offset!r}")
    out = np.empty((x.shape[0], n_features(x.shape[1])))
    _features(x, float(hip_offset), out)
    return out
