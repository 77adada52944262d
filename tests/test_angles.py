"""Plane angles: wrapping to [-pi, pi) and the short-way mean of two yaws."""

import numpy as np
import pytest

from pipeline.angles import mean_yaw, wrap


def test_wrap_lands_in_the_half_open_interval():
    assert wrap(1.5 * np.pi) == pytest.approx(-0.5 * np.pi)
    assert wrap(np.pi) == pytest.approx(-np.pi) and wrap(-np.pi) == pytest.approx(-np.pi)
    angles = np.linspace(-20.0, 20.0, 4001)
    w = wrap(angles)
    assert np.all((w >= -np.pi) & (w < np.pi))
    np.testing.assert_allclose(np.exp(1j * w), np.exp(1j * angles), atol=1e-12)  # the same direction


def test_the_mean_of_two_yaws_goes_the_short_way_round():
    assert mean_yaw(0.4, 0.2) == pytest.approx(0.3)
    assert abs(np.exp(1j * mean_yaw(3.1, -3.1)) - (-1.0)) < 1e-12  # across pi: pi, not 0
    rng = np.random.default_rng(7)
    for a, b in rng.uniform(-10, 10, (200, 2)):  # independent: the direction of the sum of the unit vectors
        if abs(np.exp(1j * a) + np.exp(1j * b)) > 1e-6:
            assert abs(np.exp(1j * mean_yaw(a, b)) - np.exp(1j * np.angle(np.exp(1j * a) + np.exp(1j * b)))) < 1e-9
