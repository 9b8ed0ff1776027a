"""wmr_gym.trajectories: each shape against its closed form, the derivatives against the positions, the
random draws against the ranges ReferenceRanges states, and the single-robot form against the batch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_gym import trajectories
from wmr_gym.numerics import robot_slice, single_robot
from wmr_gym.sampling import UniformDraws
from wmr_gym.trajectories import COMPONENTS, ReferenceRanges

T = np.linspace(0.0, 9.0, 10)


def batch_of(reference: trajectories.Reference, t: np.ndarray) -> np.ndarray:
    """(6, n) positions, velocities and accelerations of n robots each at its own time."""
    return np.array(reference.evaluate(t))


def drawn(n: int, shapes: tuple[str, ...], seed: int = 0, ranges: ReferenceRanges | None = None) -> trajectories.Reference:
    block = np.random.default_rng(seed).random((n, trajectories.SAMPLE_DRAWS))
    return trajectories.sample(UniformDraws(block), shapes, ranges or ReferenceRanges())


def test_the_paper_reference_is_the_unit_circle_of_eq_40():
    x, y, vx, vy, ax, ay = batch_of(trajectories.paper(len(T)), T)
    np.testing.assert_allclose([x, y, vx, vy, ax, ay], [np.cos(T), np.sin(T), -np.sin(T), np.cos(T), -np.cos(T), -np.sin(T)], atol=1e-12)


def test_the_paper_reference_is_one_robot_unless_asked_for_more():
    assert (len(trajectories.paper().offset_x), len(trajectories.paper(3).offset_x)) == (1, 3)


@pytest.mark.parametrize("rate", [0.7, -1.3])
def test_a_circle_has_its_radius_speed_phase_and_turning_direction(rate):
    n = len(T)
    radius, phase = np.full(n, 1.8), np.full(n, 0.4)
    x, y, vx, vy, ax, ay = batch_of(trajectories.circle(radius, np.full(n, rate), phase), T)
    np.testing.assert_allclose([x, y], [1.8 * np.cos(rate * T + 0.4), 1.8 * np.sin(rate * T + 0.4)], atol=1e-12)
    np.testing.assert_allclose(np.hypot(vx, vy), 1.8 * abs(rate), rtol=1e-12)
    np.testing.assert_allclose(x * vy - y * vx, 1.8**2 * rate, rtol=1e-12)  # counter-clockwise for rate > 0
    np.testing.assert_allclose([ax, ay], [-(rate**2) * x, -(rate**2) * y], atol=1e-12)  # centripetal


def test_a_figure8_is_gerono_s_lemniscate():
    n = len(T)
    a, b, w, phi = 1.5, 0.8, 0.6, 0.3
    x, y, vx, vy, ax, ay = batch_of(trajectories.figure8(np.full(n, a), np.full(n, b), np.full(n, w), np.full(n, phi)), T)
    s = w * T + phi
    np.testing.assert_allclose([x, y], [a * np.sin(s), b / 2 * np.sin(2 * s)], atol=1e-12)
    np.testing.assert_allclose([vx, vy], [a * w * np.cos(s), b * w * np.cos(2 * s)], atol=1e-12)
    np.testing.assert_allclose([ax, ay], [-a * w**2 * np.sin(s), -2 * b * w**2 * np.sin(2 * s)], atol=1e-12)


@pytest.mark.parametrize("shape", trajectories.TRAJECTORIES)
def test_velocity_and_acceleration_are_the_derivatives_of_the_position(shape):
    n, h = 40, 1e-4
    ref = drawn(n, (shape,), seed=2)
    t = np.linspace(0.0, 10.0, n)
    before, now, after = batch_of(ref, t - h), batch_of(ref, t), batch_of(ref, t + h)
    np.testing.assert_allclose(now[2:4], (after[0:2] - before[0:2]) / (2 * h), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(now[4:6], (after[2:4] - before[2:4]) / (2 * h), rtol=1e-6, atol=1e-6)


def test_random_smooth_speed_stays_in_the_band_ranges_states():
    """Speed in [(1 - sqrt(2) q) s, (1 + sqrt(2) q) s] for the drift speed s and q = wiggle_share."""
    n, q = 300, 0.5
    ranges = ReferenceRanges(speed=(0.8, 1.2), wiggle_share=q)
    ref = drawn(n, ("random_smooth",), seed=4, ranges=ranges)
    drift = np.hypot(ref.drift_x, ref.drift_y)
    assert drift.min() >= 0.8 and drift.max() <= 1.2
    for t in np.linspace(0.0, 30.0, 16):
        _, _, vx, vy, _, _ = batch_of(ref, np.full(n, t))
        speed = np.hypot(vx, vy)
        assert np.all(speed >= (1 - math.sqrt(2) * q) * drift - 1e-12) and np.all(speed <= (1 + math.sqrt(2) * q) * drift + 1e-12)
    wiggle = np.abs(ref.amplitude_x * ref.frequency_x).sum(axis=0)  # the speed amplitudes of one axis
    assert wiggle.max() <= q * drift.max() and wiggle.max() > 0.8 * q * 0.8, "the shares never approach wiggle_share"
    frequencies = np.concatenate((ref.frequency_x.ravel(), ref.frequency_y.ravel()))
    assert frequencies.min() >= 0.2 and frequencies.max() <= 1.0


def test_the_draws_pick_each_shape_evenly_with_its_ranges_and_both_directions():
    n = 3000
    ranges = ReferenceRanges(speed=(0.6, 1.4), circle_radius=(0.7, 1.9), figure8_size=(1.1, 2.3), figure8_rate=(0.2, 0.9))
    ref = drawn(n, trajectories.TRAJECTORIES, seed=8, ranges=ranges)
    random_smooth = ref.drift_x != 0.0
    figure8 = ~random_smooth & np.isclose(ref.frequency_y[0], 2 * ref.frequency_x[0])
    circle = ~random_smooth & ~figure8
    for chosen in (circle, figure8, random_smooth):
        assert chosen.mean() == pytest.approx(1 / 3, abs=0.04)
    radius, rate = ref.amplitude_x[0, circle], ref.frequency_x[0, circle]
    assert radius.min() >= 0.7 and radius.max() <= 1.9
    assert (radius * np.abs(rate)).min() >= 0.6 and (radius * np.abs(rate)).max() <= 1.4  # the circle's speed
    width, height, rate_8 = ref.amplitude_x[0, figure8], 2 * ref.amplitude_y[0, figure8], ref.frequency_x[0, figure8]
    assert min(width.min(), height.min()) >= 1.1 and max(width.max(), height.max()) <= 2.3
    assert np.abs(rate_8).min() >= 0.2 and np.abs(rate_8).max() <= 0.9
    for rates in (rate, rate_8):
        assert (rates > 0).mean() == pytest.approx(0.5, abs=0.06)  # either direction
    assert np.all(ref.amplitude_x[1:, ~random_smooth] == 0.0) and np.all(ref.drift_y[~random_smooth] == 0.0)
    only = drawn(50, ("figure8",), seed=1)
    assert np.allclose(only.frequency_y[0], 2 * only.frequency_x[0]) and np.all(only.drift_x == 0.0)


def test_one_robot_without_idle_components_follows_the_batch():
    n = 9
    ref = drawn(n, trajectories.TRAJECTORIES, seed=6)
    t = np.linspace(0.5, 8.0, n)
    expected = batch_of(ref, t)
    for robot in range(n):
        single = single_robot(robot_slice(ref, [robot]))
        lean = single.without_idle_components()
        kept = sum(a != 0.0 for a in single.amplitude_x) + sum(a != 0.0 for a in single.amplitude_y)
        assert len(lean.amplitude_x) + len(lean.amplitude_y) == kept
        for reference in (single, lean):
            np.testing.assert_allclose(reference.evaluate(float(t[robot])), expected[:, robot], rtol=1e-12, atol=1e-12)
    assert len(single_robot(robot_slice(trajectories.paper(1), [0])).without_idle_components().amplitude_x) == 1 < COMPONENTS


def test_a_reference_without_any_sinusoid_on_an_axis_keeps_its_drift_alone():
    line = trajectories.Reference(1.0, -2.0, 0.5, 0.0, (0.0, 0.0, 0.0), (0.3, 0.0, 0.0), (1.0, 1.0, 1.0), (2.0, 1.0, 1.0),
                                  (0.0, 0.0, 0.0), (0.1, 0.0, 0.0))  # fmt: skip
    lean = line.without_idle_components()
    assert (lean.amplitude_x, lean.amplitude_y) == ((), (0.3,))
    for t in (0.0, 2.5):
        assert lean.evaluate(t) == pytest.approx(line.evaluate(t), abs=1e-15)
    assert lean.evaluate(2.0)[0] == pytest.approx(2.0)  # x_r = 1 + 0.5 t
    still = trajectories.Reference(1.0, -2.0, 0.5, 0.0, (0.2, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (2.0, 1.0, 1.0),
                                   (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)).without_idle_components()  # fmt: skip
    assert (still.amplitude_y, still.evaluate(1.0)[1]) == ((), -2.0)


def test_phases_and_headings_are_uniform_on_a_full_turn():
    """Every drawn phase (circle, figure eight, each random-smooth sinusoid) and the random drift's heading are
    uniform on [0, 2 pi), as sample() and random_smooth() state: a Kolmogorov-Smirnov test at a fixed seed."""
    from scipy import stats

    ref = drawn(3000, trajectories.TRAJECTORIES, seed=11)
    random_smooth = ref.drift_x != 0.0
    figure8 = ~random_smooth & np.isclose(ref.frequency_y[0], 2 * ref.frequency_x[0])
    circle = ~random_smooth & ~figure8
    angles = {
        "circle phase": ref.phase_x[0, circle],
        "figure8 phase": ref.phase_x[0, figure8] + 0.5 * np.pi,
        "drift heading": np.arctan2(ref.drift_y[random_smooth], ref.drift_x[random_smooth]) % (2 * np.pi),
        "wiggle phases x": ref.phase_x[:, random_smooth].ravel(),
        "wiggle phases y": ref.phase_y[:, random_smooth].ravel(),
    }
    for name, angle in angles.items():
        assert angle.min() >= 0.0 and angle.max() < 2 * np.pi, name
        assert stats.kstest(angle, stats.uniform(0.0, 2 * np.pi).cdf).pvalue > 1e-3, name
