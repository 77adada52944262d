"""Reference whole-body IK: damped Gauss-Newton on Pinocchio Jacobians, one tick at a time.

Solves the same square problem as :func:`pipeline.gait.walk.walk_step` (18 equations, 18 unknowns: left sole pose 6,
right sole pose 6, waist orientation 3, CoM position 3) by the textbook route. It is ~10x slower than the
closed-form leg IK + vectorised CoM correction and is kept as an independent cross-check (tests) and as the
baseline of ``benchmarks/bench_gait.py``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pipeline.robot.model import RobotModel


def solve_tick(
    robot: RobotModel,
    q_init: np.ndarray,
    left_sole: np.ndarray,
    right_sole: np.ndarray,
    com: np.ndarray,
    tolerance: float = 1e-6,
    max_iterations: int = 50,
    damping: float = 1e-10,
) -> tuple[np.ndarray, float, int]:
    """IK for one tick: soles flat at ``left_sole`` / ``right_sole`` (3,), waist upright, CoM at ``com`` (3,), m.

    Returns (q (nq,), residual (max abs task error, m or rad), iterations).
    """
    model, data = robot.model, robot.model.createData()
    base = 1  # the free-flyer joint: the waist
    targets = [
        (robot.left_sole_frame, pin.SE3(np.eye(3), left_sole)),
        (robot.right_sole_frame, pin.SE3(np.eye(3), right_sole)),
    ]
    q = q_init.copy()
    residual = np.inf
    for it in range(max_iterations + 1):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        errs, jacs = [], []
        for frame, target in targets:
            err = pin.log6(target.actInv(data.oMf[frame])).vector  # local-frame pose error
            errs.append(err)
            jacs.append(pin.Jlog6(target.actInv(data.oMf[frame])) @ pin.getFrameJacobian(model, data, frame, pin.LOCAL))
        rot_err = pin.log3(data.oMi[base].rotation)
        errs.append(rot_err)
        jacs.append(pin.Jlog3(data.oMi[base].rotation) @ pin.getJointJacobian(model, data, base, pin.LOCAL)[3:])
        com_now = pin.centerOfMass(model, data, q)
        errs.append(com_now - com)
        jacs.append(pin.jacobianCenterOfMass(model, data, q))
        e = np.concatenate(errs)
        residual = float(np.abs(e).max())
        if residual <= tolerance or it == max_iterations:
            return q, residual, it
        j = np.vstack(jacs)
        dv = -np.linalg.solve(j.T @ j + damping * np.eye(j.shape[1]), j.T @ e)
        q = pin.integrate(model, q, dv)
    return q, residual, max_iterations


def solve_trajectory(robot: RobotModel, q0: np.ndarray, left_sole: np.ndarray, right_sole: np.ndarray, com: np.ndarray,
                     tolerance: float = 1e-6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tick-by-tick IK over (n, 3) targets, warm-started from the previous tick. Returns q, residuals, iterations."""
    n = com.shape[0]
    qs = np.empty((n, robot.nq))
    res = np.empty(n)
    its = np.empty(n, dtype=int)
    q = q0
    for k in range(n):
        q, res[k], its[k] = solve_tick(robot, q, left_sole[k], right_sole[k], com[k], tolerance)
        qs[k] = q
    return qs, res, its
