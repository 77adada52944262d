"""Plane angles (rad): wrapping and the mean of two, the short way round. Shared by the gait, the walking MPC and
the planner."""

from __future__ import annotations

import numpy as np


def wrap(yaw):
    """``yaw`` (rad, a number or an array) wrapped to [-pi, pi)."""
    return (yaw + np.pi) % (2 * np.pi) - np.pi


def mean_yaw(a: float, b: float) -> float:
    """The mean of two yaws ``a``, ``b`` (rad) the short way round: ``b`` plus half the wrapped turn from ``b`` to
    ``a`` (not wrapped itself)."""
    return float(b + 0.5 * wrap(a - b))
