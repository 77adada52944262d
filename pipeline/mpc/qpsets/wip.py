"""Balancing MPC of a wheeled inverted pendulum (the cart-pole linearisation of a two-wheeled robot).

State s = (x, x_dot, phi, phi_dot) (m, m/s, rad, rad/s): base position and velocity, pitch of the body and its
rate; input a (m/s^2): the base acceleration the wheel controller tracks. Linearised about upright
(Ogata, Modern Control Engineering, the inverted pendulum on a cart):

    x_ddot = a,   phi_ddot = (g / l) phi - a / l        (l = 0.5 m: CoM height of the body)

discretised exactly with a zero-order hold (T = 0.02 s). The condensed MPC over N = 50 samples minimises
sum_i s_i^T W s_i + r a_i^2 with the terminal weight of the discrete Riccati equation, subject to |a_i| <= a_max
(3 m/s^2): 100 one-sided rows G = [I; -I] (``terminal=False``), or simple bounds lb <= a <= ub and the terminal
equality s_N = 0 (``terminal=True``, 4 equality rows). A pitch-rate push at the first recorded instant saturates
the input for a while.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from pipeline.mpc.qpsets.sequence import QPSequence, exact_solution, stack

GRAVITY = 9.81


def discrete_model(T: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """(A (4, 4), B (4,)) of the zero-order-hold discretisation over T seconds."""
    Ac = np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, GRAVITY / length, 0]], dtype=np.float64)
    Bc = np.array([0.0, 1.0, 0.0, -1.0 / length])
    E = scipy.linalg.expm(np.block([[Ac, Bc[:, None]], [np.zeros((1, 5))]]) * T)
    return E[:4, :4], E[:4, 4]


def prediction(A: np.ndarray, B: np.ndarray, N: int) -> tuple[np.ndarray, np.ndarray]:
    """(Phi (N, 4, 4), Gamma (N, 4, N)): s_{i+1} = Phi_i s_0 + Gamma_i U for i = 0..N-1."""
    Phi = np.empty((N, 4, 4))
    Gamma = np.zeros((N, 4, N))
    power = np.eye(4)
    for i in range(N):
        power = A @ power
        Phi[i] = power
    for i in range(N):
        for j in range(i + 1):
            Gamma[i, :, j] = (Phi[i - j - 1] if i > j else np.eye(4)) @ B
    return Phi, Gamma


def balance(N: int = 50, T: float = 0.02, *, length: float = 0.5, a_max: float = 3.0, count: int = 30,
            push: float | None = None, terminal: bool = False, state_weight=(10.0, 1.0, 100.0, 1.0),
            input_weight: float = 0.1) -> QPSequence:
    """``count`` consecutive QPs of the balancing MPC after a pitch-rate push of ``push`` rad/s (None: 0.9 rad/s,
    which saturates the input for 26 instants; 0.3 rad/s with the terminal constraint, which 1 s of bounded
    input can no longer meet from 0.4 rad/s)."""
    if push is None:
        push = 0.3 if terminal else 0.9
    A, B = discrete_model(T, length)
    W = np.diag(state_weight)
    terminal_weight = scipy.linalg.solve_discrete_are(A, B[:, None], W, np.array([[input_weight]]))
    Phi, Gamma = prediction(A, B, N)
    weights = np.tile(W, (N, 1, 1))
    weights[-1] = terminal_weight
    P = input_weight * np.eye(N) + np.einsum("iaj,iab,ibk->jk", Gamma, weights, Gamma)
    P = 0.5 * (P + P.T)
    state = np.array([0.0, 0.0, 0.0, push])
    qps = []
    for _ in range(count):
        free = Phi @ state  # (N, 4)
        q = np.einsum("iaj,iab,ib->j", Gamma, weights, free)
        if terminal:
            qp = dict(P=P, q=q, G=None, h=None, A=Gamma[-1].copy(), b=-free[-1], lb=-a_max * np.ones(N),
                      ub=a_max * np.ones(N))
        else:
            qp = dict(P=P, q=q, G=np.vstack([np.eye(N), -np.eye(N)]), h=a_max * np.ones(2 * N), A=None, b=None,
                      lb=None, ub=None)
        qps.append(qp)
        u = exact_solution(qp)
        state = A @ state + B * u[0]
    formulation = dict(paper="wheeled inverted pendulum balancing MPC (cart-pole linearisation, condensed)", N=N,
                       T=T, body_length=length, a_max=a_max, push_pitch_rate=push, terminal_equality=terminal,
                       state_weight=list(state_weight), input_weight=input_weight,
                       closed_loop="first input of the exact (quadprog) solution applied")
    return stack(f"wip_balance_N{N}" + ("_terminal" if terminal else ""), qps, formulation)
