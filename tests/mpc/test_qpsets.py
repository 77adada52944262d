"""The QP-sequence generators against step-by-step simulations of their models, and their file format."""

import numpy as np
import pytest
import scipy.signal

from pipeline.mpc.qpsets import lipm, wip
from pipeline.mpc.qpsets.qpfile import read_qp_sequence, write_qp_sequence
from tests.conftest import edit_sealed


def test_lipm_prediction_matrices_match_a_simulation_of_the_triple_integrator():
    N, T, h = 16, 0.1, 0.8
    P_zs, P_zu = lipm.prediction_matrices(N, T, h)
    A, B = lipm.step_dynamics(T)
    rng = np.random.default_rng(0)
    state, jerks = rng.normal(size=3), rng.normal(size=N)
    x, zmp = state.copy(), []
    for u in jerks:  # x' = A x + B u, z = c - h / g c_ddot, from the continuous model integrated exactly
        x = A @ x + B * u
        zmp.append(x[0] - h / 9.81 * x[2])
    np.testing.assert_allclose(P_zs @ state + P_zu @ jerks, zmp, rtol=1e-12, atol=1e-12)
    # exact integration of a constant jerk over T: c += c_dot T + c_ddot T^2 / 2 + u T^3 / 6
    np.testing.assert_allclose(B, [T**3 / 6, T**2 / 2, T])


def test_wheeled_pendulum_model_matches_scipy_and_its_prediction_a_simulation():
    T, length = 0.02, 0.5
    A, B = wip.discrete_model(T, length)
    Ac = np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 9.81 / length, 0]])
    Ad, Bd, *_ = scipy.signal.cont2discrete((Ac, np.array([[0], [1], [0], [-1 / length]]), np.eye(4),
                                             np.zeros((4, 1))), T, method="zoh")
    np.testing.assert_allclose(A, Ad, atol=1e-13)
    np.testing.assert_allclose(B, Bd[:, 0], atol=1e-13)
    Phi, Gamma = wip.prediction(A, B, 10)
    rng = np.random.default_rng(1)
    s0, U = rng.normal(size=4), rng.normal(size=10)
    s = s0.copy()
    for i in range(10):
        s = A @ s + B * U[i]
        np.testing.assert_allclose(Phi[i] @ s0 + Gamma[i] @ U, s, rtol=1e-12, atol=1e-12)


def test_generated_sequences_are_closed_loops_of_their_controllers():
    seq = lipm.sagittal_walk(count=8)
    assert len(seq) == 8 and seq.n == 16 and seq.G.shape == (8, 32, 16)
    np.testing.assert_array_equal(seq.G[0, 16:], -seq.G[0, :16])  # one-sided rows that pair up
    assert not np.allclose(seq.q[0], seq.q[1])  # the state moves between instants
    planar = lipm.planar_walk(count=2)
    assert planar.G.shape == (2, 64, 32)
    bal = wip.balance(count=3, terminal=True)
    assert bal.A.shape == (3, 4, 50) and np.all(bal.lb == -3.0) and np.all(bal.ub == 3.0)


def test_qp_file_round_trip_and_bad_files(tmp_path):
    seq = wip.balance(count=2, terminal=True)
    path = write_qp_sequence(seq, tmp_path / "bal.h5")
    back = read_qp_sequence(path)
    assert back.name == seq.name and back.formulation == seq.formulation and back.G is None
    for key in ("P", "q", "A", "b", "lb", "ub"):
        np.testing.assert_array_equal(getattr(back, key), getattr(seq, key))
    assert back.problem(1).P.shape == (50, 50)
    with edit_sealed(path) as f:
        f["q"][0, 0] = np.nan
    with pytest.raises(ValueError, match="'q' has non-finite"):
        read_qp_sequence(path)
    with edit_sealed(path) as f:
        f.attrs["schema"] = "other"
    with pytest.raises(ValueError, match="not a blink QP sequence file"):
        read_qp_sequence(path)
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    with pytest.raises(ValueError, match="not a readable HDF5"):
        read_qp_sequence(tmp_path / "junk.h5")
