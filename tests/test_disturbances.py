"""wmr_gym.disturbances: the wind against its closed form and its integral, the slip of eq. 24, the draws
of the random scenario against the ranges their docstring states."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats

from wmr_gym import disturbances
from wmr_gym.disturbances import WIND_COMPONENTS, DisturbanceRanges
from wmr_gym.numerics import robot_slice, single_robot
from wmr_gym.sampling import UniformDraws


def drawn(n: int, difficulty: float = 1.0, seed: int = 0, ranges: DisturbanceRanges | None = None) -> disturbances.Disturbance:
    block = np.random.default_rng(seed).random((n, disturbances.SAMPLE_DRAWS))
    return disturbances.sample(UniformDraws(block), difficulty, ranges or DisturbanceRanges())


def wind_by_hand(d: disturbances.Disturbance, robot: int, t: float) -> tuple[float, float]:
    """p(t) = sum_k (A_xk, A_yk) cos(W_k t + phi_k) (eq. 23, 39), for one robot of arrays (K, N)."""
    phases = [d.wind_frequency[k][robot] * t + d.wind_phase[k][robot] for k in range(WIND_COMPONENTS)]
    return (sum(d.wind_x[k][robot] * math.cos(p) for k, p in enumerate(phases)),
            sum(d.wind_y[k][robot] * math.cos(p) for k, p in enumerate(phases)))  # fmt: skip


def test_the_paper_wind_is_3_cos_2t_on_both_axes():
    d = disturbances.paper(3)
    t = np.array([0.0, 0.4, 2.5])
    wind_x, wind_y = d.wind(t)
    np.testing.assert_allclose(wind_x, 3.0 * np.cos(2.0 * t), atol=1e-12)
    np.testing.assert_allclose(wind_y, 3.0 * np.cos(2.0 * t), atol=1e-12)
    assert (d.k_t[0], d.k_s[0], d.omega_s[0]) == (0.3, 0.3, 2.0)
    np.testing.assert_array_equal(disturbances.nominal(2).wind(t[:2]), np.zeros((2, 2)))


def test_the_fixed_disturbances_are_one_robot_unless_asked_for_more():
    assert [len(d(*n).k_t) for d in (disturbances.paper, disturbances.nominal) for n in ((), (4,))] == [1, 4, 1, 4]


def test_a_constant_disturbance_is_one_wind_component_with_its_own_amplitude_per_axis():
    d = disturbances.constant(2, k_t=0.1, k_s=-0.2, omega_s=0.5, wind=(1.0, -2.0), wind_frequency=1.5)
    t = np.array([0.0, 0.8])
    np.testing.assert_allclose(d.wind(t), [np.cos(1.5 * t), -2.0 * np.cos(1.5 * t)], atol=1e-15)
    np.testing.assert_array_equal([d.k_t, d.k_s, d.omega_s], [[0.1, 0.1], [-0.2, -0.2], [0.5, 0.5]])


def test_wind_is_its_sum_of_cosines_for_a_batch_and_for_one_robot():
    d = drawn(6, difficulty=2.0, seed=3)
    t = np.linspace(0.3, 7.0, 6)
    wind_x, wind_y = d.wind(t)
    for robot in range(6):
        expected = wind_by_hand(d, robot, t[robot])
        assert (wind_x[robot], wind_y[robot]) == pytest.approx(expected, abs=1e-12)
        assert single_robot(robot_slice(d, [robot])).wind(float(t[robot])) == pytest.approx(expected, abs=1e-12)
    assert np.abs(wind_x).max() > 0.5, "too little wind to test"


def test_wind_displacement_is_the_integral_of_the_wind():
    d = drawn(4, seed=5)
    t0, t1 = np.array([0.0, 1.0, 3.7, 9.9]), np.array([0.01, 2.5, 3.71, 12.0])
    drift_x, drift_y = d.wind_displacement(t0, t1)
    for robot in range(4):
        for axis, drift in enumerate((drift_x, drift_y)):
            exact, _ = integrate.quad(lambda t, a=axis, r=robot: wind_by_hand(d, r, t)[a], t0[robot], t1[robot], epsabs=1e-13)
            assert drift[robot] == pytest.approx(exact, rel=1e-9, abs=1e-13)
            single = single_robot(robot_slice(d, [robot])).wind_displacement(float(t0[robot]), float(t1[robot]))[axis]
            assert single == pytest.approx(exact, rel=1e-9, abs=1e-13)


def test_slip_velocities_are_the_ratios_of_eq_24_times_the_applied_speed():
    d = drawn(3, seed=1)
    v = np.array([1.5, -0.5, 0.0])
    v_t, v_s = d.slip_velocities(v)
    np.testing.assert_array_equal(v_t, d.k_t * v)
    np.testing.assert_array_equal(v_s, d.k_s * v)


@pytest.mark.parametrize("difficulty", [0.5, 1.0, 3.0])
def test_random_draws_are_uniform_over_the_documented_ranges_scaled_by_the_difficulty(difficulty):
    """k_t, k_s uniform in +-max_slip_ratio d, omega_s in +-max_angular_slip d, each wind component's speed
    uniform in [0, max_wind_speed d / K] along a uniform direction, frequency uniform in wind_frequency
    (not scaled), phase uniform in [0, 2 pi)."""
    ranges = DisturbanceRanges(max_slip_ratio=0.4, max_angular_slip=1.5, max_wind_speed=6.0, wind_frequency=(0.7, 2.0))
    n = 4000
    d = drawn(n, difficulty, seed=11, ranges=ranges)
    speed = np.hypot(d.wind_x, d.wind_y)  # (K, n)
    direction = np.arctan2(d.wind_y, d.wind_x) % (2 * np.pi)
    uniform = {
        "k_t": (d.k_t, -0.4 * difficulty, 0.4 * difficulty),
        "k_s": (d.k_s, -0.4 * difficulty, 0.4 * difficulty),
        "omega_s": (d.omega_s, -1.5 * difficulty, 1.5 * difficulty),
        "speed": (speed.ravel(), 0.0, 6.0 * difficulty / WIND_COMPONENTS),
        "direction": (direction.ravel(), 0.0, 2 * np.pi),
        "frequency": (np.asarray(d.wind_frequency).ravel(), 0.7, 2.0),
        "phase": (np.asarray(d.wind_phase).ravel(), 0.0, 2 * np.pi),
    }
    for name, (values, low, high) in uniform.items():
        assert low <= values.min() and values.max() <= high, name
        assert stats.kstest(values, stats.uniform(low, high - low).cdf).pvalue > 1e-3, name
    assert abs(np.corrcoef(d.k_t, d.k_s)[0, 1]) < 0.1  # independent draws
    for per_component in (speed, direction):  # each wind component drawn on its own
        assert abs(np.corrcoef(per_component[0], per_component[1])[0, 1]) < 0.1
    np.testing.assert_array_equal(drawn(5, 0.0).wind(np.ones(5)), np.zeros((2, 5)))  # difficulty 0: no wind


def test_dropping_the_windless_components_keeps_every_component_with_wind_on_either_axis():
    d = disturbances.Disturbance(0.1, -0.2, 0.5, (0.0, 1.5, 0.0), (2.0, 0.0, 0.0), (0.7, 1.3, 2.0), (0.2, 0.9, 0.0))
    lean = d.without_idle_components()
    assert (lean.wind_x, lean.wind_y, lean.wind_frequency, lean.wind_phase) == ((0.0, 1.5), (2.0, 0.0), (0.7, 1.3), (0.2, 0.9))
    assert (lean.k_t, lean.k_s, lean.omega_s) == (0.1, -0.2, 0.5)
    for t in (0.0, 1.7, 6.2):
        assert lean.wind(t) == pytest.approx(d.wind(t), abs=1e-15)
        assert lean.wind_displacement(t, t + 0.3) == pytest.approx(d.wind_displacement(t, t + 0.3), abs=1e-15)
