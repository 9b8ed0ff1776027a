import numpy as np
import pytest

from wmr_baselines.mpc import extrapolated_reference
from wmr_baselines.reference_ahead import reference_ahead
from wmr_gym.observation import Obs


def on_a_circle(radius: float, speed: float, rows: int = 1) -> np.ndarray:
    """Observations of a reference at (radius, 0) on a circle about the origin, turning left at ``speed``."""
    obs = np.zeros((rows, len(Obs)))
    obs[:, [Obs.REF_VELOCITY_X, Obs.REF_VELOCITY_Y]] = 0.0, speed
    obs[:, [Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]] = -speed**2 / radius, 0.0
    return obs


def test_the_reference_ahead_is_exact_on_a_circle():
    radius, speed, t = 1.5, 1.2, np.array([0.05, 0.3, 0.45])
    angle = speed / radius * t
    dx, dy, vx, vy, ax, ay = (value[0] for value in reference_ahead(on_a_circle(radius, speed), t, substeps=64))
    np.testing.assert_allclose(np.stack((dx, dy)), radius * np.stack((np.cos(angle) - 1.0, np.sin(angle))), atol=1e-5)
    np.testing.assert_allclose(np.stack((vx, vy)), speed * np.stack((-np.sin(angle), np.cos(angle))), atol=1e-12)
    np.testing.assert_allclose(np.stack((ax, ay)), -speed**2 / radius * np.stack((np.cos(angle), np.sin(angle))), atol=1e-12)


def test_a_reference_at_rest_moves_by_half_its_acceleration_times_t_squared():
    obs = np.zeros((1, len(Obs)))
    obs[0, [Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]] = 0.4, -0.2
    dx, dy, vx, vy, ax, ay = (value[0, 0] for value in reference_ahead(obs, np.array([0.5])))
    assert (dx, dy, vx, vy, ax, ay) == pytest.approx((0.05, -0.025, 0.2, -0.1, 0.4, -0.2), abs=1e-15)


def test_times_per_row_are_the_shared_times_of_each_row():
    rng = np.random.default_rng(3)
    obs = rng.normal(size=(6, len(Obs)))
    shared = np.array([0.01, 0.04, 0.1])
    per_row = reference_ahead(obs, np.tile(shared, (6, 1)))
    for a, b in zip(reference_ahead(obs, shared), per_row, strict=True):
        np.testing.assert_array_equal(a, b)
    horizons = np.array([0.0, 0.01, 0.02, 0.03, 0.04, 0.05])
    alone = [reference_ahead(obs[i : i + 1], horizons[i : i + 1]) for i in range(6)]
    together = reference_ahead(obs, horizons[:, None])
    for i, row in enumerate(alone):
        for a, b in zip(row, together, strict=True):
            np.testing.assert_array_equal(a[0], b[i])


def test_the_mpcs_extrapolation_is_the_reference_ahead_positions():
    obs = np.random.default_rng(4).normal(size=(5, len(Obs)))
    t = np.array([0.02, 0.05, 0.11])
    dx, dy, *_ = reference_ahead(obs, t, substeps=8)
    np.testing.assert_array_equal(extrapolated_reference(obs, t), np.stack((dx, dy), axis=-1))
