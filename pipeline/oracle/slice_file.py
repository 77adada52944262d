"""The f-slice files: ``data/f_slice.h5``, f over a grid of landings (x_e, y_e) for one swing start, and
``data/yaw_slice.h5``, the same for turning steps at a few landing yaws and over (x_e, theta_e).

Layout ``blink.f_slice`` v1: attributes ``start`` (2,) m and ``term_names``; datasets ``x_e`` (nx,), ``y_e`` (ny,) m,
``f`` (ny, nx), ``limiting`` (ny, nx) term index, ``terms`` (ny, nx, 7). Layout ``blink.yaw_slice`` v1:
:class:`YawSlice`. One writer and one reader each.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.params import TERM_NAMES
from pipeline.storage import atomic_h5, check_schema, open_h5

SLICE_SCHEMA = "blink.f_slice"
SLICE_SCHEMA_VERSION = 1


@dataclass(frozen=True)
class FSlice:
    """f on the grid y_e x x_e for the swing start ``start`` (2,), m; arrays as in the module docstring."""

    start: np.ndarray
    x_e: np.ndarray
    y_e: np.ndarray
    f: np.ndarray
    limiting: np.ndarray
    terms: np.ndarray


def write_f_slice(path: str | Path, s: FSlice) -> None:
    """Write ``s`` to ``path`` atomically."""
    with atomic_h5(path) as h5:
        h5.attrs["schema"] = SLICE_SCHEMA
        h5.attrs["schema_version"] = SLICE_SCHEMA_VERSION
        h5.attrs["start"] = s.start
        h5["x_e"], h5["y_e"], h5["f"], h5["limiting"] = s.x_e, s.y_e, s.f, s.limiting
        h5["terms"] = s.terms
        h5.attrs["term_names"] = list(TERM_NAMES)


def read_f_slice(path: str | Path) -> FSlice:
    """Read a file of :func:`write_f_slice`; ``ValueError`` naming the file for a foreign or incomplete one."""
    with open_h5(path) as h5:
        check_schema(h5, path, SLICE_SCHEMA, SLICE_SCHEMA_VERSION, "f slice")
        try:
            return FSlice(np.asarray(h5.attrs["start"]), *(np.asarray(h5[k]) for k in ("x_e", "y_e", "f", "limiting",
                                                                                         "terms")))
        except KeyError as exc:
            raise ValueError(f"{path}: missing {exc}") from None


YAW_SLICE_SCHEMA = "blink.yaw_slice"
YAW_SLICE_SCHEMA_VERSION = 1


@dataclass(frozen=True)
class YawSlice:
    """f of turning steps from the swing start ``start`` (3,) (x_s, y_s, theta_s; m, rad) (#15):

    * over landings (x_e, y_e) at each landing yaw of ``landing_yaws`` (k,) rad: ``f``, ``limiting`` (k, ny, nx);
    * over (x_e, theta_e) at the landing y_e ``yaw_landing_y`` (m): ``yaw_f``, ``yaw_limiting`` (nt, nx) on
      ``yaws`` (nt,) rad.
    """

    start: np.ndarray
    x_e: np.ndarray
    y_e: np.ndarray
    landing_yaws: np.ndarray
    f: np.ndarray
    limiting: np.ndarray
    yaw_landing_y: float
    yaws: np.ndarray
    yaw_f: np.ndarray
    yaw_limiting: np.ndarray


_YAW_ARRAYS = ("start", "x_e", "y_e", "landing_yaws", "f", "limiting", "yaws", "yaw_f", "yaw_limiting")


def write_yaw_slice(path: str | Path, s: YawSlice) -> None:
    """Write ``s`` to ``path`` atomically (layout ``blink.yaw_slice`` v1: the arrays of :class:`YawSlice` as datasets,
    ``yaw_landing_y`` and ``term_names`` as attributes)."""
    with atomic_h5(path) as h5:
        h5.attrs["schema"] = YAW_SLICE_SCHEMA
        h5.attrs["schema_version"] = YAW_SLICE_SCHEMA_VERSION
        h5.attrs["yaw_landing_y"] = float(s.yaw_landing_y)
        h5.attrs["term_names"] = list(TERM_NAMES)
        for name in _YAW_ARRAYS:
            h5[name] = getattr(s, name)


def read_yaw_slice(path: str | Path) -> YawSlice:
    """Read a file of :func:`write_yaw_slice`; ``ValueError`` naming the file for a foreign or incomplete one."""
    with open_h5(path) as h5:
        check_schema(h5, path, YAW_SLICE_SCHEMA, YAW_SLICE_SCHEMA_VERSION, "yaw slice")
        try:
            arrays = {name: np.asarray(h5[name]) for name in _YAW_ARRAYS}
            return YawSlice(yaw_landing_y=float(h5.attrs["yaw_landing_y"]), **arrays)
        except KeyError as exc:
            raise ValueError(f"{path}: missing {exc}") from None
