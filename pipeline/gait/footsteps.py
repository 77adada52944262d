"""Footstep timing, ZMP reference and swing-foot trajectory of one step transition (numpy, no robot).

A step x = (x_s, y_s, x_e, y_e): the left (swing) sole starts at (x_s, y_s) and lands at (x_e, y_e), both in the
frame of the right (support) sole, which stays at the origin. A turning step x = (x_s, y_s, theta_s, x_e, y_e,
theta_e) also gives the swing sole's yaw at the start and at the landing (rad, counter-clockwise about z; positive
turns the left toe outwards): the sole turns along the swing by the same minimum-jerk profile as its position, so
its yaw rate and yaw acceleration are zero at lift-off and at touch-down, and the waist's yaw is the mean of the two
soles' yaws at every tick. The ZMP reference runs through the sole frames' origins (the middle of the two soles in
double support), inside the convex hull of the rotated soles. Phases, in order:

    0 REST_START  double support at rest, ZMP at the middle of the initial feet        (initial_rest)
    1 TRANSFER_IN double support, ZMP moves linearly onto the support sole            (double_support)
    2 SWING       single support on the right sole, the left sole travels              (single_support)
    3 TRANSFER_OUT double support, ZMP moves linearly to the middle of the new feet   (double_support)
    4 REST_END    double support, ZMP still, the CoM comes to rest                      (final_rest)
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from pipeline.angles import wrap
from pipeline.params import GaitParams


class Phase(IntEnum):
    """Phase of a control tick (stored per tick in trajectories as int8)."""

    REST_START = 0
    TRANSFER_IN = 1
    SWING = 2
    TRANSFER_OUT = 3
    REST_END = 4


@dataclass(frozen=True)
class StepPlan:
    """Everything planned for one step before any dynamics: per-tick arrays of length n.

    Attributes:
        t: (n,) times, s, t[0] = 0.
        phase: (n,) :class:`Phase` codes (int8).
        zmp_ref: (n, 2) ZMP reference, m.
        left_sole: (n, 3) planned left (swing) sole position, m.
        right_sole: (n, 3) planned right (support) sole position, m (always the origin).
        swing_progress: (n,) 0 before lift-off, 1 after touch-down.
        left_yaw: (n,) planned left (swing) sole yaw, rad (the right sole's is 0); None for a step without yaw.
        base_yaw: (n,) waist yaw, rad: the mean of the two soles' yaws; None for a step without yaw.
    """

    t: np.ndarray
    phase: np.ndarray
    zmp_ref: np.ndarray
    left_sole: np.ndarray
    right_sole: np.ndarray
    swing_progress: np.ndarray
    left_yaw: np.ndarray | None = None
    base_yaw: np.ndarray | None = None

    @property
    def turning(self) -> bool:
        """True when a sole turns or stands turned (some yaw is not 0)."""
        return self.left_yaw is not None


def step_poses(step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The swing sole's start and landing poses (x, y, yaw) (3,) each (m, m, rad) of a step (4,) (yaw 0) or a
    turning step (6,)."""
    step = np.asarray(step, dtype=np.float64)
    if step.shape == (4,):
        return np.array([step[0], step[1], 0.0]), np.array([step[2], step[3], 0.0])
    if step.shape == (6,):
        return step[:3].copy(), step[3:].copy()
    raise ValueError(f"a step has 4 or 6 coordinates, got shape {step.shape}")


def relative_step(support, swing_start, landing, swing: str = "left") -> np.ndarray:
    """The turning step (6,) (x_s, y_s, theta_s, x_e, y_e, theta_e) of world sole poses (x, y, yaw) (3,) each (m, m,
    rad): the swing sole's start and landing seen from the support sole, yaws wrapped to [-pi, pi).

    The model's steps swing the left sole from the right one; a ``swing="right"`` step (the left sole supports) is
    its mirror image (y -> -y, yaw -> -yaw), the robot being left-right symmetric, so one model answers both feet.
    """
    if swing not in ("left", "right"):
        raise ValueError(f"swing must be 'left' or 'right', got {swing!r}")
    poses = np.array([support, swing_start, landing], dtype=np.float64)
    if poses.shape != (3, 3) or not np.all(np.isfinite(poses)):
        raise ValueError("support, swing_start and landing must be finite poses (x, y, yaw)")
    c, s = np.cos(poses[0, 2]), np.sin(poses[0, 2])
    out = np.empty(6)
    for k, pose in enumerate(poses[1:]):
        dx, dy = pose[0] - poses[0, 0], pose[1] - poses[0, 1]
        yaw = wrap(pose[2] - poses[0, 2])
        out[3 * k: 3 * k + 3] = (c * dx + s * dy, -s * dx + c * dy, yaw)
    if swing == "right":
        out[[1, 2, 4, 5]] *= -1.0
    return out


def world_pose(support, relative, swing: str = "left") -> np.ndarray:
    """The world pose (x, y, yaw) (3,) (m, m, rad, yaw wrapped to [-pi, pi)) of a sole pose ``relative`` (3,) seen
    from the ``support`` sole (world pose (3,)): the inverse of :func:`relative_step` for one pose, mirrored
    (y -> -y, yaw -> -yaw) for a ``swing="right"`` step."""
    if swing not in ("left", "right"):
        raise ValueError(f"swing must be 'left' or 'right', got {swing!r}")
    poses = [np.asarray(pose, dtype=np.float64) for pose in (support, relative)]
    if any(pose.shape != (3,) or not np.all(np.isfinite(pose)) for pose in poses):
        raise ValueError("support and relative must be finite poses (x, y, yaw)")
    x, y, yaw = poses[1]
    if swing == "right":
        y, yaw = -y, -yaw
    sx, sy, syaw = poses[0]
    c, s = np.cos(syaw), np.sin(syaw)
    return np.array([sx + c * x - s * y, sy + s * x + c * y, wrap(syaw + yaw)])


def phase_boundaries(params: GaitParams) -> np.ndarray:
    """(6,) start times of the phases and end of the trajectory, s."""
    durations = [params.initial_rest, params.double_support, params.single_support, params.double_support,
                 params.final_rest]
    return np.concatenate([[0.0], np.cumsum(durations)])


def tick_times(params: GaitParams) -> np.ndarray:
    """(n,) control-tick times covering the whole trajectory (the last tick is at the end), s."""
    n = int(round(params.duration / params.control_period)) + 1
    return np.arange(n) * params.control_period


def min_jerk(s: np.ndarray) -> np.ndarray:
    """Quintic 10 s^3 - 15 s^4 + 6 s^5 on [0, 1]: 0 -> 1 with zero velocity and acceleration at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def swing_lift(s: np.ndarray) -> np.ndarray:
    """64 s^3 (1 - s)^3 on [0, 1]: 0 -> 1 (at s = 1/2) -> 0, zero velocity and acceleration at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return 64.0 * (s * (1.0 - s)) ** 3


def plan_step(step: np.ndarray, params: GaitParams) -> StepPlan:
    """Timing, ZMP reference and sole trajectories of the step ``step`` (4,) = (x_s, y_s, x_e, y_e), m, or of the
    turning step (6,) = (x_s, y_s, theta_s, x_e, y_e, theta_e) (yaws in rad). A turning step whose two yaws are 0
    is planned exactly as the step (4,) without them."""
    (x_s, y_s, yaw_s), (x_e, y_e, yaw_e) = step_poses(step)
    t = tick_times(params)
    bounds = phase_boundaries(params)
    # Half-open phase intervals; the very last tick belongs to the last phase. A small tolerance keeps ticks that
    # fall on a boundary in the later phase regardless of rounding.
    phase = (np.searchsorted(bounds[1:-1], t + 1e-9, side="right")).astype(np.int8)

    support = np.zeros(2)
    start_mid = 0.5 * np.array([x_s, y_s])
    end_mid = 0.5 * np.array([x_e, y_e])
    t_in, t_swing, t_out = bounds[1], bounds[2], bounds[3]
    zmp = np.empty((t.size, 2))
    ramp_in = np.clip((t - t_in) / params.double_support, 0.0, 1.0)[:, None]
    ramp_out = np.clip((t - t_out) / params.double_support, 0.0, 1.0)[:, None]
    zmp[:] = start_mid + ramp_in * (support - start_mid)
    after = t >= t_out - 1e-12
    zmp[after] = (support + ramp_out * (end_mid - support))[after]

    progress = np.clip((t - t_swing) / params.single_support, 0.0, 1.0)
    s = min_jerk(progress)
    left = np.empty((t.size, 3))
    left[:, 0] = x_s + s * (x_e - x_s)
    left[:, 1] = y_s + s * (y_e - y_s)
    left[:, 2] = params.swing_height * swing_lift(progress)
    right = np.zeros((t.size, 3))
    left_yaw = base_yaw = None
    if yaw_s != 0.0 or yaw_e != 0.0:
        left_yaw = yaw_s + s * (yaw_e - yaw_s)
        base_yaw = 0.5 * left_yaw  # the mean of the two soles' yaws, the right sole's being 0
    return StepPlan(t=t, phase=phase, zmp_ref=zmp, left_sole=left, right_sole=right, swing_progress=progress,
                    left_yaw=left_yaw, base_yaw=base_yaw)
