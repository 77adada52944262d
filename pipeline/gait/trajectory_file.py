"""Step trajectory files (``blink.step_trajectory`` version 2): one reader and one writer.

Version 2 adds a turning step's ``left_yaw_planned`` and ``base_yaw`` datasets (written only for turning steps,
whose ``step`` attribute has 6 numbers); version-1 files (steps without yaw) still load.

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
        for name in TURNING_DATASETS:
            if getattr(traj, name) is not None:
                f.create_dataset(name, data=getattr(traj, name), compression="gzip", compression_opts=4)
    return path


def load_trajectory(path: str | Path) -> StepTrajectory:
    """Read a trajectory written by :func:`save_trajectory`; ``ValueError`` for foreign or newer files."""
    path = Path(path)
    with open_h5(path) as f:
        check_schema(f, path, TRAJECTORY_SCHEMA, (1, TRAJECTORY_SCHEMA_VERSION), "step trajectory")
        step = np.asarray(f.attrs["step"], dtype=np.float64)
        turning = TURNING_DATASETS if step.shape == (6,) else ()
        missing = [name for name in (*TRAJECTORY_DATASETS, *turning) if name not in f]
        if missing:
            raise ValueError(f"{path}: missing dataset(s) {', '.join(missing)}")
        if step.shape not in ((4,), (6,)):
            raise ValueError(f"{path}: the step attribute must hold 4 or 6 numbers, got shape {step.shape}")
        arrays = {name: np.asarray(f[name]) for name in (*TRAJECTORY_DATASETS, *turning)}
        return StepTrajectory(
            step=step,
            ik_iterations=int(f.attrs["ik_iterations"]),
            params=GaitParams(**json.loads(f.attrs["params"])),
            **arrays,
        )
