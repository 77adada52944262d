"""Walking MPC of the linear inverted pendulum (Wieber, "Trajectory free linear model predictive control for stable
walking in the presence of strong perturbations", Humanoids 2006), sagittal and planar.

Per axis the CoM state x_hat = (c, c_dot, c_ddot) (m, m/s, m/s^2) is driven by the piecewise-constant jerk
u (m/s^3), sampled every T seconds; the ZMP is z = c - (h / g) c_ddot. Over N samples (paper (7)-(8))
Z = P_zs x_hat + P_zu U, and the QP is

    minimise 1/2 R |U|^2 + 1/2 Q_z |Z - Z_ref|^2   subject to   Z_min <= Z <= Z_max,

P = R I + Q_z P_zu^T P_zu, q = Q_z P_zu^T (P_zs x_hat - Z_ref). The bounds come from the footstep schedule
(single support 0.7 s on a 0.2 m x 0.1 m sole, double support 0.1 s over both soles; Z_ref their centre) and
are given one-sided, as controllers write them: G = [P_zu; -P_zu] in the sagittal case. The planar walk turns
(0.1 rad per step), so every sample's ZMP lies in a rotated rectangle: four one-sided rows coupling x and y, two
by two anti-parallel. In double support the rectangle is the one that bounds both soles in their mean
orientation (it contains their convex hull, with some ground around it: these are test QPs, not a controller).
A push (an instantaneous CoM velocity change) makes many constraints active for a few instants.
"""

from __future__ import annotations

import numpy as np

from pipeline.mpc.qpsets.sequence import QPSequence, exact_solution, stack

GRAVITY = 9.81
"""m/s^2."""


def prediction_matrices(N: int, T: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """(P_zs (N, 3), P_zu (N, N)) of Wieber (2006) (7)-(8): the ZMP at samples 1..N from the state and jerks."""
    i = np.arange(1, N + 1, dtype=np.float64)
    P_zs = np.stack([np.ones(N), i * T, (i * T) ** 2 / 2 - height / GRAVITY], axis=1)
    d = i[:, None] - i[None, :]  # i - j
    P_zu = np.where(d >= 0, (1 + 3 * d + 3 * d**2) * T**3 / 6 - T * height / GRAVITY, 0.0)
    return P_zs, P_zu


def step_dynamics(T: float) -> tuple[np.ndarray, np.ndarray]:
    """(A (3, 3), B (3,)) of one sample of the triple integrator: x_hat' = A x_hat + B u."""
    A = np.array([[1.0, T, T * T / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    return A, np.array([T**3 / 6, T * T / 2, T])


def _footsteps(count: int, length: float, width: float, turn: float) -> np.ndarray:
    """(count, 3) sole centres and yaws (x, y, theta) of a walk turning by ``turn`` per step; 0 and 1 are the two
    initial soles (right, left), then alternating feet."""
    steps = np.zeros((count, 3))
    heading, mid = 0.0, np.zeros(2)
    side = -1.0  # right foot first
    for j in range(count):
        if j >= 2:
            heading += turn
            mid = mid + length * np.array([np.cos(heading), np.sin(heading)])
        normal = np.array([-np.sin(heading), np.cos(heading)])
        steps[j, :2] = mid + side * width / 2 * normal
        steps[j, 2] = heading
        side = -side
    return steps


def _support(t: float, steps: np.ndarray, single: float, double: float, half: np.ndarray):
    """Centre (2,), yaw and half sizes (2,) of the support rectangle at time t (s): double support over soles
    0 and 1 until ``single + double``; then for each step j >= 2, single support on sole j - 1 and double support
    over soles j - 1 and j."""
    period = single + double
    j = int(t // period) + 1  # the sole landing at the end of the current period
    phase = t - (j - 1) * period
    if j == 1 or phase >= single:
        a, b = steps[j - 1], steps[min(j, len(steps) - 1)]
        yaw = 0.5 * (a[2] + b[2])
        axis = np.array([np.cos(yaw), np.sin(yaw)])
        normal = np.array([-np.sin(yaw), np.cos(yaw)])
        delta = b[:2] - a[:2]
        span = np.array([abs(delta @ axis), abs(delta @ normal)]) / 2
        return (a[:2] + b[:2]) / 2, yaw, half + span
    return steps[j - 1, :2], steps[j - 1, 2], half


def _walk(name: str, *, planar: bool, N: int, T: float, height: float, ticks: int, record_from: int,
          push_tick: int, push: tuple[float, float], turn: float, R: float, Q_z: float) -> QPSequence:
    P_zs, P_zu = prediction_matrices(N, T, height)
    A_dyn, B_dyn = step_dynamics(T)
    single, double = 0.7, 0.1
    half = np.array([0.1, 0.05])
    steps = _footsteps(4 + int(ticks * T / (single + double)) + int(N * T / (single + double)), 0.2, 0.2, turn)
    axes = 2 if planar else 1
    state = np.zeros((3, axes))
    state[0] = (steps[0, :2] + steps[1, :2])[:axes] / 2
    P1 = R * np.eye(N) + Q_z * P_zu.T @ P_zu
    P = np.kron(np.eye(axes), P1)
    qps = []
    for k in range(ticks):
        if k == push_tick:
            state[1] += np.asarray(push)[:axes]
        times = (k + np.arange(1, N + 1)) * T
        supports = [_support(t, steps, single, double, half) for t in times]
        free = P_zs @ state  # (N, axes): the ZMP with zero jerks
        centre = np.array([s[0][:axes] for s in supports])
        q = np.concatenate([Q_z * P_zu.T @ (free[:, a] - centre[:, a]) for a in range(axes)])
        if planar:  # four rows per sample: +-axis and +-normal of the rotated rectangle
            G = np.zeros((4 * N, 2 * N))
            h = np.zeros(4 * N)
            for i, (c, yaw, hs) in enumerate(supports):
                directions = np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]])
                for r, (sign, d, extent) in enumerate(((1, 0, hs[0]), (-1, 0, hs[0]), (1, 1, hs[1]),
                                                       (-1, 1, hs[1]))):
                    n_vec = sign * directions[d]
                    G[4 * i + r, :N] = n_vec[0] * P_zu[i]
                    G[4 * i + r, N:] = n_vec[1] * P_zu[i]
                    h[4 * i + r] = n_vec @ (c - free[i]) + extent
        else:
            lo = np.array([s[0][0] - s[2][0] for s in supports])
            hi = np.array([s[0][0] + s[2][0] for s in supports])
            G = np.vstack([P_zu, -P_zu])
            h = np.concatenate([hi - free[:, 0], free[:, 0] - lo])
        qp = dict(P=P, q=q, G=G, h=h, A=None, b=None, lb=None, ub=None)
        if k >= record_from:
            qps.append(qp)
        u = exact_solution(qp)
        state = A_dyn @ state + np.outer(B_dyn, u[::N][:axes])
    formulation = dict(paper="Wieber 2006 (Humanoids), LIPM jerk MPC" + (", planar turning walk" if planar else ""),
                       N=N, T=T, com_height=height, R=R, Q_z=Q_z, single_support=single, double_support=double,
                       sole_half_sizes=half.tolist(), step_length=0.2, step_width=0.2, turn_per_step=turn,
                       push_tick=push_tick, push_velocity=list(push), first_recorded_tick=record_from,
                       closed_loop="first jerk of the exact (quadprog) solution applied")
    return stack(name, qps, formulation)


def sagittal_walk(N: int = 16, T: float = 0.1, *, height: float = 0.8, count: int = 30, push: float = 0.34,
                  R: float = 1e-6, Q_z: float = 1.0) -> QPSequence:
    """``count`` consecutive QPs (from tick 15, a forward push of ``push`` m/s at tick 20) of the sagittal walk:
    N jerk variables, 2 N one-sided rows (G = [P_zu; -P_zu])."""
    return _walk(f"lipm_sagittal_N{N}", planar=False, N=N, T=T, height=height, ticks=15 + count, record_from=15,
                 push_tick=20, push=(push, 0.0), turn=0.0, R=R, Q_z=Q_z)


def planar_walk(N: int = 16, T: float = 0.1, *, height: float = 0.8, count: int = 30, push: float = 0.21,
                turn: float = 0.1, R: float = 1e-6, Q_z: float = 1.0) -> QPSequence:
    """``count`` consecutive QPs (from tick 15, a lateral push of ``push`` m/s at tick 20) of the planar turning
    walk: 2 N jerk variables (x then y), 4 N one-sided rows."""
    return _walk(f"lipm_planar_N{N}", planar=True, N=N, T=T, height=height, ticks=15 + count, record_from=15,
                 push_tick=20, push=(0.0, push), turn=turn, R=R, Q_z=Q_z)
