"""Metrics of wmr_gym.metrics on hand-made episodes whose values are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_gym.metrics import EpisodeTrace, average_power, average_power_terms, episode_metrics, hold_to_horizon, mean_ci, mean_metrics

DT = 0.01
HORIZON = 1000


def trace(error, applied=None, wheels=None, horizon=HORIZON, terminated=False) -> EpisodeTrace:
    error = np.asarray(error, dtype=float)
    n = len(error)
    applied = np.ones((n, 2)) if applied is None else applied
    wheels = np.ones((n, 2)) if wheels is None else wheels
    return EpisodeTrace(error=error, applied=applied, wheel_speeds=wheels, dt=DT, horizon=horizon, terminated=terminated)


def test_constant_error_integrates_to_error_times_horizon():
    error = np.tile([0.3, -0.2], (HORIZON + 1, 1))
    m = episode_metrics(trace(error))
    t_f = HORIZON * DT
    assert m["iae_x"] == pytest.approx(0.3 * t_f, rel=1e-12)
    assert m["iae_y"] == pytest.approx(0.2 * t_f, rel=1e-12)
    assert m["iae"] == pytest.approx(0.5 * t_f, rel=1e-12)
    assert m["max_error"] == pytest.approx(np.hypot(0.3, 0.2))
    assert m["rms_error_last_half"] == pytest.approx(np.hypot(0.3, 0.2))
    assert m["diverged"] is False and m["steps"] == HORIZON


def test_ramp_error_integrates_to_half_slope_times_horizon_squared():
    t = np.arange(HORIZON + 1) * DT
    error = np.stack((0.4 * t, -1.5 * t), axis=1)
    m = episode_metrics(trace(error))
    t_f = HORIZON * DT
    assert m["iae_x"] == pytest.approx(0.4 * t_f**2 / 2, rel=1e-12)
    assert m["iae_y"] == pytest.approx(1.5 * t_f**2 / 2, rel=1e-12)
    speed = np.hypot(0.4, 1.5)
    assert m["max_error"] == pytest.approx(speed * t_f)
    half = t[t >= t_f / 2]
    assert m["rms_error_last_half"] == pytest.approx(speed * np.sqrt(np.mean(half**2)))


def test_diverged_episode_holds_its_last_error_to_the_horizon():
    ended = 300
    t = np.arange(ended + 1) * DT
    error = np.stack((2.0 * t, np.zeros_like(t)), axis=1)  # reaches 6 m at t = 3 s
    m = episode_metrics(trace(error, terminated=True))
    t_k, t_f = ended * DT, HORIZON * DT
    assert m["iae_x"] == pytest.approx(2.0 * t_k**2 / 2 + 2.0 * t_k * (t_f - t_k), rel=1e-12)
    assert m["diverged"] is True and m["steps"] == ended
    assert m["rms_error_last_half"] == pytest.approx(2.0 * t_k)  # the held error fills the last half
    full = trace(hold_to_horizon(error, HORIZON))
    assert m["iae"] == pytest.approx(episode_metrics(full)["iae"], rel=1e-12)


def test_diverged_iae_equals_an_independent_integral_of_the_held_errors():
    error = np.cumsum(np.random.default_rng(3).normal(0, 0.05, size=(HORIZON + 1, 2)), axis=0)
    for ended in (1, 400, 999):
        shortened = episode_metrics(trace(error[: ended + 1], terminated=True))["iae"]
        held = np.concatenate((error[: ended + 1], np.repeat(error[ended : ended + 1], HORIZON - ended, axis=0)))
        assert shortened == pytest.approx(_trapezoid(np.abs(held)), rel=1e-12)


def test_the_last_half_starts_at_the_sample_at_half_the_horizon():
    """rms_error_last_half over t_k >= t_f / 2: with H = 4, the samples k = 2, 3, 4; max_error over all."""
    error = np.array([[9.0, 0.0], [0.0, 5.0], [3.0, 4.0], [0.0, 0.0], [0.0, 0.0]])
    m = episode_metrics(trace(error, horizon=4))
    assert m["rms_error_last_half"] == pytest.approx(math.sqrt(25.0 / 3), rel=1e-12)
    assert m["max_error"] == 9.0
    odd = episode_metrics(trace(error[:4], horizon=3))  # H = 3: t_k >= 1.5 dt, the samples k = 2, 3
    assert odd["rms_error_last_half"] == pytest.approx(math.sqrt(25.0 / 2), rel=1e-12)


@pytest.mark.parametrize(
    ("changes", "word"),
    [
        ({"error": np.zeros((1, 2)), "applied": np.zeros((1, 2)), "wheel_speeds": np.zeros((1, 2)), "horizon": 0}, "at least 2 samples"),
        ({"error": np.zeros((3, 3))}, "error must have shape"),
        ({"wheel_speeds": np.zeros((3, 2, 1))}, "wheel_speeds must have shape"),
        ({"applied": np.zeros((4, 2))}, "applied must have shape"),
        ({"wheel_speeds": np.full((3, 2), np.inf)}, "wheel_speeds must be finite"),
        ({"dt": 0.0}, "dt"),
        ({"dt": math.nan}, "dt"),
        ({"dt": "0.01"}, "dt"),
        ({"horizon": 1}, "horizon"),
        ({"horizon": 2.0}, "horizon"),
    ],
)
def test_a_trace_refuses_what_is_not_an_episode(changes, word):
    fields = {"error": np.zeros((3, 2)), "applied": np.zeros((3, 2)), "wheel_speeds": np.zeros((3, 2)), "dt": DT, "horizon": 2,
              "terminated": False} | changes  # fmt: skip
    with pytest.raises(ValueError, match=word):
        EpisodeTrace(**fields)
    accepted = EpisodeTrace(**(fields | {"error": np.zeros((3, 2)), "applied": np.zeros((3, 2)), "wheel_speeds": np.zeros((3, 2)),
                                         "dt": DT, "horizon": 2}))  # fmt: skip
    assert accepted.steps == 2 and accepted.error.dtype == np.float64


def test_holding_to_the_horizon_repeats_the_last_row_and_refuses_a_shorter_horizon():
    error = np.array([[1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(hold_to_horizon(error, 3), [[1.0, 2.0], [3.0, 4.0], [3.0, 4.0], [3.0, 4.0]])
    np.testing.assert_array_equal(hold_to_horizon(error, 1), error)
    with pytest.raises(ValueError, match="horizon"):
        hold_to_horizon(error, 0)


def _trapezoid(magnitude: np.ndarray) -> float:
    """Independent trapezoid: an explicit loop over the periods."""
    total = 0.0
    for k in range(1, len(magnitude)):
        total += DT * (magnitude[k].sum() + magnitude[k - 1].sum()) / 2
    return total


def test_p_avg_wheel_effort_and_chattering_on_a_known_command_sequence():
    n = 200
    v = 1.0 + 0.01 * (np.arange(n + 1) % 2)  # v' = +-1 m/s^2 every period
    omega = np.full(n + 1, 2.0)
    omega[0] = 0.0  # one jump of 2 rad/s in the first period
    applied = np.stack((v, omega), axis=1)
    wheels = np.tile([3.0, 4.0], (n + 1, 1))
    m = episode_metrics(trace(np.zeros((n + 1, 2)), applied, wheels, horizon=n))
    assert m["p_avg"] == pytest.approx(1.0 + 4.0, rel=1e-9)  # (v')^2 = 1, omega^2 = 4
    assert m["wheel_effort"] == pytest.approx((9.0 + 16.0) / 2)
    assert m["chattering"] == pytest.approx((n * 0.01 + 2.0) / (n * DT), rel=1e-9)
    explicit = np.mean([((v[k] - v[k - 1]) / DT) ** 2 + omega[k] ** 2 for k in range(1, n + 1)])
    assert m["p_avg"] == pytest.approx(explicit, rel=1e-12)


def test_wheel_effort_is_the_mean_square_over_the_periods_run_not_the_row_before_the_episode():
    """wheel_effort = 1/N sum_{k=1}^N (omega_r(k)^2 + omega_l(k)^2) / 2: row 0 holds the speeds before
    the episode, which no period of it ran."""
    wheels = np.array([[50.0, -50.0], [1.0, 2.0], [3.0, -4.0], [0.0, 6.0]])
    m = episode_metrics(trace(np.zeros((4, 2)), wheels=wheels, horizon=3))
    assert m["wheel_effort"] == pytest.approx(((1 + 4) + (9 + 16) + (0 + 36)) / 2 / 3, rel=1e-12)


def test_constant_commands_have_zero_chattering_and_p_avg_omega_squared():
    applied = np.tile([1.0, 1.0], (HORIZON + 1, 1))
    m = episode_metrics(trace(np.zeros((HORIZON + 1, 2)), applied))
    assert m["chattering"] == 0.0
    assert m["p_avg"] == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("values", "word"), [([], "values"), ([1.0, np.nan], "values")]
)  # fmt: skip
def test_ci_rejects_bad_samples(values, word):
    with pytest.raises(ValueError, match=word):
        mean_ci(values)


def test_trace_rejects_non_finite_or_misshaped_input():
    with pytest.raises(ValueError, match="error"):
        trace([[0.0, 0.0], [np.nan, 0.0]])
    with pytest.raises(ValueError, match="applied"):
        trace(np.zeros((3, 2)), applied=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="horizon"):
        trace(np.zeros((3, 2)), horizon=1)


def test_p_avg_is_the_sum_of_its_speed_rate_and_turn_rate_parts():
    applied = np.stack((np.linspace(0.0, 2.0, 101), np.full(101, 3.0)), axis=1)  # v' = 2 m/s^2, omega = 3 rad/s
    rate_part, turn_part = average_power_terms(applied, DT)
    assert rate_part == pytest.approx(4.0) and turn_part == pytest.approx(9.0)
    assert average_power(applied, DT) == pytest.approx(13.0)
    turning = np.array([[1.0, 7.0], [1.0, 3.0], [1.0, 1.0]])  # omega(k) for k = 1, 2: 3 and 1; row 0 is before the episode
    assert average_power_terms(turning, DT) == (0.0, pytest.approx(5.0))


def test_mean_metrics_refuses_no_episodes():
    with pytest.raises(ValueError, match="metrics must hold at least one"):
        mean_metrics([])
