"""The f-slice file (``data/f_slice.h5``): f over a grid of landings (x_e, y_e) for one swing start.

Layout ``blink.f_slice`` v1: attributes ``start`` (2,) m and ``term_names``; datasets ``x_e`` (nx,), ``y_e`` (ny,) m,
``f`` (ny, nx), ``limiting`` (ny, nx) term index, ``terms`` (ny, nx, 7). One writer and one reader.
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
