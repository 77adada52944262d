"""HDF5 files of the project: layouts, schema versions, atomic writes.

Every writer writes to a temporary file in the destination folder and renames it into place, so a crash never
leaves a half-written file under the final name. Layouts are documented in ``docs/data_formats.md``.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Iterator

import h5py
import numpy as np

from pipeline import __version__
from pipeline.fileio import make_readable
from pipeline.params import GaitParams, as_dict

TRAJECTORY_SCHEMA = "blink.step_trajectory"
TRAJECTORY_SCHEMA_VERSION = 1

# Per-tick datasets of a StepTrajectory, in file order.
TRAJECTORY_DATASETS = (
    "t", "phase", "q", "zmp_ref", "zmp_planned", "com_planned", "com_velocity_planned",
    "com_acceleration_planned", "com", "left_sole_planned", "right_sole_planned", "left_sole", "right_sole",
    "sole_position_error", "sole_orientation_error", "com_error", "overreach", "ik_residual",
)


def open_h5(path: str | Path) -> h5py.File:
    """Open an HDF5 file for reading; ``ValueError`` in one line if it is missing or not HDF5."""
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise ValueError(f"{path}: not a readable HDF5 file ({exc})") from None


def check_schema(f: h5py.File, path: str | Path, schema: str, version: int, what: str) -> None:
    """``ValueError`` unless the open file ``f`` carries ``schema`` at ``version`` (``what``: e.g. "samples")."""
    if f.attrs.get("schema") != schema:
        raise ValueError(f"{path}: not a blink {what} file (schema {f.attrs.get('schema')!r})")
    found = int(f.attrs.get("schema_version", -1))
    if found != version:
        raise ValueError(f"{path}: {what} schema version {found}, this blink reads {version}")


@contextlib.contextmanager
def atomic_h5(path: str | Path) -> Iterator[h5py.File]:
    """Open a new HDF5 file that appears at ``path`` only once it is complete (write, fsync, rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            yield f
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        make_readable(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def save_trajectory(traj, path: str | Path, joint_names: list[str] | None = None) -> Path:
    """Write a :class:`pipeline.gait.walk.StepTrajectory` to ``path`` (layout ``blink.step_trajectory`` v1)."""
    path = Path(path)
    with atomic_h5(path) as f:
        f.attrs["schema"] = TRAJECTORY_SCHEMA
        f.attrs["schema_version"] = TRAJECTORY_SCHEMA_VERSION
        f.attrs["blink_version"] = __version__
        f.attrs["step"] = traj.step
        f.attrs["ik_iterations"] = traj.ik_iterations
        f.attrs["params"] = json.dumps(as_dict(traj.params))
        f.attrs["world_frame"] = "right (support) sole frame, z up"
        if joint_names is not None:
            f.attrs["q_joint_names"] = json.dumps(joint_names)
        for name in TRAJECTORY_DATASETS:
            f.create_dataset(name, data=getattr(traj, name), compression="gzip", compression_opts=4)
    return path


def load_trajectory(path: str | Path):
    """Read a trajectory written by :func:`save_trajectory`; ``ValueError`` for foreign or newer files."""
    from pipeline.gait.walk import StepTrajectory

    path = Path(path)
    with open_h5(path) as f:
        check_schema(f, path, TRAJECTORY_SCHEMA, TRAJECTORY_SCHEMA_VERSION, "step trajectory")
        missing = [name for name in TRAJECTORY_DATASETS if name not in f]
        if missing:
            raise ValueError(f"{path}: missing dataset(s) {', '.join(missing)}")
        arrays = {name: np.asarray(f[name]) for name in TRAJECTORY_DATASETS}
        return StepTrajectory(
            step=np.asarray(f.attrs["step"], dtype=np.float64),
            ik_iterations=int(f.attrs["ik_iterations"]),
            params=GaitParams(**json.loads(f.attrs["params"])),
            **arrays,
        )
