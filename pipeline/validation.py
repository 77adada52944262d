"""Validation of user input at the library boundary.

One function per input kind; each raises :class:`ValueError` with a one-line message, which the CLI turns into
exit code 2. Inside the library arguments are trusted.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

STEP_DIM = 4
STEP_FIELDS = ("x_s", "y_s", "x_e", "y_e")
TURNING_STEP_DIM = 6
TURNING_STEP_FIELDS = ("x_s", "y_s", "theta_s", "x_e", "y_e", "theta_e")
"""A turning step: the swing sole's start and landing positions (m) and yaws (rad, counter-clockwise about z)."""
TURNING_YAW_COLUMNS = (2, 5)
"""Columns of theta_s and theta_e in a turning step."""
TURNING_POSITION_COLUMNS = (0, 1, 3, 4)
"""Columns of (x_s, y_s, x_e, y_e) in a turning step."""
MAX_STEP_COORDINATE = 10.0
"""m: the largest |coordinate| of a step's positions :func:`as_steps` accepts. No leg reaches a tenth of it (f is
very negative long before), and far beyond it the walk's arithmetic overflows (at 1e10 m: NaN in the IK residual,
overflow warnings, an infinite collision margin)."""


def as_steps(steps: Any, turning: bool = False) -> np.ndarray:
    """Return ``steps`` as a float64 array of shape (n, 4), or raise ``ValueError``.

    A single step (4,) becomes (1, 4). Each row is (x_s, y_s, x_e, y_e): swing-foot start and landing positions
    in the support-sole frame, m. With ``turning=True`` rows of 6, (x_s, y_s, theta_s, x_e, y_e, theta_e) (yaws in
    rad), are accepted too (all rows of one width).
    """
    try:
        arr = np.asarray(steps, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"steps must be numbers, got {type(steps).__name__}: {exc}") from None
    if arr.ndim == 1:
        arr = arr[None, :]
    widths = (STEP_DIM, TURNING_STEP_DIM) if turning else (STEP_DIM,)
    if arr.ndim != 2 or arr.shape[1] not in widths:
        expected = f"{STEP_DIM} coordinates {STEP_FIELDS}"
        if turning:
            expected += f" or {TURNING_STEP_DIM} {TURNING_STEP_FIELDS}"
        raise ValueError(f"a step has {expected}; got an array of shape {np.shape(steps)}")
    if arr.shape[0] == 0:
        raise ValueError("no steps given")
    bad = ~np.isfinite(arr)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        fields = STEP_FIELDS if arr.shape[1] == STEP_DIM else TURNING_STEP_FIELDS
        raise ValueError(f"step {row} has a non-finite {fields[col]} = {arr[row, col]}")
    if arr.shape[1] == TURNING_STEP_DIM:
        yaws = arr[:, list(TURNING_YAW_COLUMNS)]
        wide = np.abs(yaws) > math.pi
        if wide.any():
            row, col = np.argwhere(wide)[0]
            raise ValueError(f"step {row} has {('theta_s', 'theta_e')[col]} = {yaws[row, col]}: yaws are in "
                             "rad, within [-pi, pi]")
    positions = arr[:, list(TURNING_POSITION_COLUMNS)] if arr.shape[1] == TURNING_STEP_DIM else arr
    far = np.abs(positions) > MAX_STEP_COORDINATE
    if far.any():
        row, col = np.argwhere(far)[0]
        raise ValueError(f"step {row} has {STEP_FIELDS[col]} = {positions[row, col]:g} m: a step's positions are "
                         f"within {MAX_STEP_COORDINATE:g} m of the support sole")
    return arr


def positive(name: str, value: Any) -> float:
    """Return ``value`` as a finite float > 0 or raise ``ValueError`` naming ``name``."""
    v = finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {v}")
    return v


def non_negative(name: str, value: Any) -> float:
    """Return ``value`` as a finite float >= 0 or raise ``ValueError`` naming ``name``."""
    v = finite(name, value)
    if v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {v}")
    return v


def finite(name: str, value: Any) -> float:
    """Return ``value`` as a finite float or raise ``ValueError`` naming ``name``."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


def plain_file_name(name: str, value: Any) -> str:
    """``value`` if it is a non-empty file name without separators, spaces or a leading dot, else ``ValueError``."""
    if not isinstance(value, str) or not value or any(c in value for c in "/\\ ") or value.startswith("."):
        raise ValueError(f"{name} must be a plain file name, got {value!r}")
    return value


def positive_int(name: str, value: Any, maximum: int | None = None, why: str = "") -> int:
    """Return ``value`` as an int >= 1 (integral floats accepted), at most ``maximum`` if given (``why`` says why
    in the error), or raise ``ValueError``."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if maximum is not None and value > maximum:
        limit = format(maximum, ",").replace(",", " ")
        raise ValueError(f"{name} {value} is above {limit}" + (f": {why}" if why else ""))
    return int(value)


def non_negative_int(name: str, value: Any) -> int:
    """Return ``value`` as an int >= 0 (integral floats accepted) or raise ``ValueError``."""
    if isinstance(value, (int, np.integer, float)) and not isinstance(value, bool) and value == 0:
        return 0
    try:
        return positive_int(name, value)
    except ValueError:
        raise ValueError(f"{name} must be a non-negative integer, got {value!r}") from None


def as_bounds(lower: Any, upper: Any, dim: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Validate box bounds: two finite vectors of the same length (``dim`` if given) with lower < upper."""
    try:
        lo = np.asarray(lower, dtype=np.float64).ravel()
        hi = np.asarray(upper, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"bounds must be numbers, got lower={lower!r}, upper={upper!r}") from None
    if lo.shape != hi.shape or lo.size == 0:
        raise ValueError(f"lower and upper bounds must have the same length, got {lo.size} and {hi.size}")
    if dim is not None and lo.size != dim:
        raise ValueError(f"bounds must have {dim} coordinates, got {lo.size}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError("bounds must be finite")
    bad = np.flatnonzero(lo >= hi)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"lower bound must be < upper bound in every dimension; dimension {i}: {lo[i]} >= {hi[i]}")
    return lo, hi
