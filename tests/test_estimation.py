"""The extended Kalman filter of eq. 23 (wmr_baselines.estimation) against the env's truth, scipy's Riccati solution
and itself row by row."""

import numpy as np
import pytest
import scipy.linalg

from wmr_baselines import make_agent
from wmr_baselines.estimation import DIM, DisturbanceEKF, Noise, filtered_observation, measurement
from wmr_gym import OBS_DIM, Obs
from wmr_gym.vector_env import WMRSlipVectorEnv


def run_filter(env: WMRSlipVectorEnv, steps: int, seed: int, noise: Noise) -> tuple[np.ndarray, list, WMRSlipVectorEnv]:
    """STSMC driving ``env`` for ``steps`` periods with the filter beside it: (the last estimate, the last truth)."""
    agent = make_agent("stsmc", env=env)
    ekf = DisturbanceEKF(env.config.dt, noise)
    obs, _ = env.reset(seed=seed)
    state, filter_state = None, np.zeros((env.num_envs, ekf.state_dim))
    for _ in range(steps):
        estimate, _, filter_state = ekf.step(obs.astype(float), filter_state)
        action, state = agent.predict(obs, state)
        obs, *_ = env.step(action)
    estimate, _, _ = ekf.step(obs.astype(float), filter_state)
    return estimate, obs


def test_noiseless_run_converges_to_the_truth():
    """No noise; slip, wind and angular slip of the random scenario: after 4 s the estimated pose is the measured one,
    the disturbance d the true ground velocity less v (cos, sin) theta (eq. 23), omega_s the episode's own."""
    env = WMRSlipVectorEnv(num_envs=4, scenario="random")
    estimate, obs = run_filter(env, 400, 7, Noise())
    truth = env.privileged_preview(np.array([0.0, 0.01]))
    z = measurement(obs.astype(float))
    v = obs[:, Obs.APPLIED_SPEED].astype(float)
    np.testing.assert_allclose(estimate[:, :2], z[:, :2], atol=2e-5)
    np.testing.assert_allclose(estimate[:, 2], z[:, 2], atol=2e-5)
    np.testing.assert_allclose(estimate[:, 3], z[:, 3] - v * np.cos(z[:, 2]), atol=2e-3)
    np.testing.assert_allclose(estimate[:, 4], z[:, 4] - v * np.sin(z[:, 2]), atol=2e-3)
    np.testing.assert_allclose(estimate[:, 5], truth["omega_s"], atol=0.01)
    assert np.abs(estimate[:, 3:5]).max() > 0.5 and np.abs(truth["omega_s"]).max() > 0.3  # a disturbance to find


def test_noisy_estimate_beats_the_measurement():
    """With the realistic env's noise levels (seeds 1000-1003, not the benchmark's), the estimated position error is
    closer to the truth than the measured one, by the noise-free twin's truth (the same commands, no noise)."""
    levels = {"position_noise": 0.01, "heading_noise": 0.01, "velocity_noise": 0.05}
    env = WMRSlipVectorEnv(num_envs=4, scenario="nominal", **levels)
    twin = WMRSlipVectorEnv(num_envs=4, scenario="nominal")
    agent = make_agent("stsmc", env=twin)
    ekf = DisturbanceEKF(0.01, Noise(**{key.removesuffix("_noise"): value for key, value in levels.items()}))
    obs, _ = env.reset(seed=1000)
    truth, _ = twin.reset(seed=1000)
    state, filter_state, filtered, measured = None, np.zeros((4, ekf.state_dim)), [], []
    for step in range(300):
        estimate, _, filter_state = ekf.step(obs.astype(float), filter_state)
        if step >= 50:
            filtered.append(estimate[:, :2] - truth[:, :2])
            measured.append(obs[:, :2] - truth[:, :2])
        action, state = agent.predict(truth, state)  # the commands of the twin's truth drive both
        obs, *_ = env.step(action)
        truth, *_ = twin.step(action)
    rms = [float(np.sqrt(np.mean(np.square(errors)))) for errors in (filtered, measured)]
    assert rms[1] > 0.009  # the measurement's noise is there (its sigma is 0.01 m)
    assert rms[0] < 0.5 * rms[1]


def test_covariance_at_rest_is_the_riccati_solution():
    """A robot at rest (v = omega = 0) under a reference at rest: the filter is linear and time-invariant, and its
    covariance converges to scipy's discrete algebraic Riccati solution of that linear system, updated by the
    measurement."""
    dt, noise = 0.01, Noise(0.01, 0.02, 0.05)
    ekf = DisturbanceEKF(dt, noise)
    obs = np.zeros((1, OBS_DIM))
    obs[:, Obs.COS_HEADING] = 1.0
    state = np.zeros((1, ekf.state_dim))
    for _ in range(3000):
        _, covariance, state = ekf.step(obs, state)
    f = np.eye(DIM)
    f[0, 3] = f[1, 4] = f[2, 5] = dt  # e' = d, theta' = omega_s (eq. 23 at v = 0)
    h = np.eye(5, DIM)  # e, theta, and the velocity d
    r = ekf.measurement_covariance
    prior = scipy.linalg.solve_discrete_are(f.T, h.T, ekf.process_covariance, r)
    posterior = prior - prior @ h.T @ np.linalg.solve(h @ prior @ h.T + r, h @ prior)
    np.testing.assert_allclose(covariance[0], posterior, rtol=1e-6, atol=1e-14)


def test_batched_is_row_by_row():
    """The filter over a batch is the filter of each row alone, episode starts mixed in."""
    rng = np.random.default_rng(3)
    ekf = DisturbanceEKF(0.01, Noise(0.01, 0.01, 0.05))
    n = 5
    observations = rng.normal(size=(30, n, OBS_DIM))
    heading = rng.uniform(-np.pi, np.pi, size=(30, n))
    observations[:, :, Obs.COS_HEADING], observations[:, :, Obs.SIN_HEADING] = np.cos(heading), np.sin(heading)
    restart = rng.random((30, n)) < 0.1
    batch = np.zeros((n, ekf.state_dim))
    rows = [np.zeros((1, ekf.state_dim)) for _ in range(n)]
    for k in range(30):
        batch[restart[k], -1] = 0.0
        estimate, _, batch = ekf.step(observations[k], batch)
        for i in range(n):
            if restart[k, i]:
                rows[i][:, -1] = 0.0
            alone, _, rows[i] = ekf.step(observations[k, i : i + 1], rows[i])
            np.testing.assert_allclose(estimate[i], alone[0], rtol=1e-12, atol=1e-12)


def test_filtered_observation_carries_the_estimate():
    """The filtered observation's pose is the estimate's, and the disturbance a law reads from it,
    x' - v (cos, sin) theta, is the estimated d (eq. 23)."""
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(3, OBS_DIM))
    estimate = rng.normal(size=(3, DIM)) * 0.3
    out = filtered_observation(obs, estimate)
    theta, v = estimate[:, 2], obs[:, Obs.APPLIED_SPEED]
    offset_x = out[:, Obs.VELOCITY_ERROR_X] + out[:, Obs.REF_VELOCITY_X] - v * np.cos(theta)
    offset_y = out[:, Obs.VELOCITY_ERROR_Y] + out[:, Obs.REF_VELOCITY_Y] - v * np.sin(theta)
    np.testing.assert_allclose(offset_x, estimate[:, 3], atol=1e-12)
    np.testing.assert_allclose(offset_y, estimate[:, 4], atol=1e-12)
    np.testing.assert_allclose(out[:, [Obs.ERROR_X, Obs.ERROR_Y]], estimate[:, :2])
    np.testing.assert_allclose(out[:, Obs.COS_HEADING], np.cos(theta))


@pytest.mark.parametrize(("build", "message"), [
    (lambda: Noise(position=-0.1), "position noise"),
    (lambda: DisturbanceEKF(0.0, Noise()), "dt"),
    (lambda: DisturbanceEKF(0.01, Noise(), drift_walk=float("nan")), "drift_walk"),
    (lambda: DisturbanceEKF(0.01, {"position": 0.01}), "noise"),
])  # fmt: skip
def test_bad_settings_are_one_line_errors(build, message):
    with pytest.raises(ValueError, match=message):
        build()
