"""Preview control: gains against independent computations, closed loop against the batch LQ optimum."""

import numpy as np
import pytest

from pipeline.gait.preview_control import (
    augmented_system,
    cart_table_model,
    preview_control_gains,
    simulate_preview_control,
)

T, H = 0.005, 0.8767


def test_cart_table_model_integrates_constant_jerk_exactly():
    a, b, c = cart_table_model(T, H, gravity=9.81)
    x0 = np.array([0.1, 0.3, -0.7])
    jerk = 2.5
    x1 = a @ x0 + b * jerk
    # Exact integration of a constant jerk over T.
    assert x1[0] == pytest.approx(0.1 + 0.3 * T - 0.7 * T**2 / 2 + jerk * T**3 / 6, abs=1e-15)
    assert x1[1] == pytest.approx(0.3 - 0.7 * T + jerk * T**2 / 2, abs=1e-15)
    assert x1[2] == pytest.approx(-0.7 + jerk * T, abs=1e-15)
    # Cart-table ZMP p = c - (h / g) c_ddot.
    assert c @ x0 == pytest.approx(0.1 + H / 9.81 * 0.7)


def test_riccati_solution_matches_value_iteration():
    """scipy's DARE solution equals the fixed point of the Riccati recursion, iterated independently."""
    gains = preview_control_gains(T, H, 1.0, 1e-6, 1.6)
    a, b = augmented_system(T, H)
    q = np.diag([1.0, 0, 0, 0])
    p = q.copy()
    for _ in range(200000):
        s = 1e-6 + (b.T @ p @ b)[0, 0]
        p_next = a.T @ p @ a - (a.T @ p @ b) @ (b.T @ p @ a) / s + q
        if np.max(np.abs(p_next - p)) <= 1e-12 * np.max(np.abs(p_next)):
            p = p_next
            break
        p = p_next
    np.testing.assert_allclose(gains.riccati, p, rtol=1e-6, atol=1e-9)
    k = np.linalg.solve(1e-6 + b.T @ p @ b, b.T @ p @ a)[0]
    np.testing.assert_allclose([gains.integral_gain, *gains.state_gain], k, rtol=1e-6)


def test_closed_loop_is_stable_and_preview_gains_decay():
    gains = preview_control_gains(T, H)
    a, b = augmented_system(T, H)
    k = np.concatenate([[gains.integral_gain], gains.state_gain])
    assert np.max(np.abs(np.linalg.eigvals(a - b @ k[None, :]))) < 1.0
    # 1.6 s of preview: the last gain is a small fraction of the first (the window is long enough).
    assert abs(gains.preview_gains[-1]) < 0.02 * abs(gains.preview_gains[0])
    assert gains.preview_gains.size == 320


def _batch_lq(ref, q_err, r_jerk, n_pad=400):
    """Independent optimum: min sum_k q (C x_k - r_k)^2 + r (u_k - u_{k-1})^2 over all jerks, from rest at 0."""
    m = ref.size + n_pad
    r = np.concatenate([ref, np.full(n_pad, ref[-1])])
    a, b, c = cart_table_model(T, H)
    markov = [c @ np.linalg.matrix_power(a, i) @ b for i in range(m)]
    idx = np.arange(m)
    lag = idx[:, None] - 1 - idx[None, :]
    g = np.where(lag >= 0, np.array(markov)[np.clip(lag, 0, None)], 0.0)
    d = np.eye(m) - np.eye(m, k=-1)
    lhs = np.vstack([np.sqrt(q_err) * g, np.sqrt(r_jerk) * d])
    rhs = np.concatenate([np.sqrt(q_err) * r, np.zeros(m)])
    u = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    return g @ u, u


@pytest.mark.parametrize("offset", [0.0, 0.3])
def test_closed_loop_equals_batch_lq_optimum(offset):
    """When every reference change lies inside the first preview window (t < 1.6 s), the controller knows the
    whole future at every tick, so it must reproduce the full-knowledge LQ optimum, whatever the origin."""
    t = np.arange(800) * T
    ref = np.where(t < 0.6, 0.0, np.where(t < 0.7, (t - 0.6) / 0.1 * 0.1, 0.1))
    ref[t >= 1.3] = -0.05
    traj = simulate_preview_control(preview_control_gains(T, H), ref + offset)
    zmp, jerk = _batch_lq(ref, 1.0, 1e-6)
    np.testing.assert_allclose(traj.zmp, zmp[: ref.size] + offset, atol=1e-8)
    np.testing.assert_allclose(traj.jerk, jerk[: ref.size], atol=1e-3 * np.abs(jerk).max())


def test_tracking_two_axes_and_steady_state():
    n = 1200
    t = np.arange(n) * T
    ref = np.stack([np.clip((t - 1.0) / 0.1, 0, 1) * 0.2, 0.085 - np.clip((t - 1.5) / 0.1, 0, 1) * 0.085], 1)
    traj = simulate_preview_control(preview_control_gains(T, H), ref)
    assert traj.com.shape == (n, 3, 2) and traj.zmp.shape == (n, 2)
    err = np.abs(traj.zmp - ref)
    # 20 cm in 0.1 s asks the ZMP to move at 2 m/s: centimetre-level lag during transfers, none elsewhere.
    assert err.max() < 0.015
    assert err[t > 3.0].max() < 1e-4
    # Integral action: at rest again after 3.5 s of constant reference.
    np.testing.assert_allclose(traj.com[-1, 0], ref[-1], atol=1e-4)
    np.testing.assert_allclose(traj.com[-1, 1:], 0.0, atol=1e-3)
    # The x axis alone gives the same result (axes are independent).
    alone = simulate_preview_control(preview_control_gains(T, H), ref[:, 0])
    np.testing.assert_allclose(alone.zmp, traj.zmp[:, 0], atol=1e-12)
