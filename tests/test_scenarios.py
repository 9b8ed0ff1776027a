"""wmr_gym.scenarios: the random start's draws against the distributions WMRConfig states, seen through
the vector env's reset (pose, reference and applied action in info, the reference's derivatives in the
observation); the deterministic scenarios' start."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from wmr_gym import Obs
from wmr_gym.vector_env import WMRSlipVectorEnv

N = 3000


@pytest.fixture(scope="module")
def random_start():
    env = WMRSlipVectorEnv(num_envs=N, scenario="random", initial_position_offset=0.5, initial_heading_offset=0.3,
                           standing_start_probability=0.6)  # fmt: skip
    return env.reset(seed=[4000 + k for k in range(N)])


def test_the_start_is_uniform_over_the_offset_disk(random_start):
    obs, info = random_start
    offset = info["pose"][:, :2] - info["ref"]
    np.testing.assert_allclose(offset, obs[:, [Obs.ERROR_X, Obs.ERROR_Y]], atol=1e-6)
    radius = np.hypot(*offset.T)
    assert radius.max() <= 0.5 + 1e-12
    assert stats.kstest((radius / 0.5) ** 2, "uniform").pvalue > 1e-3  # area-uniform: P(r < R) = (R / 0.5)^2
    assert stats.kstest(np.arctan2(offset[:, 1], offset[:, 0]) % (2 * np.pi), stats.uniform(0, 2 * np.pi).cdf).pvalue > 1e-3


def test_the_heading_is_the_reference_s_plus_a_uniform_offset(random_start):
    obs, info = random_start
    reference_heading = np.arctan2(obs[:, Obs.REF_VELOCITY_Y], obs[:, Obs.REF_VELOCITY_X])
    offset = (info["pose"][:, 2] - reference_heading + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(offset).max() <= 0.3 + 1e-6
    assert stats.kstest(offset, stats.uniform(-0.3, 0.6).cdf).pvalue > 1e-3


def test_a_moving_start_has_the_reference_s_speed_and_turn_rate_and_a_standing_one_none(random_start):
    """v = |p_r'(0)|, omega = (x_r' y_r'' - y_r' x_r'') / |p_r'|^2 (eq. 11), or v = omega = 0 with the
    standing-start probability."""
    obs, info = random_start
    v, omega = info["applied_action"].T
    standing = (v == 0.0) & (omega == 0.0)
    spread = 4.0 * math.sqrt(0.6 * 0.4 / N)
    assert standing.mean() == pytest.approx(0.6, abs=spread)
    ref = obs[~standing][:, [Obs.REF_VELOCITY_X, Obs.REF_VELOCITY_Y, Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]].astype(float)
    speed = np.hypot(ref[:, 0], ref[:, 1])
    np.testing.assert_allclose(v[~standing], speed, rtol=1e-5)
    np.testing.assert_allclose(omega[~standing], (ref[:, 0] * ref[:, 3] - ref[:, 1] * ref[:, 2]) / speed**2, rtol=1e-4, atol=1e-5)
    np.testing.assert_array_equal(obs[standing][:, [Obs.APPLIED_SPEED, Obs.APPLIED_TURN_RATE]], 0.0)


@pytest.mark.parametrize("scenario", ["paper", "nominal"])
def test_the_deterministic_scenarios_start_on_the_circle_with_its_velocities(scenario):
    env = WMRSlipVectorEnv(num_envs=4, scenario=scenario, initial_position_offset=0.5, standing_start_probability=1.0)
    obs, info = env.reset(seed=[1, 2, 3, 4])
    np.testing.assert_allclose(info["pose"], np.tile([1.0, 0.0, math.pi / 2], (4, 1)), atol=1e-15)
    np.testing.assert_allclose(info["applied_action"], np.ones((4, 2)), rtol=1e-15)
    np.testing.assert_allclose(info["wheel_speeds"], np.tile([(1 + 0.15) / 0.1, (1 - 0.15) / 0.1], (4, 1)), rtol=1e-12)  # eq. 2-3
    slip = {"paper": (0.3, 2.0, 3.0), "nominal": (0.0, 0.0, 0.0)}[scenario]
    disturbance = info["disturbance"]
    np.testing.assert_allclose([disturbance["v_t"], disturbance["omega_s"], disturbance["p_x"]], np.tile(slip, (4, 1)).T)


def test_a_reset_option_alone_overrides_its_part_of_the_draw():
    from wmr_gym.env import WMRSlipEnv

    env = WMRSlipEnv(scenario="random")
    _, info = env.reset(seed=3, options={"difficulty": 0.0})
    assert all(value == 0.0 for value in info["disturbance"].values())  # difficulty 0: no slip, no wind
    for shape in ("circle", "figure8"):
        obs, _ = env.reset(seed=3, options={"trajectory": shape})
        reference = env.unwrapped._reference
        figure8 = reference.frequency_y[0] == pytest.approx(2 * reference.frequency_x[0])
        assert reference.drift_x == 0.0 and figure8 == (shape == "figure8")
