"""Walk a footstep plan with the walking MPC: the LMPC with PLDP in the loop (warm start, the paper's 2 iterations
per QP), and the ZMP checked against the support rectangle (turned with its sole) at every sample."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.mpc.lmpc import LMPC, FootstepPlan, footprint_plan
from pipeline.mpc.pldp import WalkSolver
from pipeline.mpc.walks import WalkSpec, run_walk
from pipeline.params import GaitParams, LMPCParams
from pipeline.planner.astar import Plan


@dataclass(frozen=True)
class PlannedWalk:
    """The closed-loop walk of a plan: ``time`` (K,) s the control instants, ``com`` (K, 2) m the CoM at each,
    ``zmp`` (K, 2) m the ZMP one period later (after the instant's jerk), ``support`` the rectangles
    (:class:`pipeline.mpc.lmpc.FootstepPlan`), ``zmp_excess`` (K,) m: how far that ZMP lies outside the support
    rectangle of its time, in the rectangle's frame (<= 0: inside), ``iterations`` (K,) PLDP iterations per QP."""

    time: np.ndarray
    com: np.ndarray
    zmp: np.ndarray
    support: FootstepPlan
    zmp_excess: np.ndarray
    iterations: np.ndarray

    @property
    def zmp_inside(self) -> bool:
        """The ZMP is inside the support rectangle at every sample (to 1 um)."""
        return bool(np.all(self.zmp_excess <= 1e-6))


def walk_plan(plan: Plan, params: LMPCParams | None = None, max_iter: int | None = 2,
              single_support: float | None = None, double_support: float | None = None,
              stand: float = 1.0) -> PlannedWalk:
    """Walk ``plan`` with the LMPC (``params``, default :class:`LMPCParams`) and PLDP in the loop (``max_iter``
    iterations per QP, warm start; None: exact), from rest with the CoM over the start stance, ending at rest
    on the final stance after the horizon. Single and double support default to the gait the model was trained
    on (:class:`pipeline.params.GaitParams`: 0.78 s and 0.1 s), though there each step starts and ends at rest."""
    gait = GaitParams()
    single_support = gait.single_support if single_support is None else single_support
    double_support = gait.double_support if double_support is None else double_support
    prm = params or LMPCParams()
    support = footprint_plan(plan.feet, plan.swing, prm, single_support, double_support, stand, yaw=plan.yaw)
    duration = float(support.start[-1]) + prm.horizon * prm.period
    solver = None
    iterations = []

    def solve(qp):
        nonlocal solver
        if solver is None:
            solver = WalkSolver(qp.Q, LMPC(prm).G, warm=True, max_iter=max_iter, exact=max_iter is None)
        solution = solver.solve(qp.p, qp.D_index.astype(np.int64), qp.D_coef, qp.lb, qp.ub)
        iterations.append(solution.iterations)
        return solution.u

    walk, _ = run_walk(WalkSpec("plan", "footprints", None, duration), prm, solve, plan=support,
                       start=plan.feet[0].mean(axis=0))
    k = support.at(walk.time + prm.period)  # the rectangle when the ZMP of each instant is reached
    c, s = np.cos(support.yaw[k]), np.sin(support.yaw[k])
    d = walk.zmp - support.center[k]
    local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)  # in the rectangle's frame
    excess = np.max(np.abs(local) - support.half_size[k], axis=1)
    return PlannedWalk(walk.time, walk.state[:, 0, :], walk.zmp, support, excess, np.array(iterations))
