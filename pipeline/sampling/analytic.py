"""Analytic test functions with known frontiers, for the box tree's tests, benchmark and figures.

Every function here is 1-Lipschitz and vanishes on its frontier, so |f(x)| is a lower bound of the distance from x
to the frontier: points with |f| > delta are at least delta away from it. All live in the unit cube [0, 1]^d.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def _box_sdf(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Exact signed distance to the box [lo, hi] (negative inside)."""
    c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    q = np.abs(x - c) - h
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(q.max(axis=1), 0.0)
    return outside + inside


def ball(d: int, radius: float | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """Positive inside a ball centred in the cube (default radius: a third of the cube's volume, capped at 0.45)."""
    if radius is None:
        from math import gamma, pi

        radius = min(0.45, (gamma(d / 2 + 1) / pi ** (d / 2) / 3) ** (1 / d))
    c = np.full(d, 0.5)
    return lambda x: radius - np.linalg.norm(x - c, axis=1)


def union_of_boxes(d: int) -> Callable[[np.ndarray], np.ndarray]:
    """Positive inside the union of two overlapping axis-aligned boxes (an L-shaped region in 2-D)."""
    boxes = [
        (np.full(d, 0.15), np.r_[0.55, np.full(d - 1, 0.85)]),
        (np.full(d, 0.15), np.r_[0.85, np.full(d - 1, 0.45)]),
    ]
    return lambda x: np.max([-_box_sdf(x, lo, hi) for lo, hi in boxes], axis=0)


def thin_shell(d: int, radius: float = 0.35, half_thickness: float = 0.04) -> Callable[[np.ndarray], np.ndarray]:
    """Positive in a thin spherical shell (curved, thin region)."""
    c = np.full(d, 0.5)
    return lambda x: half_thickness - np.abs(np.linalg.norm(x - c, axis=1) - radius)


def box_with_hole(d: int, hole: float = 0.2) -> Callable[[np.ndarray], np.ndarray]:
    """Positive in a box with a ball-shaped hole in its middle."""
    lo, hi, c = np.full(d, 0.1), np.full(d, 0.9), np.full(d, 0.5)
    return lambda x: np.minimum(-_box_sdf(x, lo, hi), np.linalg.norm(x - c, axis=1) - hole)


FUNCTIONS = {"ball": ball, "union_of_boxes": union_of_boxes, "thin_shell": thin_shell, "box_with_hole": box_with_hole}


# Held out: functions the samplers were never tuned on (issue #12's generalisation check). Same conventions.
def _segment_distance(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip((x - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(x - a - t[:, None] * ab, axis=1)


def thin_shells(d: int, radii: tuple[float, float] = (0.18, 0.38), half_thickness: float = 0.03
                ) -> Callable[[np.ndarray], np.ndarray]:
    """Positive in two concentric thin spherical shells around a point off the cube's centre."""
    c = np.full(d, 0.48)
    return lambda x: np.max([half_thickness - np.abs(np.linalg.norm(x - c, axis=1) - r) for r in radii], axis=0)


def two_boxes(d: int) -> Callable[[np.ndarray], np.ndarray]:
    """Positive in two disjoint boxes of different sizes (two islands)."""
    boxes = [(np.full(d, 0.08), np.full(d, 0.42)), (np.r_[0.55, np.full(d - 1, 0.5)], np.full(d, 0.92))]
    return lambda x: np.max([-_box_sdf(x, lo, hi) for lo, hi in boxes], axis=0)


def capped_ball(d: int, radius: float = 0.4, cap: float = 0.62) -> Callable[[np.ndarray], np.ndarray]:
    """Positive in a ball with one side cut flat (x_0 < cap): a curved and a flat frontier meeting at an edge."""
    c = np.full(d, 0.5)
    return lambda x: np.minimum(radius - np.linalg.norm(x - c, axis=1), cap - x[:, 0])


def narrow_neck(d: int, radius: float = 0.22, neck: float = 0.05) -> Callable[[np.ndarray], np.ndarray]:
    """Positive in two balls joined by a thin cylinder (a dumbbell with a narrow neck along x_0)."""
    a, b = np.r_[0.27, np.full(d - 1, 0.5)], np.r_[0.73, np.full(d - 1, 0.5)]
    return lambda x: np.max([radius - np.linalg.norm(x - a, axis=1), radius - np.linalg.norm(x - b, axis=1),
                             neck - _segment_distance(x, a, b)], axis=0)


HELD_OUT = {"thin_shells": thin_shells, "two_boxes": two_boxes, "capped_ball": capped_ball,
            "narrow_neck": narrow_neck}
