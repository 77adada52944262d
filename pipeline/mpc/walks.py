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
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from pipeline.mpc.lmpc import LMPC, FootstepPlan, LMPCParams, integrate, walk_plan
from pipeline.mpc.qp import QP, active_sides, objective
from pipeline.mpc.solvers.quadprog import quadprog_solve
from pipeline.storage import atomic_h5, open_h5

SCHEMA = "blink.walk_qps"
SCHEMA_VERSION = 1
REQUIRED = ("Q", "p", "A", "lb", "ub")
PLAN_FIELDS = ("start", "center", "yaw", "half_size", "velocity")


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


@dataclass(frozen=True, eq=False)
class RecordedWalk:
    """The QPs of a walk, K instances k of: minimise 0.5 u^T Q u + p_k^T u subject to lb_k <= A_k u <= ub_k (n
    controls, m double-sided rows), and for a walk run by the LMPC its structure and trajectory; the content of a
    walk file (:func:`read_walk`, :func:`write_walk`), field for field.

    Required (any walk file): ``Q`` (n, n) the constant Hessian; ``p`` (K, n); ``A`` (K, m, n); ``lb``, ``ub``
    (K, m) float (infinite bounds allowed).

    LMPC fields (None in files made by other tools): ``G`` (n, n) with A_k = D_k G; ``D_index`` (K, m, 2) int32
    and ``D_coef`` (K, m, 2), the two non-zeros of every row of D_k; ``state`` (K, 3, 2) (c m, c_dot m/s,
    c_ddot m/s^2 per axis x, y, before the QP); ``time`` (K,) s; ``zmp`` (K, 2) m, the cart-table ZMP after the
    applied jerk; ``plan`` the footstep plan.

    Reference (None if not stored): ``reference_u`` (K, n), ``reference_objective`` (K,), ``reference_active``
    (K, m) int8 (+1 upper bound active, -1 lower, 0 inactive), from the exact solver ``reference_solver``.

    ``name`` (the file's stem if not stored), ``plan_kind`` ("" if unknown), ``lmpc`` the LMPC parameters (None if
    unknown), ``push`` (None: no push).
    """

    name: str
    Q: np.ndarray
    p: np.ndarray
    A: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    G: np.ndarray | None = None
    D_index: np.ndarray | None = None
    D_coef: np.ndarray | None = None
    state: np.ndarray | None = None
    time: np.ndarray | None = None
    zmp: np.ndarray | None = None
    plan: FootstepPlan | None = None
    reference_u: np.ndarray | None = None
    reference_objective: np.ndarray | None = None
    reference_active: np.ndarray | None = None
    reference_solver: str = ""
    plan_kind: str = ""
    lmpc: LMPCParams | None = None
    push: Push | None = None

    @property
    def K(self) -> int:
        """Number of QPs."""
        return self.p.shape[0]

    @property
    def n(self) -> int:
        """Number of controls (u (n,))."""
        return self.Q.shape[0]

    @property
    def m(self) -> int:
        """Number of double-sided constraint rows."""
        return self.A.shape[1]


def run_walk(spec: WalkSpec, params: LMPCParams, solve: Callable[[QP], np.ndarray],
             on_qp: Callable[[int, QP, np.ndarray], None] | None = None, plan: FootstepPlan | None = None,
             start: np.ndarray | None = None) -> tuple[RecordedWalk, np.ndarray]:
    """Closed loop: at every instant build the QP, solve it with ``solve(qp) -> u``, apply the first jerk of each
    axis, integrate, shift. Returns the walk (every QP, the trajectory, no reference fields) and the controls u
    (K, n) that ``solve`` returned. ``plan``: these footsteps instead of ``walk_plan(spec.plan)``; ``start`` (2,):
    the CoM's initial position, m (default the origin), at rest."""
    mpc = LMPC(params)
    plan = walk_plan(spec.plan, params, duration=spec.duration) if plan is None else plan
    steps = int(round(spec.duration / params.period))
    n = params.horizon
    state = np.zeros((3, 2))
    if start is not None:
        state[0] = start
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
    controls = arrays.pop("u")
    walk = RecordedWalk(name=spec.name, Q=mpc.Q, G=mpc.G, plan=plan, plan_kind=spec.plan, lmpc=params,
                        push=spec.push, **arrays)
    return walk, controls


def record_walk(spec: WalkSpec, params: LMPCParams, path: str | Path) -> Path:
    """Run ``spec`` closed loop with the exact reference solver (quadprog) and store every QP."""
    walk, u = run_walk(spec, params, lambda qp: quadprog_solve(qp.Q, qp.p, qp.A, qp.lb, qp.ub))
    active = np.array([active_sides(a, lo, hi, x) for a, lo, hi, x in zip(walk.A, walk.lb, walk.ub, u)])
    walk = replace(walk, reference_u=u, reference_objective=objective(walk.Q, walk.p, u), reference_active=active,
                   reference_solver="quadprog")
    return write_walk(walk, path)


def write_walk(walk: RecordedWalk, path: str | Path) -> Path:
    """Write a walk file atomically (the reader is :func:`read_walk`). The writer of walks run by the LMPC: every
    field is needed (``ValueError`` naming the first missing one)."""
    missing = [k for k in ("G", "D_index", "D_coef", "state", "time", "zmp", "plan", "reference_u",
                           "reference_objective", "reference_active", "lmpc") if getattr(walk, k) is None]
    if missing:
        raise ValueError(f"write_walk: walk {walk.name!r} has no field {missing[0]!r} (a walk run by the LMPC has all)")
    path = Path(path)
    with atomic_h5(path) as f:
        f.attrs.update({"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "name": walk.name,
                        "plan_kind": walk.plan_kind, "lmpc": json.dumps(asdict(walk.lmpc)),
                        "reference_solver": walk.reference_solver,
                        "push": json.dumps(None if walk.push is None else asdict(walk.push))})
        f["Q"], f["G"] = walk.Q, walk.G
        for key in ("p", "lb", "ub", "D_index", "D_coef", "state", "time", "zmp"):
            f[key] = getattr(walk, key)
        f.create_dataset("A", data=walk.A, chunks=(1,) + walk.A.shape[1:], compression="gzip",
                         compression_opts=1, shuffle=True)
        f["reference_u"], f["reference_objective"], f["reference_active"] = (
            walk.reference_u, walk.reference_objective, walk.reference_active)
        g = f.create_group("plan")
        for key in PLAN_FIELDS:
            g[key] = getattr(walk.plan, key)
    return path


def _numbers(f, key: str, path: Path) -> np.ndarray:
    try:
        return np.asarray(f[key], dtype=np.float64)
    except (TypeError, ValueError, OSError):
        raise ValueError(f"{path}: field {key!r} must hold numbers, got {f[key].dtype}") from None


def _json_attribute(f, key: str, path: Path):
    if key not in f.attrs:
        return None
    try:
        return json.loads(f.attrs[key])
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: attribute {key!r} is not valid JSON ({exc})") from None


def read_walk(path: str | Path) -> RecordedWalk:
    """Read and validate a walk file: one ``ValueError`` naming the field for missing, mismatched or non-finite data."""
    path = Path(path)
    with open_h5(path) as f:
        missing = [k for k in REQUIRED if k not in f]
        if missing:
            raise ValueError(f"{path}: missing field {missing[0]!r} (required: {', '.join(REQUIRED)})")
        arrays = {}
        for k in (*REQUIRED, "G", "D_coef", "state", "time", "zmp", "reference_u", "reference_objective"):
            if k in f:
                arrays[k] = _numbers(f, k, path)
        for k in ("D_index", "reference_active"):
            if k in f:
                arrays[k] = np.asarray(f[k])
                if arrays[k].dtype.kind not in "iu":
                    raise ValueError(f"{path}: field {k!r} must hold integers, got {arrays[k].dtype}")
        plan = None
        if "plan" in f:
            absent = [k for k in PLAN_FIELDS if k not in f["plan"]]
            if absent:
                raise ValueError(f"{path}: group 'plan' has no field {absent[0]!r} (needs {', '.join(PLAN_FIELDS)})")
            plan = FootstepPlan(**{k: np.asarray(f["plan"][k]) for k in PLAN_FIELDS})
        attrs = {"name": str(f.attrs.get("name", path.stem)), "plan_kind": str(f.attrs.get("plan_kind", "")),
                 "reference_solver": str(f.attrs.get("reference_solver", ""))}
        lmpc, push = (_json_attribute(f, key, path) for key in ("lmpc", "push"))
    Q, p, A, lb, ub = (arrays[k] for k in REQUIRED)
    n = Q.shape[0] if Q.ndim == 2 else -1
    if Q.ndim != 2 or Q.shape != (n, n):
        raise ValueError(f"{path}: field 'Q' must be square (n, n), got {Q.shape}")
    if p.ndim != 2 or p.shape[1] != n:
        raise ValueError(f"{path}: field 'p' must be (K, {n}), got {p.shape}")
    K = p.shape[0]
    if K == 0:
        raise ValueError(f"{path}: no QP in the file (field 'p' has K = 0 rows)")
    if A.ndim != 3 or A.shape[0] != K or A.shape[2] != n:
        raise ValueError(f"{path}: field 'A' must be (K={K}, m, n={n}), got {A.shape}")
    m = A.shape[1]
    for key in ("lb", "ub"):
        if arrays[key].shape != (K, m):
            raise ValueError(f"{path}: field {key!r} must be (K={K}, m={m}), got {arrays[key].shape}")
    for key in ("Q", "p", "A"):
        if not np.all(np.isfinite(arrays[key])):
            raise ValueError(f"{path}: field {key!r} has non-finite values")
    for key in ("lb", "ub"):
        if np.any(np.isnan(arrays[key])):
            raise ValueError(f"{path}: field {key!r} has NaN values")
    shapes = {"state": (K, 3, 2), "time": (K,), "zmp": (K, 2), "reference_u": (K, n), "reference_objective": (K,),
              "reference_active": (K, m), "G": (n, n)}
    for key, shape in shapes.items():
        if key in arrays and arrays[key].shape != shape:
            raise ValueError(f"{path}: field {key!r} must be {shape}, got {arrays[key].shape}")
        if key in arrays and arrays[key].dtype.kind == "f" and not np.all(np.isfinite(arrays[key])):
            raise ValueError(f"{path}: field {key!r} has non-finite values")
    if "D_index" in arrays:
        if (arrays["D_index"].shape != (K, m, 2) or arrays.get("D_coef", np.zeros(0)).shape != (K, m, 2)
                or "G" not in arrays):
            raise ValueError(f"{path}: fields 'D_index', 'D_coef' must be (K, m, 2) and come with 'G' (n, n)")
    try:
        lmpc = None if lmpc is None else LMPCParams(**lmpc)
        push = None if push is None else Push(float(push["time"]), tuple(push["velocity"]))
    except (TypeError, KeyError, ValueError) as exc:
        raise ValueError(f"{path}: attribute 'lmpc' or 'push' is not valid: {exc}") from None
    return RecordedWalk(**arrays, **attrs, plan=plan, lmpc=lmpc, push=push)
