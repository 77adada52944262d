"""Linear MPC of walking (Wieber 2006; Dimitrov et al. 2008, 2009) on the cart-table model.

State per horizontal axis x_hat = (c, c_dot, c_ddot) (m, m/s, m/s^2), piecewise-constant jerk over T, N samples:

    Z_{k+1} = P_zs x_hat_k + P_zu X_dddot_k      (ZMP, paper (8)-(10))
    V_{k+1} = P_vs x_hat_k + P_vu X_dddot_k      (CoM velocity)

Cost per axis, weights in :class:`LMPCParams` (:mod:`pipeline.params`, section ``mpc.lmpc``):
    alpha/2 |U|^2 + beta/2 |V - V_ref|^2 + gamma/2 |Z - Z_ref|^2
so Q' = alpha I + beta P_vu^T P_vu + gamma P_zu^T P_zu is constant and positive definite, and
p_k = beta P_vu^T (P_vs x_hat - V_ref) + gamma P_zu^T (P_zs x_hat - Z_ref) is linear in the state and the
references. u = (X_dddot, Y_dddot), Q = blockdiag(Q', Q'), n = 2N.

Constraints (paper (11), (16)): at every preview sample the ZMP lies in the support rectangle, in the frame of the
foot's yaw theta: two double-sided rows per sample,
    cos(theta) z_x + sin(theta) z_y  in c_x' +- half_length,   -sin(theta) z_x + cos(theta) z_y in c_y' +- half_width
(D_{k+1}: 2 non-zeros per row), m = 2N rows, A_k = D_{k+1} blockdiag(P_zu, P_zu), bounds minus D P_zs x_hat.

Double support: each preview sample has one support rectangle. While walking, the support switches from one foot
to the next in the middle of the double-support time (conservative: a subset of the true double-support
polygon). Standing on both feet side by side (start, stop), the rectangle is the convex hull of both soles,
which is a rectangle when they are aligned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.angles import mean_yaw
from pipeline.mpc.qp import QP
from pipeline.params import WALK_PLANS, LMPCParams

GRAVITY = 9.81


def prediction_matrices(period: float, horizon: int, com_height: float, gravity: float = GRAVITY):
    """(P_zs (N,3), P_zu (N,N), P_vs (N,3), P_vu (N,N)) for samples k+1 .. k+N."""
    t, n, h = period, horizon, com_height
    i = np.arange(1, n + 1)
    p_zs = np.stack([np.ones(n), i * t, i**2 * t**2 / 2 - h / gravity], axis=1)
    p_vs = np.stack([np.zeros(n), np.ones(n), i * t], axis=1)
    lag = i[:, None] - i[None, :]  # i - j
    p_zu = np.where(lag >= 0, (1 + 3 * lag + 3 * lag**2) * t**3 / 6 - t * h / gravity, 0.0)
    p_vu = np.where(lag >= 0, (1 + 2 * lag) * t**2 / 2, 0.0)
    return p_zs, p_zu, p_vs, p_vu


def integrate(state: np.ndarray, jerk: np.ndarray, period: float) -> np.ndarray:
    """Advance (3, 2) states (c, c_dot, c_ddot per axis) by one period of constant jerk (2,)."""
    t = period
    a = np.array([[1.0, t, t * t / 2], [0.0, 1.0, t], [0.0, 0.0, 1.0]])
    b = np.array([t**3 / 6, t * t / 2, t])
    return a @ state + np.outer(b, jerk)


@dataclass(frozen=True)
class FootstepPlan:
    """Support rectangles over time: interval i is [start[i], start[i+1]) (the last one never ends).

    Attributes:
        start: (K,) s; center: (K, 2) m; yaw: (K,) rad; half_size: (K, 2) m (half length, half width);
        velocity: (K, 2) m/s, the CoM velocity reference during the interval.
    """

    start: np.ndarray
    center: np.ndarray
    yaw: np.ndarray
    half_size: np.ndarray
    velocity: np.ndarray

    def at(self, times: np.ndarray) -> np.ndarray:
        """Interval index of every time (n,)."""
        return np.clip(np.searchsorted(self.start, times, side="right") - 1, 0, self.start.size - 1)


class LMPC:
    """The QP of every control instant: constant Q, and p_k, A_k, lb_k, ub_k from the state and the plan."""

    def __init__(self, params: LMPCParams):
        self.params = params
        n = params.horizon
        self.p_zs, self.p_zu, self.p_vs, self.p_vu = prediction_matrices(params.period, n, params.com_height)
        q1 = (params.jerk_weight * np.eye(n) + params.velocity_weight * self.p_vu.T @ self.p_vu
              + params.zmp_weight * self.p_zu.T @ self.p_zu)
        self.q_axis = 0.5 * (q1 + q1.T)
        self.Q = np.kron(np.eye(2), self.q_axis)
        self.G = np.kron(np.eye(2), self.p_zu)  # ZMP of both axes from u (state part aside)

    def qp(self, state: np.ndarray, time: float, plan: FootstepPlan) -> QP:
        """The QP at ``time`` for ``state`` (3, 2): the constant Q (this object's, not a copy), p (n,), A (m, n),
        lb, ub (m,), and D as (index, coef) (m, 2)."""
        prm, n = self.params, self.params.horizon
        times = time + prm.period * np.arange(1, n + 1)
        k = plan.at(times)
        center, yaw, half = plan.center[k], plan.yaw[k], plan.half_size[k]
        v_ref, z_ref = plan.velocity[k], center
        zs = np.stack([self.p_zs @ state[:, 0], self.p_zs @ state[:, 1]], axis=1)  # (N, 2) ZMP from the state
        vs = np.stack([self.p_vs @ state[:, 0], self.p_vs @ state[:, 1]], axis=1)
        p = np.concatenate(
            [
                prm.velocity_weight * self.p_vu.T @ (vs[:, a] - v_ref[:, a])
                + prm.zmp_weight * self.p_zu.T @ (zs[:, a] - z_ref[:, a])
                for a in range(2)
            ]
        )
        c, s = np.cos(yaw), np.sin(yaw)
        # Row i: ( c z_x + s z_y ), row N + i: ( -s z_x + c z_y ) of sample i.
        rows = np.arange(n)
        d_index = np.concatenate([np.stack([rows, n + rows], 1), np.stack([rows, n + rows], 1)]).astype(np.int32)
        d_coef = np.concatenate([np.stack([c, s], 1), np.stack([-s, c], 1)])
        offset = np.concatenate([c * zs[:, 0] + s * zs[:, 1], -s * zs[:, 0] + c * zs[:, 1]])
        mid = np.concatenate([c * center[:, 0] + s * center[:, 1], -s * center[:, 0] + c * center[:, 1]])
        halfw = np.concatenate([half[:, 0], half[:, 1]])
        A = d_coef[:, :1] * self.G[d_index[:, 0]] + d_coef[:, 1:] * self.G[d_index[:, 1]]
        return QP(self.Q, p, A, mid - halfw - offset, mid + halfw - offset, d_index, d_coef)

    def zmp(self, state: np.ndarray) -> np.ndarray:
        """(2,) cart-table ZMP of a state (3, 2)."""
        return state[0] - self.params.com_height / GRAVITY * state[2]


def walk_plan(kind: str, params: LMPCParams, duration: float = 10.0, step_length: float = 0.2,
              step_width: float = 0.2, single_support: float = 0.7, double_support: float = 0.1,
              turn: float = np.deg2rad(10.0), stand: float = 1.5) -> FootstepPlan:
    """Footstep plans: ``straight``, ``turning``, ``lateral``, ``start_stop`` (standing - walking - standing).

    Feet alternate (right first), step period = single + double support; the support switches in the middle of
    the double support; every plan ends standing on both feet, and lasts beyond ``duration`` + the horizon.
    """
    if kind not in WALK_PLANS:
        raise ValueError(f"unknown walk {kind!r}; choose {', '.join(WALK_PLANS[:-1])} or {WALK_PLANS[-1]}")
    period = single_support + double_support
    half_foot = np.array([params.foot_length / 2, params.foot_width / 2])
    end = duration + params.horizon * params.period + 1.0
    walk_start = stand if kind == "start_stop" else 0.5
    walk_end = duration - stand if kind == "start_stop" else end
    starts, centers, yaws, halves, vels = [], [], [], [], []

    def both_feet(x, y, theta, t0):
        starts.append(t0)
        centers.append([x, y])
        yaws.append(theta)
        halves.append([half_foot[0], half_foot[1] + step_width / 2])
        vels.append([0.0, 0.0])

    pos, theta = np.zeros(2), 0.0
    both_feet(0.0, 0.0, 0.0, -1.0)  # standing, mid-feet at the origin
    t, side = walk_start + double_support / 2, -1.0  # right foot support first
    while t < walk_end:
        if kind == "straight" or kind == "start_stop":
            advance, lateral, dtheta = step_length, 0.0, 0.0
        elif kind == "turning":
            advance, lateral, dtheta = 0.75 * step_length, 0.0, turn
        else:
            advance, lateral, dtheta = 0.0, 0.5 * step_length if side > 0 else 0.0, 0.0
        heading = np.array([np.cos(theta), np.sin(theta)])
        normal = np.array([-np.sin(theta), np.cos(theta)])
        foot = pos + side * (step_width / 2) * normal
        starts.append(t)
        centers.append(foot.tolist())
        yaws.append(theta)
        halves.append(half_foot.tolist())
        vels.append(((advance * heading + lateral * normal) / period).tolist())
        pos = pos + advance * heading + lateral * normal
        theta += dtheta if side > 0 else 0.0
        side = -side
        t += period
    both_feet(pos[0], pos[1], theta, t)
    return FootstepPlan(np.array(starts), np.array(centers), np.array(yaws), np.array(halves), np.array(vels))


def _rotation(yaw: float) -> np.ndarray:
    """(2, 2) the rotation by ``yaw`` rad."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def footprint_plan(feet: np.ndarray, swing: np.ndarray, params: LMPCParams, single_support: float = 0.7,
                   double_support: float = 0.1, stand: float = 1.0, yaw: np.ndarray | None = None) -> FootstepPlan:
    """The support rectangles of a footstep sequence: ``feet`` (s + 1, 2, 2) the (left, right) sole positions after
    each step (row 0: the start stance), ``swing`` (s,) the foot that moves at each step (0 left, 1 right), m;
    ``yaw`` (s + 1, 2) the soles' yaws, rad (None: all 0). Standing on both feet for ``stand`` s (the bounding
    rectangle of both soles in the frame of their mean yaw: when they are staggered or turned it holds more than
    their convex hull, so a ZMP check against it is looser there), then one step per single + double support
    period, the support switching in the middle of the double support (as :func:`walk_plan`), and standing again
    on the final stance. The velocity reference of a step is its feet's midpoint displacement over the step
    period."""
    feet, swing = np.asarray(feet, dtype=np.float64), np.asarray(swing, dtype=int)
    if feet.ndim != 3 or feet.shape[1:] != (2, 2) or swing.shape != (feet.shape[0] - 1,):
        raise ValueError(f"feet must be (s + 1, 2, 2) and swing (s,), got {feet.shape} and {swing.shape}")
    yaw = np.zeros(feet.shape[:2]) if yaw is None else np.asarray(yaw, dtype=np.float64)
    if yaw.shape != feet.shape[:2] or not np.all(np.isfinite(yaw)):
        raise ValueError(f"yaw must be a finite (s + 1, 2) array like feet's first two axes, got {yaw.shape}")
    half_foot = np.array([params.foot_length / 2, params.foot_width / 2])
    corners = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]]) * half_foot  # (4, 2) in the sole's frame
    period = single_support + double_support
    starts, centers, yaws, halves, vels = [], [], [], [], []

    def both(stance: np.ndarray, stance_yaw: np.ndarray, t0: float) -> None:
        mean = mean_yaw(stance_yaw[0], stance_yaw[1])
        to_mean = _rotation(mean).T  # world -> the frame of the mean yaw
        points = np.vstack([(pos + corners @ _rotation(theta).T) @ to_mean.T  # the soles' corners in that frame
                            for pos, theta in zip(stance, stance_yaw)])
        lo, hi = points.min(axis=0), points.max(axis=0)
        starts.append(t0)
        centers.append(_rotation(mean) @ (0.5 * (lo + hi)))
        yaws.append(mean)
        halves.append(0.5 * (hi - lo))
        vels.append([0.0, 0.0])

    both(feet[0], yaw[0], -1.0)
    t = stand + double_support / 2
    for i, s in enumerate(swing):
        starts.append(t)
        centers.append(feet[i][1 - s])  # the support sole while the other swings
        yaws.append(yaw[i][1 - s])
        halves.append(half_foot)
        vels.append((feet[i + 1].mean(axis=0) - feet[i].mean(axis=0)) / period)
        t += period
    both(feet[-1], yaw[-1], t)
    return FootstepPlan(np.array(starts), np.array(centers), np.array(yaws), np.array(halves), np.array(vels))
