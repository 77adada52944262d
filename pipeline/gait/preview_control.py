"""Kajita preview control of the cart-table model (Kajita et al., ICRA 2003), one horizontal axis at a time.

Cart-table model with piecewise-constant CoM jerk u over a control period T:

    x_{k+1} = A x_k + B u_k,   x = (c, c_dot, c_ddot)   [m, m/s, m/s^2]
    p_k     = C x_k,           C = (1, 0, -h/g)          ZMP [m]

The controller is the optimal servo of Katayama et al. (1985) for the cost
    J = sum_k  Q e_k^2 + R (u_k - u_{k-1})^2,   e_k = p_k - p_ref_k,
solved on the augmented system (e_k, x_k - x_{k-1}) with a discrete algebraic Riccati equation. The law is

    u_k = -G_I sum_{i<=k} e_i - G_x x_k - sum_{j=1}^{N} G_p(j) p_ref_{k+j}

with N = preview horizon / T preview samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import scipy.linalg

GRAVITY = 9.81  # m/s^2


def cart_table_model(control_period: float, com_height: float, gravity: float = GRAVITY):
    """Discrete cart-table matrices (A (3,3), B (3,), C (3,)) for period T [s] and CoM height h [m]."""
    t = control_period
    a = np.array([[1.0, t, t * t / 2.0], [0.0, 1.0, t], [0.0, 0.0, 1.0]])
    b = np.array([t ** 3 / 6.0, t * t / 2.0, t])
    c = np.array([1.0, 0.0, -com_height / gravity])
    return a, b, c


@dataclass(frozen=True)
class PreviewGains:
    """Gains of the preview controller.

    Attributes:
        control_period: T, s.
        com_height: h, m.
        integral_gain: G_I (scalar), acting on the summed ZMP error, 1/s^3.
        state_gain: G_x (3,), acting on (c, c_dot, c_ddot).
        preview_gains: G_p(1..N) (N,), acting on the future ZMP references p_ref_{k+1..k+N}.
        riccati: P (4, 4), stabilising solution of the DARE of the augmented system.
    """

    control_period: float
    com_height: float
    integral_gain: float
    state_gain: np.ndarray
    preview_gains: np.ndarray
    riccati: np.ndarray


def augmented_system(control_period: float, com_height: float, gravity: float = GRAVITY):
    """Augmented matrices (A~ (4,4), B~ (4,1)) of Katayama's servo on state (e_k, x_k - x_{k-1})."""
    a, b, c = cart_table_model(control_period, com_height, gravity)
    a_aug = np.zeros((4, 4))
    a_aug[0, 0] = 1.0
    a_aug[0, 1:] = c @ a
    a_aug[1:, 1:] = a
    b_aug = np.concatenate([[c @ b], b])[:, None]
    return a_aug, b_aug


def preview_control_gains(
    control_period: float,
    com_height: float,
    q_error: float = 1.0,
    r_jerk: float = 1e-6,
    preview_horizon: float = 1.6,
    gravity: float = GRAVITY,
) -> PreviewGains:
    """Compute the preview-control gains with scipy's DARE solver.

    Args:
        control_period: T, s.
        com_height: constant CoM height h above the ground, m.
        q_error: weight Q on the squared ZMP error.
        r_jerk: weight R on the squared jerk increment.
        preview_horizon: preview window, s; N = round(preview_horizon / T) samples.
    """
    a_aug, b_aug = augmented_system(control_period, com_height, gravity)
    q_aug = np.diag([q_error, 0.0, 0.0, 0.0])
    r = np.array([[r_jerk]])
    p = scipy.linalg.solve_discrete_are(a_aug, b_aug, q_aug, r)
    s = r + b_aug.T @ p @ b_aug  # (1, 1)
    k = np.linalg.solve(s, b_aug.T @ p @ a_aug)[0]  # (4,)
    a_closed = a_aug - b_aug @ k[None, :]
    n_preview = int(round(preview_horizon / control_period))
    gains = np.empty(n_preview)
    gains[0] = -k[0]
    x = -a_closed.T @ p[:, 0]
    for j in range(1, n_preview):
        gains[j] = (b_aug[:, 0] @ x) / s[0, 0]
        x = a_closed.T @ x
    return PreviewGains(
        control_period=control_period,
        com_height=com_height,
        integral_gain=float(k[0]),
        state_gain=k[1:].copy(),
        preview_gains=gains,
        riccati=p,
    )


@dataclass(frozen=True)
class CartTableTrajectory:
    """Closed-loop cart-table trajectory, sampled at the control ticks.

    Attributes:
        com: (n, 3, d) CoM position, velocity, acceleration per axis (m, m/s, m/s^2), d axes.
        zmp: (n, d) cart-table ZMP, m.
        jerk: (n, d) applied jerk, m/s^3.
    """

    com: np.ndarray
    zmp: np.ndarray
    jerk: np.ndarray


def future_reference_term(gains: PreviewGains, zmp_ref: np.ndarray) -> np.ndarray:
    """(n + 1, d) F_k = sum_{j=1}^{N} G_p(j) p_ref_{k+j} for k = -1 .. n-1, the reference held at its last value
    (``zmp_ref`` (n, d), or (n,) for one axis: then (n + 1,)).

    Row 0 is F_{-1} = sum_j G_p(j) p_ref_{j-1}, the preview window seen just before the start.
    """
    ref = np.asarray(zmp_ref, dtype=np.float64)
    column = ref.reshape(ref.shape[0], -1)  # (n,) is one axis
    n, n_preview = column.shape[0], gains.preview_gains.size
    padded = np.concatenate([column, np.repeat(column[-1:], n_preview, axis=0)], axis=0)
    # Row k is padded[k : k + N] . G_p: a correlation per axis (half the time of a matmul over sliding windows).
    out = np.stack([np.correlate(padded[: n + n_preview, axis], gains.preview_gains, "valid")
                    for axis in range(padded.shape[1])], axis=1)
    return out[:, 0] if ref.ndim == 1 else out


def simulate_preview_control(
    gains: PreviewGains, zmp_ref: np.ndarray, com0: np.ndarray | None = None
) -> CartTableTrajectory:
    """Run the preview controller on a ZMP reference from a state at rest.

    The law is applied in its incremental (velocity) form, summed from the rest state x_0 with u_{-1} = 0:

        u_k = -G_I sum_{i<=k} e_i - G_x (x_k - x_0) - (F_k - F_{-1}),

    which is exactly Katayama's optimal servo from rest, whatever the origin of the coordinates and whatever
    the reference already visible in the preview window at the start (the absolute form
    ``-G_x x_k - F_k`` is only right when that window is constant and the origin is at the reference).

    Args:
        gains: from :func:`preview_control_gains`.
        zmp_ref: (n,) or (n, d) ZMP reference at the control ticks, m (d independent axes, e.g. x and y).
        com0: (d,) initial CoM position, m (at rest); defaults to the first reference.
    """
    ref = np.asarray(zmp_ref, dtype=np.float64)
    squeeze = ref.ndim == 1
    if squeeze:
        ref = ref[:, None]
    n, d = ref.shape
    a, b, c = cart_table_model(gains.control_period, gains.com_height)
    feedforward = future_reference_term(gains, ref)
    feedforward = feedforward[1:] - feedforward[0]
    x0 = np.zeros((3, d))
    x0[0] = ref[0] if com0 is None else com0
    com, zmp, jerk = _closed_loop(a, b, c, gains.integral_gain, gains.state_gain, ref, feedforward, x0)
    if squeeze:
        return CartTableTrajectory(com[..., 0], zmp[:, 0], jerk[:, 0])
    return CartTableTrajectory(com, zmp, jerk)


@numba.njit(cache=True)
def _closed_loop(a, b, c, gi, gx, ref, feedforward, x0):  # pragma: no cover - compiled
    """Tick loop of :func:`simulate_preview_control`; compiled because it is sequential and tiny per tick."""
    n, d = ref.shape
    com = np.empty((n, 3, d))
    zmp = np.empty((n, d))
    jerk = np.empty((n, d))
    x = np.empty(3)
    for axis in range(d):
        x[0], x[1], x[2] = x0[0, axis], x0[1, axis], x0[2, axis]
        err_sum = 0.0
        for k in range(n):
            com[k, 0, axis], com[k, 1, axis], com[k, 2, axis] = x[0], x[1], x[2]
            p = c[0] * x[0] + c[1] * x[1] + c[2] * x[2]
            zmp[k, axis] = p
            err_sum += p - ref[k, axis]
            u = -gi * err_sum - feedforward[k, axis]
            for i in range(3):
                u -= gx[i] * (x[i] - x0[i, axis])
            jerk[k, axis] = u
            # x <- A x + B u, written out (a matrix product per tick would allocate and call BLAS)
            x0_, x1_, x2_ = x[0], x[1], x[2]
            for i in range(3):
                x[i] = a[i, 0] * x0_ + a[i, 1] * x1_ + a[i, 2] * x2_ + b[i] * u
    return com, zmp, jerk
