"""What the stages that walk a robot share: which robot, and the oracle settings completed for it."""

from __future__ import annotations

from pathlib import Path

from pipeline import params as params_mod
from pipeline.oracle.feasibility import robot_oracle
from pipeline.params import OracleParams


def robot_and_oracle(params_path: str | Path | None, robot: str | None = None) -> tuple[str, OracleParams]:
    """(robot, params [oracle]) of a stage: ``robot`` (the ``--robot`` option) or params [robot].name, and the
    oracle settings with that robot's sole patch where they give none. ``ValueError`` for an unknown robot."""
    name = params_mod.robot_params(params_path, name=robot).name
    return name, robot_oracle(params_mod.oracle_params(params_path), name)
