"""Step trajectory files (``blink.step_trajectory`` version 2): one reader and one writer.

Version 2 holds a turning step (a ``step`` attribute of 6 numbers) and, when one of its yaws is not 0, its
``left_yaw_planned`` and ``base_yaw`` datasets; steps of 4 numbers are written as version 1, readable by earlier
blink versions.

Written by ``blink gait --out FILE.h5`` and the ``gait`` stage (``data/gait/default_step.h5``); layout in
``docs/data_formats.md``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pipeline import __version__
from pipeline.gait.walk import StepTrajectory
from pipeline.params import GaitParams, as_dict
from pipeline.storage import atomic_h5, check_schema, open_h5
from pipeline.validation import TURNING_YAW_COLUMNS

TRAJECTORY_SCHEMA = "blink.step_trajectory"
TRAJECTORY_SCHEMA_VERSION = 2
TURNING_DATASETS = ("left_yaw_planned", "base_yaw")

# Per-tick datasets of a StepTrajectory, in file order.
TRAJECTORY_DATASETS = (
    "t", "phase", "q", "zmp_ref", "zmp_planned", "com_planned", "com_velocity_planned",
    "com_acceleration_planned", "com", "left_sole_planned", "right_sole_planned", "left_sole", "right_sole",
    "sole_position_error", "sole_orientation_error", "com_error", "overreach", "ik_residual",
)


def save_trajectory(traj: StepTrajectory, path: str | Path, joint_names: list[str] | None = None) -> Path:
    """Write a :class:`pipeline.gait.walk.StepTrajectory` to ``path`` (layout ``blink.step_trajectory`` v1, or v2
    for a turning step)."""
    path = Path(path)
    with atomic_h5(path) as f:
        f.attrs["schema"] = TRAJECTORY_SCHEMA
        f.attrs["schema_version"] = TRAJECTORY_SCHEMA_VERSION if traj.step.size == 6 else 1
        f.attrs["blink_version"] = __version__
        f.attrs["step"] = traj.step
        f.attrs["ik_iterations"] = traj.ik_iterations
        f.attrs["params"] = json.dumps(as_dict(traj.params))
        f.attrs["world_frame"] = "right (support) sole frame, z up"
        if joint_names is not None:
            f.attrs["q_joint_names"] = json.dumps(joint_names)
        for name in TRAJECTORY_DATASETS:
            f.create_dataset(name, data=getattr(traj, name), compression="gzip", compression_opts=4)
        for name in TURNING_DATASETS:
            if getattr(traj, name) is not None:
                f.create_dataset(name, data=getattr(traj, name), compression="gzip", compression_opts=4)
    return path


def trajectory_joint_names(path: str | Path) -> list[str] | None:
    """The names of q's entries stored with a trajectory (:func:`save_trajectory`'s ``joint_names``), or None."""
    path = Path(path)
    with open_h5(path) as f:
        check_schema(f, path, TRAJECTORY_SCHEMA, (1, TRAJECTORY_SCHEMA_VERSION), "step trajectory")
        return json.loads(f.attrs["q_joint_names"]) if "q_joint_names" in f.attrs else None


def load_trajectory(path: str | Path) -> StepTrajectory:
    """Read a trajectory written by :func:`save_trajectory`; ``ValueError`` for foreign or newer files."""
    path = Path(path)
    with open_h5(path) as f:
        check_schema(f, path, TRAJECTORY_SCHEMA, (1, TRAJECTORY_SCHEMA_VERSION), "step trajectory")
        step = np.asarray(f.attrs["step"], dtype=np.float64)
        widths = ((4,),) if int(f.attrs["schema_version"]) == 1 else ((4,), (6,))
        if step.shape not in widths:
            raise ValueError(f"{path}: the step attribute must hold {' or '.join(str(w[0]) for w in widths)} numbers "
                             f"in a version-{int(f.attrs['schema_version'])} file, got shape {step.shape}")
        turning = TURNING_DATASETS if step.shape == (6,) and np.any(step[list(TURNING_YAW_COLUMNS)] != 0.0) else ()
        missing = [name for name in (*TRAJECTORY_DATASETS, *turning) if name not in f]
        if missing:
            raise ValueError(f"{path}: missing dataset(s) {', '.join(missing)}")
        arrays = {name: np.asarray(f[name]) for name in (*TRAJECTORY_DATASETS, *turning)}
        return StepTrajectory(
            step=step,
            ik_iterations=int(f.attrs["ik_iterations"]),
            params=GaitParams(**json.loads(f.attrs["params"])),
            **arrays,
        )
