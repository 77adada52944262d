"""The feasibility oracle f: walk a step for real and measure how far the trajectory stays from its constraints.

For a step x, ``walk_step`` gives gamma (every 5 ms tick); then, at every tick:

* ``joint_position``: rad to the URDF position limits of the 12 leg joints;
* ``joint_velocity``: rad/s to the URDF velocity limits (central finite differences of q);
* ``collision``: signed distance, m, between the convex hulls of the leg links (and waist vs lower legs), coal;
* ``zmp_support``: signed distance, m, of the multi-body ZMP (Pinocchio RNEA with q, qdot, qddot) to the edges of
  the support polygon (right sole in single support, convex hull of both soles in double support, the swing sole
  turned by its yaw in a turning step);
* ``zmp_max_deviation`` / ``zmp_rms_deviation``: allowed minus actual max / RMS distance, m, between the
  multi-body ZMP and the ZMP reference, as in the 2010 HRP-2 study;
* ``reach``: m by which every hip-ankle distance the IK was asked for stays within the leg's reach (negative
  when the placement is unreachable; also negative, -residual, when the IK did not converge).

Each term is normalised, t_i = (worst margin_i - safety_i) / scale_i (:class:`pipeline.params.OracleParams`),
and f = min_i t_i: f > 0 feasible. Every term, its worst tick and the limiting term are kept.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field

import numba
import numpy as np

from pipeline import validation
from pipeline.gait.footsteps import Phase, step_poses
from pipeline.gait.walk import StepTrajectory, walk_step
from pipeline.oracle import dynamics
from pipeline.oracle.collision import collision_checker
from pipeline.params import TERM_NAMES, GaitParams, OracleParams
from pipeline.robot import kinematics
from pipeline.robot.leg_numeric import KNEE
from pipeline.robot.model import RobotModel, load_robot
from pipeline.timing import timed

log = logging.getLogger(__name__)

STATUS_OK = 0
STATUS_ERROR = 1
ERROR_F = -1.0
"""f recorded for a step whose evaluation raised (status STATUS_ERROR): infeasible, and visibly so."""
F_VERSION = 1
"""Version of the definition of f (its terms, scales, safety handling and integration). Bump it with any change that
alters f's values: it is part of every samples file's identity and of every tree's, so samples of two definitions
are never mixed (files written before it was recorded were made by version 1)."""
NO_TICK = -1
TERM_FLOOR = -1e6
"""The lowest value of a normalised term: a term whose margin is NaN or -inf (a multi-body ZMP that broke down when
the IK could not follow, 2 of Romeo's first 5 000 uniform samples) is this, so f stays finite for the tree and the
models. F_VERSION stays 1: of 540 000 Talos samples (the large and yaw presets' trees and test sets, 100 000 uniform
4-D steps) none was non-finite and the lowest was -55.5."""


@dataclass(frozen=True)
class FeasibilityBatch:
    """f and all its terms for n steps. Arrays are aligned on the steps.

    Attributes:
        x: (n, 4) steps, m, or (n, 6) turning steps (m and rad).
        f: (n,) feasibility value (> 0 feasible), dimensionless.
        terms: (n, 7) normalised terms, in the order of :data:`TERM_NAMES`; f = terms.min(axis=1).
        margins: (n, 7) worst raw margins (rad, rad/s, m, m, m, m, m).
        ticks: (n, 7) control tick of each worst margin (-1 for the RMS term and on errors).
        limiting: (n,) index of the smallest term.
        ik_residual: (n,) largest IK residual (m or rad).
        status: (n,) 0 evaluated, 1 the evaluation raised (f = -1, message in ``messages``).
        messages: one string per step ('' when evaluated).
    """

    x: np.ndarray
    f: np.ndarray
    terms: np.ndarray
    margins: np.ndarray
    ticks: np.ndarray
    limiting: np.ndarray
    ik_residual: np.ndarray
    status: np.ndarray
    messages: list[str] = field(default_factory=list)

    term_names = TERM_NAMES

    def __len__(self) -> int:
        return int(self.f.size)

    @property
    def feasible(self) -> np.ndarray:
        """(n,) bool, f > 0."""
        return self.f > 0.0

    def row(self, i: int) -> dict:
        """Step ``i`` as a JSON-able dict (used by ``blink f --json``)."""
        return {
            "step": self.x[i].tolist(),
            "f": float(self.f[i]),
            "feasible": bool(self.f[i] > 0),
            "limiting_term": TERM_NAMES[int(self.limiting[i])] if self.status[i] == STATUS_OK else "error",
            "terms": {name: float(v) for name, v in zip(TERM_NAMES, self.terms[i])},
            "margins": {name: float(v) for name, v in zip(TERM_NAMES, self.margins[i])},
            "worst_ticks": {name: int(v) for name, v in zip(TERM_NAMES, self.ticks[i])},
            "ik_residual": float(self.ik_residual[i]),
            "status": "ok" if self.status[i] == STATUS_OK else "error",
            "message": self.messages[i] if self.messages else "",
        }

    @staticmethod
    def concatenate(batches: list[FeasibilityBatch]) -> FeasibilityBatch:
        """One batch from several, in order."""
        cat = {name: np.concatenate([getattr(b, name) for b in batches]) for name in
               ("x", "f", "terms", "margins", "ticks", "limiting", "ik_residual", "status")}
        return FeasibilityBatch(messages=[m for b in batches for m in b.messages], **cat)


def _worst(values: np.ndarray) -> tuple[float, int]:
    """Smallest value and its index, NaN counted as -inf."""
    clean = np.where(np.isnan(values), -np.inf, values)
    k = int(np.argmin(clean))
    return float(clean[k]), k


def _worst_band(values: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[float, int]:
    """Smallest min(values - lower, upper - values) over (n, m) ``values`` and its row, NaN counted as -inf
    (= :func:`_worst` of the per-row minima, without the (n, m) temporaries)."""
    worst, tick = _worst_band_kernel(values, np.asarray(lower, np.float64), np.asarray(upper, np.float64))
    return float(worst), int(tick)


@numba.njit(cache=True)
def _worst_band_kernel(values, lower, upper):  # pragma: no cover - compiled
    worst, tick = np.inf, 0
    for k in range(values.shape[0]):
        row = np.inf
        for j in range(values.shape[1]):
            x = values[k, j]
            below, above = x - lower[j], upper[j] - x
            if np.isnan(below) or np.isnan(above):  # a NaN value, or inf - inf against an infinite limit
                row = -np.inf
                break
            m = min(below, above)
            if m < row:
                row = m
        if row < worst or k == 0:
            worst, tick = row, k
    return worst, tick


def robot_oracle(oracle: OracleParams, robot: str = "talos") -> OracleParams:
    """``oracle`` with the robot description's sole patch where it gives none (``sole_x`` / ``sole_y`` None).

    ``ValueError`` if a leg joint's velocity limit is not above ``joint_velocity_safety``: no step could ever be
    feasible (Romeo's hip yaw, 0.32 rad/s, against the default 0.5 rad/s; its preset lowers the safety)."""
    model = load_robot(robot)
    speed = model.model.velocityLimit[6:]
    slow = int(np.argmin(speed))
    if speed[slow] <= oracle.joint_velocity_safety:
        joint = model.model.names[2 + slow]
        raise ValueError(f"{model.name}'s {joint} is limited to {speed[slow]:.3g} rad/s, not above [oracle]."
                         f"joint_velocity_safety {oracle.joint_velocity_safety:g} rad/s: no step could be feasible "
                         f"(use the robot's preset, presets/{model.name}.yaml, or lower the safety)")
    if oracle.sole_x is not None and oracle.sole_y is not None:
        return oracle
    return dataclasses.replace(oracle, sole_x=oracle.sole_x or model.sole_x, sole_y=oracle.sole_y or model.sole_y)


def support_polygon_margin(traj: StepTrajectory, zmp: np.ndarray, oracle: OracleParams,
                           robot: str = "talos") -> np.ndarray:
    """(n,) signed distance, m, of ``zmp`` (n, 2) to the support polygon of each tick (> 0 inside); the soles are
    ``oracle``'s patch, or ``robot``'s if it gives none."""
    oracle = robot_oracle(oracle, robot)
    right = dynamics.sole_corners(np.zeros(2), oracle.sole_x, oracle.sole_y)
    start_pose, end_pose = step_poses(traj.step)  # (x, y, yaw): the swing sole turned in a turning step
    start = dynamics.sole_corners(start_pose[:2], oracle.sole_x, oracle.sole_y, start_pose[2])
    end = dynamics.sole_corners(end_pose[:2], oracle.sole_x, oracle.sole_y, end_pose[2])
    out = np.empty(zmp.shape[0])
    groups = (
        (traj.phase <= Phase.TRANSFER_IN, np.vstack([right, start])),
        (traj.phase == Phase.SWING, right),
        (traj.phase >= Phase.TRANSFER_OUT, np.vstack([right, end])),
    )
    for mask, corners in groups:
        out[mask] = dynamics.signed_distance_to_polygon(zmp[mask], dynamics.convex_polygon(corners))
    return out


def reach_margin(traj: StepTrajectory, robot: RobotModel) -> np.ndarray:
    """(n,) m by which both hip-ankle distances asked of the IK stay inside [|thigh - shank|, thigh + shank].

    A leg outside the closed form (its hip axes do not meet) has no hip centre: its margin is the same function of
    its knee angle kappa, with the leg's thigh a and shank b (its first-to-fourth and fourth-to-fifth joint origins
    at zero angles): d = sqrt(a^2 + b^2 + 2 a b cos kappa), min(a + b - d, d - |a - b|), 0 with the knee straight
    (where its numeric IK stops a target out of reach) or folded.
    """
    q = np.ascontiguousarray(traj.q)
    base_rot = kinematics.quat_to_rot(q[:, 3:7])
    out = np.full(traj.t.size, np.inf)
    for leg, sole in ((robot.left, traj.left_sole_planned), (robot.right, traj.right_sole_planned)):
        if leg.closed_form:
            _reach_margin(q, base_rot, np.ascontiguousarray(sole, dtype=np.float64), np.asarray(leg.hip, np.float64),
                          float(leg.ankle_to_sole), float(leg.thigh), float(leg.shank), out)
            continue
        a, b = leg.thigh, leg.shank
        d = np.sqrt(np.maximum(a * a + b * b + 2 * a * b * np.cos(q[:, leg.q_index[KNEE]]), 0.0))
        np.minimum(out, np.minimum(a + b - d, d - abs(a - b)), out=out)
    return out


@numba.njit(cache=True)
def _reach_margin(q, base_rot, sole, hip_offset, ankle_to_sole, thigh, shank, out):  # pragma: no cover - compiled
    """out = min(out, reach margin of one leg): hip = p_base + R_base hip_offset, ankle = sole + (0, 0, offset)
    (flat soles)."""
    for k in range(q.shape[0]):
        sq = 0.0
        for a in range(3):
            hip = q[k, a] + base_rot[k, a, 0] * hip_offset[0] + base_rot[k, a, 1] * hip_offset[1] \
                + base_rot[k, a, 2] * hip_offset[2]
            ankle = sole[k, a] + (ankle_to_sole if a == 2 else 0.0)
            sq += (hip - ankle) ** 2
        dist = np.sqrt(sq)
        margin = min(thigh + shank - dist, dist - abs(thigh - shank))
        if margin < out[k]:
            out[k] = margin


def evaluate_trajectory(traj: StepTrajectory, oracle: OracleParams, robot_name: str = "talos",
                        timings: dict[str, float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Raw worst margins (7,), their ticks (7,) and the normalised terms (7,) of one walked step.

    ``timings``: if a dict is given, wall time per part is added to it, s (``benchmarks/bench_f.py``).
    """
    robot = load_robot(robot_name)
    oracle = robot_oracle(oracle, robot_name)
    model = robot.model
    dt = traj.params.control_period
    margins = np.empty(len(TERM_NAMES))
    ticks = np.full(len(TERM_NAMES), NO_TICK, dtype=np.int64)

    with timed(timings, "joint limits"):
        lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
        margins[0], ticks[0] = _worst_band(traj.q[:, 7:], lo, hi)
        v, a = dynamics.finite_difference_derivatives(traj.q, dt)
        speed = model.velocityLimit[6:]
        margins[1], ticks[1] = _worst_band(v[:, 6:], -speed, speed)

    with timed(timings, "collision"):
        kin = traj.kinematics if traj.kinematics is not None else kinematics.forward_kinematics(model, traj.q)
        distance, tick, _, _ = collision_checker(robot_name).min_distance(kin, oracle.collision_tolerance)
        margins[2], ticks[2] = distance, tick

    with timed(timings, "multi-body ZMP"):
        zmp, _ = dynamics.multibody_zmp(model, traj.q, v, a)
        margins[3], ticks[3] = _worst(support_polygon_margin(traj, zmp, oracle, robot_name))
        deviation = np.linalg.norm(zmp - traj.zmp_ref, axis=1)
        deviation = np.where(np.isnan(deviation), np.inf, deviation)
        worst_dev = int(np.argmax(deviation))
        margins[4], ticks[4] = oracle.zmp_max_deviation - deviation[worst_dev], worst_dev
        margins[5] = oracle.zmp_rms_deviation - float(np.sqrt(np.mean(deviation**2)))

    with timed(timings, "reach"):
        reach = reach_margin(traj, robot)
        margins[6], ticks[6] = _worst(reach)
    if not traj.ik_converged:
        residual_tick = int(np.argmax(traj.ik_residual))
        if -traj.max_ik_residual < margins[6]:
            margins[6], ticks[6] = -traj.max_ik_residual, residual_tick

    safety, scale = oracle.safety_and_scale()
    terms = (margins - safety) / scale
    terms = np.where(np.isnan(terms), TERM_FLOOR, np.maximum(terms, TERM_FLOOR))
    return margins, ticks, terms


def evaluate(
    steps,
    gait: GaitParams | None = None,
    oracle: OracleParams | None = None,
    robot: str = "talos",
    timings: dict[str, float] | None = None,
) -> FeasibilityBatch:
    """Evaluate f for steps (n, 4) = (x_s, y_s, x_e, y_e), m, in the support-sole frame, or turning steps (n, 6) =
    (x_s, y_s, theta_s, x_e, y_e, theta_e) (yaws in rad; both 0: the f of the step without them, to the bit).

    An exception inside one evaluation (IK, NaN, coal) does not propagate: that step gets status 1, f = -1 and
    the message, and is logged. Bad input (wrong shape, non-finite) raises ``ValueError``. ``timings``: if a dict
    is given, wall time per part of the gait and of the oracle is added to it, s.
    """
    x = validation.as_steps(steps, turning=True)
    gait = gait or GaitParams()
    oracle = robot_oracle(oracle or OracleParams(), robot)  # unknown robot: ValueError now, not one per step
    n, k = x.shape[0], len(TERM_NAMES)
    out = dict(
        f=np.empty(n), terms=np.empty((n, k)), margins=np.empty((n, k)), ticks=np.full((n, k), NO_TICK, dtype=np.int64),
        limiting=np.zeros(n, dtype=np.int8), ik_residual=np.empty(n), status=np.zeros(n, dtype=np.int8),
    )
    messages = [""] * n
    for i in range(n):
        try:
            traj = walk_step(x[i], gait, robot, timings=timings)  # parts of the gait and of the oracle
            margins, ticks, terms = evaluate_trajectory(traj, oracle, robot, timings)
        except Exception as exc:  # noqa: BLE001 - one bad sample must never kill a sampling run
            log.warning("f(%s) failed: %s: %s", x[i].tolist(), type(exc).__name__, exc)
            out["f"][i], out["status"][i] = ERROR_F, STATUS_ERROR
            out["terms"][i] = out["margins"][i] = np.nan
            out["ik_residual"][i] = np.nan
            messages[i] = f"{type(exc).__name__}: {exc}"
            continue
        out["margins"][i], out["ticks"][i], out["terms"][i] = margins, ticks, terms
        out["limiting"][i] = int(np.argmin(terms))
        out["f"][i] = float(terms.min())
        out["ik_residual"][i] = traj.max_ik_residual
    return FeasibilityBatch(x=x, messages=messages, **out)
