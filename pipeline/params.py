"""Typed, validated parameters, read from ``params.yaml``.

Each section of ``params.yaml`` maps to one frozen dataclass. ``from_mapping`` validates every field and rejects
unknown keys, so a typo in ``params.yaml`` is a one-line error rather than a silently ignored setting.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping, TypeVar

import yaml

from pipeline import validation

T = TypeVar("T")

DEFAULT_PARAMS_PATH = Path("params.yaml")


@dataclass(frozen=True)
class GaitParams:
    """Timing, swing shape and controller settings of the gait generator (SI units).

    Defaults follow the HRP-2 pattern generator of this line of work (Kajita et al. 2003 preview control as in
    Stasse et al. 2008): 5 ms control period, 1.6 s preview, 0.78 s single support, 0.1 s double-support ZMP
    transfers, 7 cm swing apex, Q = 1 and R = 1e-6 (hrpsys-base).
    """

    control_period: float = 0.005
    """Control period T of the preview controller and of the joint trajectory, s."""
    preview_horizon: float = 1.6
    """Length of the ZMP preview window, s."""
    initial_rest: float = 1.2
    """Time at rest in double support, ZMP at the middle of the initial feet, before the first transfer, s.
    Lets the preview controller anticipate the first transfer from a state at rest: with 1.2 s the start-up
    ZMP transient (2.1 mm) stays below the transfer errors (3.3 mm max); with 0.8 s it is 10 mm."""
    double_support: float = 0.1
    """Duration of each double-support ZMP transfer (onto the support sole; onto the new mid-feet point), s."""
    single_support: float = 0.78
    """Duration of the swing (single support on the right foot), s."""
    final_rest: float = 1.2
    """Time in the final double support after the last transfer, s. With 1.2 s the CoM ends within 1 mm and
    3.3 mm/s of the middle of the feet (1.6 s: 0.26 mm, 0.9 mm/s, at 40 % more ticks)."""
    swing_height: float = 0.07
    """Apex height of the swing sole above the ground, m."""
    preview_q: float = 1.0
    """Weight on the ZMP tracking error in the preview-control cost, 1/m^2."""
    preview_r: float = 1e-6
    """Weight on the jerk increment in the preview-control cost, s^6/m^2."""
    com_height: float | None = None
    """Constant CoM height above the soles, m; None takes the robot's reference-posture CoM height."""
    com_tracking: str = "com"
    """'com': the whole-body CoM follows the planned CoM (waist position corrected until it does);
    'waist': the waist is held at its reference-posture offset from the planned CoM (paper's waist-CoM
    constraint), and the whole-body CoM deviation from the plan is reported."""
    ik_tolerance: float = 1e-6
    """Convergence tolerance of the CoM correction, m (the leg IK itself is closed-form)."""
    ik_max_iterations: int = 20
    """Iteration cap of the CoM correction; a trajectory that has not converged reports its residual."""

    def __post_init__(self) -> None:
        for name in ("control_period", "preview_horizon", "single_support", "double_support", "preview_q",
                     "preview_r", "ik_tolerance"):
            validation.positive(name, getattr(self, name))
        for name in ("initial_rest", "final_rest", "swing_height"):
            validation.non_negative(name, getattr(self, name))
        if self.com_height is not None:
            validation.positive("com_height", self.com_height)
        validation.positive_int("ik_max_iterations", self.ik_max_iterations)
        if self.com_tracking not in ("com", "waist"):
            raise ValueError(f"com_tracking must be 'com' or 'waist', got {self.com_tracking!r}")
        if self.preview_horizon < self.control_period:
            raise ValueError("preview_horizon must be at least one control_period")

    @property
    def duration(self) -> float:
        """Total duration of one step trajectory, s."""
        return self.initial_rest + 2 * self.double_support + self.single_support + self.final_rest


def from_mapping(cls: type[T], data: Mapping[str, Any] | None, section: str) -> T:
    """Build dataclass ``cls`` from ``data``, rejecting unknown keys with a one-line ``ValueError``."""
    data = dict(data or {})
    known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"params.yaml [{section}]: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
    try:
        return cls(**data)
    except TypeError as exc:
        raise ValueError(f"params.yaml [{section}]: {exc}") from None
    except ValueError as exc:
        raise ValueError(f"params.yaml [{section}]: {exc}") from None


def load_yaml(path: str | Path = DEFAULT_PARAMS_PATH) -> dict[str, Any]:
    """Read a params file as a dict; a missing file gives an empty dict (all defaults)."""
    path = Path(path)
    if not path.exists():
        return {}
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of sections, got {type(data).__name__}")
    return data


def gait_params(path: str | Path = DEFAULT_PARAMS_PATH) -> GaitParams:
    """The ``gait`` section of ``path`` as :class:`GaitParams`."""
    return from_mapping(GaitParams, load_yaml(path).get("gait"), "gait")


def as_dict(params: Any) -> dict[str, Any]:
    """A dataclass of params as a plain dict (for JSON and HDF5 attributes)."""
    return dataclasses.asdict(params)
