"""Recorded walks: closed-loop LMPC runs stored as sequences of QPs, ``data/walks/<name>.h5``.

Layout (``blink.walk_qps`` version 1; only Q, p, A, lb, ub are required, so QPs made by other tools can be
benchmarked too):

* ``Q`` (n, n): the constant Hessian; per instance k = 0..K-1: ``p`` (K, n), ``A`` (K, m, n), ``lb``, ``ub`` (K, m);
* optional LMPC fields: ``G`` (n, n) with A_k = D_k G, ``D_index`` (K, m, 2) int32 and ``D_coef`` (K, m, 2) (the two
  non-zeros of every row of D_k), ``state`` (K, 3, 2) (c, c_dot, c_ddot per axis before the QP, m, m/s, m/s^2),
  ``time`` (K,) s, ``zmp`` (K, 2) m (cart-table ZMP after the applied jerk), ``plan/`` (start, center, yaw,
  half_size, velocity of the footstep plan), ``reference_u`` (K, n), ``reference_objective`` (K,),
  ``reference_active`` (K, m) int8 (+1 upper bound active, -1 lower, 0 inactive), from the exact reference solver;
* attributes: ``schema``, ``schema_version``, ``name``, ``plan_kind``, ``lmpc`` (JSON of the LMPC parameters),
  ``push`` (JSON: time s and CoM velocity change m/s, or null), ``reference_solver``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pipeline.mpc.lmpc import LMPC, FootstepPlan, LMPCParams, integrate, walk_plan
from pipeline.mpc.qp import QP, active_sides, objective
from pipeline.storage import atomic_h5, open_h5

SCHEMA = "blink.walk_qps"
SCHEMA_VERSION = 1
REQUIRED = ("Q", "p", "A", "lb", "ub")


@dataclass(frozen=True)
class Push:
    """A sudden change of the CoM velocity (a push) at ``time`` s, by ``velocity`` (2,) m/s."""

    time: float
    velocity: tuple[float, float]


@dataclass(frozen=True)
class WalkSpec:
    name: str
    plan: str
    push: Push | None = None
    duration: float = 10.0


def quadprog_solve(Q: np.ndarray, p: np.ndarray, A: np.ndarray, lb: np.ndarray, ub: np.ndarray,
                   factor: np.ndarray | None = None) -> np.ndarray:
    """The exact reference: quadprog (Goldfarb-Idnani dual active set) on the doubled one-sided constraints.

    ``factor``: R^{-1} with Q = R^T R (quadprog's ``factorized=True``). Raises ``ValueError`` if infeasible.
    """
    import quadprog

    C = np.vstack([A, -A]).T
    b = np.concatenate([lb, -ub])
    try:
        if factor is not None:
            return quadprog.solve_qp(factor, -p, C, b, 0, True)[0]
        return quadprog.solve_qp(Q, -p, C, b, 0)[0]
    except ValueError as exc:
        raise ValueError(f"QP infeasible for quadprog: {exc}") from None


def run_walk(spec: WalkSpec, params: LMPCParams, solve: Callable[[QP], np.ndarray],
             on_qp: Callable[[int, QP, np.ndarray], None] | None = None) -> dict[str, np.ndarray]:
    """Closed loop: at every instant build the QP, solve it with ``solve(qp) -> u``, apply the first jerk of each
    axis, integrate, shift. Returns the trajectory (time, state, zmp) and every QP."""
    mpc = LMPC(params)
    plan = walk_plan(spec.plan, params, duration=spec.duration)
    steps = int(round(spec.duration / params.period))
    n = params.horizon
    state = np.zeros((3, 2))
    out: dict[str, list] = {k: [] for k in ("time", "state", "zmp", "p", "A", "lb", "ub", "D_index", "D_coef", "u")}
    push_tick = None if spec.push is None else int(round(spec.push.time / params.period))
    for k in range(steps):
        if k == push_tick:
            state = state.copy()
            state[1] += np.asarray(spec.push.velocity)
        qp = mpc.qp(state, k * params.period, plan)
        u = solve(qp)
        if on_qp is not None:
            on_qp(k, qp, u)
        out["time"].append(k * params.period)
        out["state"].append(state.copy())
        for key in ("p", "A", "lb", "ub", "D_index", "D_coef"):
            out[key].append(getattr(qp, key))
        out["u"].append(u)
        state = integrate(state, np.array([u[0], u[n]]), params.period)
        out["zmp"].append(mpc.zmp(state))
    arrays = {k: np.array(v) for k, v in out.items()}
    arrays["Q"], arrays["G"], arrays["plan"] = mpc.Q, mpc.G, plan
    return arrays


def record_walk(spec: WalkSpec, params: LMPCParams, path: str | Path) -> Path:
    """Run ``spec`` closed loop with the exact reference solver (quadprog) and store every QP."""
    walk = run_walk(spec, params, lambda qp: quadprog_solve(qp.Q, qp.p, qp.A, qp.lb, qp.ub))
    Q = walk["Q"]
    reference_objective = objective(Q, walk["p"], walk["u"])
    active = np.array([active_sides(a, lo, hi, u)
                       for a, lo, hi, u in zip(walk["A"], walk["lb"], walk["ub"], walk["u"])])
    path = Path(path)
    with atomic_h5(path) as f:
        f.attrs.update({"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "name": spec.name, "plan_kind": spec.plan,
                        "lmpc": json.dumps(asdict(params)), "reference_solver": "quadprog",
                        "push": json.dumps(None if spec.push is None else asdict(spec.push))})
        f["Q"], f["G"] = Q, walk["G"]
        for key in ("p", "lb", "ub", "D_index", "D_coef", "state", "time", "zmp"):
            f[key] = walk[key]
        f.create_dataset("A", data=walk["A"], chunks=(1,) + walk["A"].shape[1:], compression="gzip",
                         compression_opts=1, shuffle=True)
        f["reference_u"], f["reference_objective"], f["reference_active"] = walk["u"], reference_objective, active
        g = f.create_group("plan")
        plan: FootstepPlan = walk["plan"]
        for key in ("start", "center", "yaw", "half_size", "velocity"):
            g[key] = getattr(plan, key)
    return path


def read_walk(path: str | Path) -> dict:
    """Read and validate a walk file: one ``ValueError`` naming the field for missing, mismatched or non-finite data."""
    path = Path(path)
    with open_h5(path) as f:
        missing = [k for k in REQUIRED if k not in f]
        if missing:
            raise ValueError(f"{path}: missing field {missing[0]!r} (required: {', '.join(REQUIRED)})")
        walk = {k: np.asarray(f[k], dtype=np.float64) for k in REQUIRED}
        for k in ("G", "D_coef", "state", "time", "zmp", "reference_u", "reference_objective"):
            if k in f:
                walk[k] = np.asarray(f[k], dtype=np.float64)
        for k in ("D_index", "reference_active"):
            if k in f:
                walk[k] = np.asarray(f[k])
        walk["name"] = str(f.attrs.get("name", path.stem))
        walk["lmpc"] = json.loads(f.attrs["lmpc"]) if "lmpc" in f.attrs else None
        walk["push"] = json.loads(f.attrs["push"]) if "push" in f.attrs else None
        walk["plan_kind"] = str(f.attrs.get("plan_kind", ""))
    Q, p, A, lb, ub = (walk[k] for k in REQUIRED)
    n = Q.shape[0] if Q.ndim == 2 else -1
    if Q.ndim != 2 or Q.shape != (n, n):
        raise ValueError(f"{path}: field 'Q' must be square (n, n), got {Q.shape}")
    if p.ndim != 2 or p.shape[1] != n:
        raise ValueError(f"{path}: field 'p' must be (K, {n}), got {p.shape}")
    K = p.shape[0]
    if A.ndim != 3 or A.shape[0] != K or A.shape[2] != n:
        raise ValueError(f"{path}: field 'A' must be (K={K}, m, n={n}), got {A.shape}")
    m = A.shape[1]
    for key in ("lb", "ub"):
        if walk[key].shape != (K, m):
            raise ValueError(f"{path}: field {key!r} must be (K={K}, m={m}), got {walk[key].shape}")
    for key in ("Q", "p", "A"):
        if not np.all(np.isfinite(walk[key])):
            raise ValueError(f"{path}: field {key!r} has non-finite values")
    for key in ("lb", "ub"):
        if np.any(np.isnan(walk[key])):
            raise ValueError(f"{path}: field {key!r} has NaN values")
    if "D_index" in walk:
        if walk["D_index"].shape != (K, m, 2) or walk.get("D_coef", np.zeros(0)).shape != (K, m, 2) or "G" not in walk:
            raise ValueError(f"{path}: fields 'D_index', 'D_coef' must be (K, m, 2) and come with 'G' (n, n)")
    walk["K"], walk["n"], walk["m"] = K, n, m
    return walk
