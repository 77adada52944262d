"""The gait generator gg: x -> gamma. Walk one step transition on the real Talos model.

``walk_step`` plans the ZMP reference and the sole trajectories (:mod:`pipeline.gait.footsteps`), runs Kajita's
preview control of the cart-table model (:mod:`pipeline.gait.preview_control`) to get the CoM at constant height,
then solves the whole-body IK at every control tick (:mod:`pipeline.robot.kinematics`):

* the waist (base_link) is upright: roll = pitch = 0, imposed exactly, and yaw = 0, or for a turning step the mean
  of the two soles' yaws (:func:`pipeline.gait.footsteps.plan_step`);
* both soles are placed by the closed-form 6-joint leg IK (flat, at their planned yaw), exact to machine precision
  when reachable, or for legs outside it (Unitree G1) by the numeric leg IK of :mod:`pipeline.robot.leg_numeric`;
* the whole-body CoM of the reduced Talos model (upper body locked at q0) follows the planned CoM
  (``com_tracking='com'``): the waist position is corrected with a Newton iteration on the CoM error, vectorised
  over all ticks, until the largest CoM error is below ``ik_tolerance``; or, with ``com_tracking='waist'``, the
  waist is held at its reference-posture offset from the planned CoM (the paper's waist-CoM constraint) and the
  CoM deviation is reported. With closed-form legs the whole trajectory is corrected until its worst tick converges
  (the published models' f, bit for bit). A numeric leg IK costs microseconds per tick and re-solve, so its legs
  go tick after tick in one compiled pass (:meth:`pipeline.robot.kinematics.LegSolver.track_com`): each tick starts
  from the previous ticks' legs and base offset, extrapolated, and is corrected until its own CoM error is below
  ``ik_tolerance``. Both end with every tick within ``ik_tolerance``, or report the residual.

The result is a pure function of (step, params): one configuration of steps gives one and only one gamma.
A placement the legs cannot reach is not an error: the knee is clamped, the trajectory is still produced and
its per-tick IK residual says how far the sole misses its target.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from pipeline import validation
from pipeline.gait import footsteps
from pipeline.gait.footsteps import StepPlan, plan_step
from pipeline.gait.preview_control import PreviewGains, preview_control_gains, simulate_preview_control
from pipeline.params import GaitParams
from pipeline.robot import kinematics
from pipeline.robot.model import RobotModel, load_robot
from pipeline.timing import timed


@dataclass(frozen=True)
class StepTrajectory:
    """One walked step transition, sampled at every control tick (n ticks).

    World frame = right (support) sole frame, z up. Configurations are in the reduced Talos model's order:
    q = (base position (3) m, base quaternion x y z w (4), left leg 1..6, right leg 1..6 (rad)), nq = 19.

    Attributes:
        step: (4,) the step (x_s, y_s, x_e, y_e), m, or (6,) the turning step (x_s, y_s, theta_s, x_e, y_e,
            theta_e), m and rad.
        t: (n,) times, s.
        phase: (n,) :class:`pipeline.gait.footsteps.Phase` codes.
        q: (n, nq) joint trajectory.
        zmp_ref: (n, 2) ZMP reference, m.
        zmp_planned: (n, 2) cart-table ZMP of the preview-control CoM, m.
        com_planned: (n, 3) planned CoM (preview control, constant height), m.
        com_velocity_planned, com_acceleration_planned: (n, 3), m/s and m/s^2.
        com: (n, 3) whole-body CoM of q, m.
        left_sole_planned, right_sole_planned: (n, 3) planned sole positions, m (orientations: identity, or for a
            turning step the left sole turned by ``left_yaw_planned``).
        left_sole, right_sole: (n, 3) sole positions reached by q (forward kinematics), m.
        sole_position_error: (n, 2) left/right sole position error, m.
        sole_orientation_error: (n, 2) left/right sole orientation error from the planned orientation, rad.
        com_error: (n,) |com - com_planned|, m.
        overreach: (n, 2) left/right hip-ankle distance outside the leg's reach, m (0 when reachable).
        ik_residual: (n,) max of the sole errors (m and rad) and, in 'com' tracking, the CoM error (m).
        ik_iterations: CoM corrections used (0 in 'waist' tracking): whole-trajectory passes with closed-form
            legs; with numeric legs, which are corrected tick by tick, the most any tick took (``ik_max_iterations``
            caps each tick).
        params: the gait parameters used.
        left_yaw_planned: (n,) planned left sole yaw, rad, of a turning step (None: 0 throughout).
        base_yaw: (n,) waist yaw, rad, of a turning step (None: 0 throughout).
    """

    step: np.ndarray
    t: np.ndarray
    phase: np.ndarray
    q: np.ndarray
    zmp_ref: np.ndarray
    zmp_planned: np.ndarray
    com_planned: np.ndarray
    com_velocity_planned: np.ndarray
    com_acceleration_planned: np.ndarray
    com: np.ndarray
    left_sole_planned: np.ndarray
    right_sole_planned: np.ndarray
    left_sole: np.ndarray
    right_sole: np.ndarray
    sole_position_error: np.ndarray
    sole_orientation_error: np.ndarray
    com_error: np.ndarray
    overreach: np.ndarray
    ik_residual: np.ndarray
    ik_iterations: int
    params: GaitParams
    left_yaw_planned: np.ndarray | None = None
    base_yaw: np.ndarray | None = None
    kinematics: kinematics.BatchKinematics | None = field(default=None, repr=False, compare=False)
    """Joint placements of ``q`` computed on the way (not stored in files; None: compute them again)."""

    @property
    def swing_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """The swing sole's start and landing poses (x, y, yaw) (3,) each, m, m, rad (yaw 0 without yaws)."""
        return footsteps.step_poses(self.step)

    @property
    def duration(self) -> float:
        """Trajectory duration, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def max_zmp_tracking_error(self) -> float:
        """Largest distance between the cart-table ZMP and its reference, m."""
        return float(np.max(np.linalg.norm(self.zmp_planned - self.zmp_ref, axis=1)))

    @property
    def max_ik_residual(self) -> float:
        """Largest IK residual over the trajectory (m or rad)."""
        return float(np.max(self.ik_residual))

    @property
    def ik_converged(self) -> bool:
        """True when every tick met the IK tolerance (the placement is reachable)."""
        return bool(self.max_ik_residual <= self.params.ik_tolerance)

    def summary(self) -> dict:
        """Short JSON-able summary: duration, tracking error, IK residuals, final sole positions."""
        return {
            "step": self.step.tolist(),
            "duration_s": self.duration,
            "ticks": int(self.t.size),
            "max_zmp_tracking_error_m": self.max_zmp_tracking_error,
            "max_ik_residual": self.max_ik_residual,
            "ik_converged": self.ik_converged,
            "ik_iterations": self.ik_iterations,
            "max_com_error_m": float(self.com_error.max()),
            "max_sole_position_error_m": float(self.sole_position_error.max()),
            "max_sole_orientation_error_rad": float(self.sole_orientation_error.max()),
            "max_overreach_m": float(self.overreach.max()),
            "final_left_sole_m": self.left_sole[-1].tolist(),
            **({"final_left_sole_yaw_planned_rad": float(self.left_yaw_planned[-1])}
               if self.left_yaw_planned is not None else {}),
            "final_right_sole_m": self.right_sole[-1].tolist(),
            "final_com_m": self.com[-1].tolist(),
            "final_com_speed_m_s": float(np.linalg.norm(self.com_velocity_planned[-1])),
        }


@functools.lru_cache(maxsize=8)
def _gains(control_period: float, com_height: float, q: float, r: float, horizon: float) -> PreviewGains:
    return preview_control_gains(control_period, com_height, q, r, horizon)


@functools.lru_cache(maxsize=4)
def _com_base_jacobian(robot_name: str) -> np.ndarray:
    """(3, 3) d(CoM)/d(base position) with both soles fixed, at the reference posture (central differences)."""
    robot = load_robot(robot_name)
    q_ref = robot.reference_configuration()
    kin = kinematics.forward_kinematics(robot.model, q_ref[None])
    soles = [kinematics.frame_placement(robot.model, kin, f) for f in (robot.left_sole_frame, robot.right_sole_frame)]
    h = 1e-4
    jac = np.empty((3, 3))
    for axis in range(3):
        delta = np.zeros(3)
        delta[axis] = h
        base = q_ref[None, :3] + np.stack([delta, -delta])
        q = _solve_legs(robot, base, np.repeat(soles[0][1], 2, 0), np.repeat(soles[1][1], 2, 0))[0]
        com = kinematics.center_of_mass(robot.model, kinematics.forward_kinematics(robot.model, q))
        jac[:, axis] = (com[0] - com[1]) / (2 * h)
    return jac


def _leg_solver(robot: RobotModel) -> kinematics.LegSolver:
    """Both-leg IK + CoM of ``robot`` with an upright base at the template quaternion (new buffers each call); a
    numeric leg IK starts from the reference posture's legs (its knee branch)."""
    template = np.zeros(robot.nq)
    template[3:7] = (0.0, 0.0, 0.0, 1.0)
    for leg in (robot.left, robot.right):
        template[leg.q_index] = robot.q_ref[leg.q_index]
    return kinematics.LegSolver(robot.model, robot.left, robot.right, template)


def _upright(n: int) -> np.ndarray:
    """(n, 3, 3) identity rotations: upright waist, flat soles."""
    return np.ascontiguousarray(np.broadcast_to(np.eye(3), (n, 3, 3)))


def _solve_legs(robot: RobotModel, base: np.ndarray, left_sole: np.ndarray, right_sole: np.ndarray):
    """Configurations (n, nq) with an upright base at ``base`` (n, 3) and both soles flat at the targets."""
    flat = _upright(base.shape[0])
    solver = _leg_solver(robot)
    sol = solver.solve(base, flat, left_sole, flat, right_sole, flat)
    return solver.configurations(), sol.overreach


def walk_step(
    step, params: GaitParams | None = None, robot: str = "talos", timings: dict[str, float] | None = None
) -> StepTrajectory:
    """Generate the whole-body trajectory of one step transition.

    Args:
        step: (4,) (x_s, y_s, x_e, y_e), m: left sole start and landing in the right (support) sole frame; or (6,)
            (x_s, y_s, theta_s, x_e, y_e, theta_e) with the left sole's yaws, rad (a turning step; with both yaws
            0, the same trajectory as the step (4,)).
        params: gait parameters; defaults to :class:`GaitParams()`.
        robot: robot name (``'talos'``).
        timings: if a dict is given, wall time per part (plan, preview_control, leg_ik, kinematics, residuals)
            is added to it, in s (used by ``benchmarks/bench_gait.py``).

    Returns:
        The :class:`StepTrajectory`; an unreachable placement is reported through ``ik_residual`` and
        ``overreach``, never raised.

    Raises:
        ValueError: ``step`` does not have exactly 4 (or 6) finite coordinates.
    """
    steps = validation.as_steps(step, turning=True)
    if steps.shape[0] != 1:
        raise ValueError(f"walk_step walks one step; got {steps.shape[0]} (call it once per step)")
    step_arr = steps[0]
    params = params or GaitParams()
    model = load_robot(robot)
    height = params.com_height if params.com_height is not None else model.com_height
    with timed(timings, "plan"):
        plan: StepPlan = plan_step(step_arr, params)
    with timed(timings, "preview_control"):
        gains = _gains(params.control_period, height, params.preview_q, params.preview_r, params.preview_horizon)
        cart = simulate_preview_control(gains, plan.zmp_ref)
    n = plan.t.size
    com_plan = np.empty((n, 3))
    com_plan[:, :2] = cart.com[:, 0, :]
    com_plan[:, 2] = height
    com_vel = np.zeros((n, 3))
    com_vel[:, :2] = cart.com[:, 1, :]
    com_acc = np.zeros((n, 3))
    com_acc[:, :2] = cart.com[:, 2, :]

    iterations = 0
    jac_inv = np.linalg.inv(_com_base_jacobian(robot)) if params.com_tracking == "com" else None
    solver, flat = _leg_solver(model), _upright(n)
    tick_by_tick = jac_inv is not None and not (model.left.closed_form and model.right.closed_form)
    base_rot, left_rot, base_quat = flat, flat, None
    if plan.turning:
        # The waist turned by base_yaw: its quaternion (x, y, z, w) and the rotation FK makes of it, bit for bit.
        base_quat = np.zeros((n, 4))
        base_quat[:, 2], base_quat[:, 3] = np.sin(0.5 * plan.base_yaw), np.cos(0.5 * plan.base_yaw)
        base_rot = kinematics.quat_to_rot(base_quat)
        left_rot = kinematics.rot_z(plan.left_yaw)
        base = com_plan - base_rot @ model.base_to_com
    else:
        base = com_plan - model.base_to_com
    if tick_by_tick:  # numeric legs
        with timed(timings, "leg IK + CoM"):
            sol, base, corrections = solver.track_com(base, base_rot, plan.left_sole, left_rot, plan.right_sole, flat,
                                                      base_quat, com_plan, jac_inv, params.ik_tolerance,
                                                      params.ik_max_iterations)
        overreach, kin, com = sol.overreach, sol.kinematics, sol.com
        com_error = np.linalg.norm(com_plan - com, axis=1)
        iterations = int(corrections.max())
    else:
        while True:
            with timed(timings, "leg IK + CoM"):
                sol = solver.solve(base, base_rot, plan.left_sole, left_rot, plan.right_sole, flat, base_quat)
            overreach, kin, com = sol.overreach, sol.kinematics, sol.com
            com_err_vec = com_plan - com
            com_error = np.linalg.norm(com_err_vec, axis=1)
            if jac_inv is None or iterations >= params.ik_max_iterations:
                break
            if com_error.max() <= params.ik_tolerance:  # the same measure as the reported residual
                break
            if plan.turning:  # the robot turned by the waist's yaw: its Jacobian is R J R^T, the inverse R J^-1 R^T
                local = np.einsum("nji,nj->ni", base_rot, com_err_vec)
                base = base + np.einsum("nij,nj->ni", base_rot, local @ jac_inv.T)
            else:
                base = base + com_err_vec @ jac_inv.T
            iterations += 1
    q = solver.configurations()

    with timed(timings, "residuals"):
        sole_pos_err = np.empty((n, 2))
        sole_rot_err = np.empty((n, 2))
        reached = []
        soles = ((model.left_sole_frame, plan.left_sole, left_rot if plan.turning else None),
                 (model.right_sole_frame, plan.right_sole, None))
        for col, (frame, target, target_rot) in enumerate(soles):
            pos, sole_pos_err[:, col], sole_rot_err[:, col] = kinematics.frame_errors(model.model, kin, frame, target,
                                                                                      target_rot)
            reached.append(pos)
        residual = np.maximum(sole_pos_err.max(axis=1), sole_rot_err.max(axis=1))
        if params.com_tracking == "com":
            residual = np.maximum(residual, com_error)
    return StepTrajectory(
        step=step_arr.copy(),
        t=plan.t,
        phase=plan.phase,
        q=q,
        zmp_ref=plan.zmp_ref,
        zmp_planned=cart.zmp,
        com_planned=com_plan,
        com_velocity_planned=com_vel,
        com_acceleration_planned=com_acc,
        com=com,
        left_sole_planned=plan.left_sole,
        right_sole_planned=plan.right_sole,
        left_sole=reached[0],
        right_sole=reached[1],
        sole_position_error=sole_pos_err,
        sole_orientation_error=sole_rot_err,
        com_error=com_error,
        overreach=overreach,
        ik_residual=residual,
        ik_iterations=iterations,
        params=params,
        left_yaw_planned=plan.left_yaw,
        base_yaw=plan.base_yaw,
        kinematics=kin,
    )
