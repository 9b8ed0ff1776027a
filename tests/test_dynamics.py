"""The uncertain kinematics (eq. 23) against independent computations."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wmr_gym import disturbances
from wmr_gym.dynamics import RobotGeometry, advance_pose, apply_wheel_limits, body_to_wheels, ground_velocity, wheels_to_body
from wmr_gym.numerics import robot_slice, single_robot

DT = 0.01


def varied_actions(steps: int) -> np.ndarray:
    t = np.arange(steps) * DT
    v = 1.0 + 0.8 * np.sin(1.3 * t) + 0.3 * np.sign(np.sin(5.0 * t))
    omega = 1.5 * np.cos(0.7 * t) - 0.5 * (t > 5.0)
    omega[400:420] = -2.1  # a sharp turn, and a reversal of v through zero
    v[600:650] = -0.4
    omega[700:710] = 0.0  # straight segment: Omega = -omega_s exactly cancels below
    return np.stack((v, omega), axis=1)


def eq23(t, state, v, omega, dist):
    """eq. 23 written out from the paper, independent of wmr_gym.dynamics."""
    x, y, th = state
    v_t, v_s = dist.k_t * v, dist.k_s * v
    px = sum(dist.wind_x[k] * math.cos(dist.wind_frequency[k] * t + dist.wind_phase[k]) for k in range(len(dist.wind_x)))
    py = sum(dist.wind_y[k] * math.cos(dist.wind_frequency[k] * t + dist.wind_phase[k]) for k in range(len(dist.wind_y)))
    return [
        math.cos(th) * v + v_t * math.cos(th) + v_s * math.sin(th) + px,
        math.sin(th) * v + v_t * math.sin(th) - v_s * math.cos(th) + py,
        omega + dist.omega_s,
    ]


@pytest.mark.parametrize("make_disturbance", [disturbances.paper, disturbances.nominal])
def test_exact_step_matches_solve_ivp_over_10_s(make_disturbance):
    dist = single_robot(make_disturbance(1))
    actions = varied_actions(1000)
    actions[700:710, 1] = -dist.omega_s
    pose = (1.0, 0.0, math.pi / 2)
    reference = np.array(pose)
    for k, (v, omega) in enumerate(actions):
        t0 = k * DT
        pose = advance_pose(*pose, float(v), float(omega), dist, t0, DT)
        sol = solve_ivp(eq23, (t0, t0 + DT), reference, args=(v, omega, dist), rtol=1e-10, atol=1e-12, method="DOP853")
        reference = sol.y[:, -1]
    assert np.hypot(pose[0] - reference[0], pose[1] - reference[1]) < 1e-6
    assert abs(pose[2] - reference[2]) < 1e-9


def test_array_and_scalar_steps_agree():
    rng = np.random.default_rng(3)
    from wmr_gym.sampling import UniformDraws

    dist = disturbances.sample(UniformDraws(rng.random((5, disturbances.SAMPLE_DRAWS))), 1.0, disturbances.DisturbanceRanges())
    x, y, th = rng.normal(size=(3, 5))
    v, omega = rng.normal(size=(2, 5))
    omega[0] = -dist.omega_s[0]  # straight-line limit
    t = rng.uniform(0, 10, size=5)
    batch = advance_pose(x, y, th, v, omega, dist, t, DT)
    for i in range(5):
        robot = single_robot(robot_slice(dist, [i]))
        one = advance_pose(float(x[i]), float(y[i]), float(th[i]), float(v[i]), float(omega[i]), robot, float(t[i]), DT)
        np.testing.assert_allclose([b[i] for b in batch], one, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("k_s", [0.0, 0.3, -0.2])
def test_lateral_velocity_is_the_slip_of_eq23(k_s):
    """Without slip and wind the nonholonomic constraint eq. 4 holds; with lateral slip
    x' sin(th) - y' cos(th) = v_s = k_s v (eq. 23-24). Checked on the integrator's own displacement."""
    dist = single_robot(disturbances.constant(1, k_t=0.2, k_s=k_s, omega_s=0.7, wind=(0.0, 0.0), wind_frequency=1.0))
    rng = np.random.default_rng(0)
    h = 1e-6
    for _ in range(20):
        x, y, th, v, omega, t = rng.normal(size=6)
        x1, y1, th1 = advance_pose(x, y, th, v, omega, dist, t, h)
        mid = 0.5 * (th + th1)
        lateral = ((x1 - x) * math.sin(mid) - (y1 - y) * math.cos(mid)) / h
        assert lateral == pytest.approx(k_s * v, abs=1e-8)


def test_ground_velocity_is_the_derivative_of_the_step():
    dist = single_robot(disturbances.paper(1))
    h = 1e-6
    x, y, th, v, omega, t = 0.3, -0.2, 1.1, 0.9, -0.4, 2.5
    x1, y1, _ = advance_pose(x, y, th, v, omega, dist, t, h)
    x0, y0, _ = advance_pose(x, y, th, v, omega, dist, t, -h)
    vx, vy = ground_velocity(math.cos(th), math.sin(th), v, dist, *dist.wind(t))
    assert (x1 - x0) / (2 * h) == pytest.approx(vx, abs=1e-7)
    assert (y1 - y0) / (2 * h) == pytest.approx(vy, abs=1e-7)


def test_wheel_mapping_is_eq_2_3_and_its_inverse():
    geometry = RobotGeometry()
    right, left = body_to_wheels(geometry, 1.0, 2.0)
    assert (right + left) / 2 * geometry.r == pytest.approx(1.0)  # eq. 2
    assert (right - left) / (2 * geometry.b) * geometry.r == pytest.approx(2.0)  # eq. 3
    assert wheels_to_body(geometry, right, left) == pytest.approx((1.0, 2.0))


def test_wheel_limits_clip_each_wheel():
    geometry = RobotGeometry(wheel_speed_limit=10.0)
    v, omega, right, left = apply_wheel_limits(geometry, 0.9, 2.0)  # right wheel wants 12 rad/s
    assert (right, left) == pytest.approx((10.0, 6.0))
    assert (v, omega) == pytest.approx((0.8, 4.0 / 3.0))
    v, omega, right, left = apply_wheel_limits(geometry, 0.5, 1.0)  # within the limits: untouched
    assert (v, omega) == pytest.approx((0.5, 1.0))


@pytest.mark.parametrize("name", ["r", "b", "wheel_speed_limit"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_geometry_rejects_bad_values_by_name(name, value):
    with pytest.raises(ValueError, match=name):
        RobotGeometry(**{name: value})
