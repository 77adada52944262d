"""Closed-loop walks under state noise: PLDP (warm, 2 iterations) against the exact solver fed the same noisy states.

Each tick the LMPC sees the state plus Gaussian noise (position sigma, velocity 10 sigma per s); the exact walk
(quadprog) and the PLDP walk get the same noise sequence. Prints the largest CoM distance between them and the
largest number of constraints PLDP misses, for the warm start's carry band 1e-8 (carried rows must be on their
bound to rounding: the first version) and the default 0.01 (rows near their bound are carried and the start
projected onto them).

    python benchmarks/mpc_state_noise.py [--sigmas 0 1e-4 1e-3] [--plans straight turning]
"""

from __future__ import annotations

import argparse

import numpy as np

from pipeline.mpc.lmpc import LMPC, LMPCParams, integrate, walk_plan
from pipeline.mpc.pldp import WalkSolver
from pipeline.mpc.qp import active_sides
from pipeline.mpc.solvers.quadprog import quadprog_solve


def noisy_walk(mpc: LMPC, plan, sigma: float, solver: WalkSolver | None, steps: int, seed: int):
    """(steps, 2) CoM positions and per-QP active-set difference to the exact solution (0 for the exact walk)."""
    prm = mpc.params
    rng = np.random.default_rng(seed)
    state, com, missing = np.zeros((3, 2)), [], []
    scale = np.array([[1.0], [10.0], [0.0]])
    for k in range(steps):
        qp = mpc.qp(state + sigma * scale * rng.standard_normal((3, 2)), k * prm.period, plan)
        ref = quadprog_solve(mpc.Q, qp.p, qp.A, qp.lb, qp.ub)
        u = ref
        if solver is not None:
            u = solver.solve(qp.p, qp.D_index.astype(np.int64), qp.D_coef, qp.lb, qp.ub).u
            missing.append(np.count_nonzero(active_sides(qp.A, qp.lb, qp.ub, u, 1e-6))
                           - np.count_nonzero(active_sides(qp.A, qp.lb, qp.ub, ref)))
        state = integrate(state, np.array([u[0], u[prm.horizon]]), prm.period)
        com.append(state[0].copy())
    return np.array(com), np.array(missing or [0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sigmas", type=float, nargs="+", default=[0.0, 1e-4, 1e-3])
    ap.add_argument("--plans", nargs="+", default=["straight", "turning"])
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    prm = LMPCParams()
    mpc = LMPC(prm)
    print(
        f"{'plan':9s} {'sigma m':>8s} | band 1e-8: max CoM mm, min active diff | band 0.01: max CoM mm, min active diff"
    )
    for kind in args.plans:
        plan = walk_plan(kind, prm)
        for sigma in args.sigmas:
            exact, _ = noisy_walk(mpc, plan, sigma, None, args.steps, args.seed)
            cells = []
            for band in (1e-8, 0.01):
                solver = WalkSolver(mpc.Q, mpc.G, exact=False, warm=True, max_iter=2, carry_band=band)
                com, missing = noisy_walk(mpc, plan, sigma, solver, args.steps, args.seed)
                cells.append(f"{1e3 * np.linalg.norm(com - exact, axis=1).max():8.2f} {missing.min():5d}")
            print(f"{kind:9s} {sigma:8.0e} | {cells[0]:>35s} | {cells[1]:>36s}")


if __name__ == "__main__":
    main()
