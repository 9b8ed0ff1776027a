"""State and disturbance estimation from noisy measurements: an extended Kalman filter on eq. 23 (beyond the paper).

Under the env's measurement noise (:mod:`wmr_gym.stressors`: position, heading and ground velocity, each N(0, sigma^2)
at every observation) a law that reads the observation as it is differentiates and feeds back that noise. The
filter here estimates, per robot, the state

    s = (e_x, e_y, theta, d_x, d_y, omega_s)

the position error e = p - p_r [m], the heading [rad], and the disturbance as eq. 23 shows it to a model with
k_t = k_s = 0: the translational slip and the wind together as a world-frame velocity d [m/s] (eq. 23's first two
rows, p' = v (cos th, sin th) + d) and the angular slip omega_s [rad/s] (its third row, th' = omega + omega_s).
That is the realistic MPC's disturbance model (:mod:`wmr_baselines.mpc`), estimated instead of read off one
measurement. The model mismatch of r and b enters d and omega_s (the odometry's v and omega are the nominal map's).

Why slip and wind are not told apart (assumption 33): a filter with k_t, k_s and the wind p as separate random
walks (p' = (1 + k_t) v (cos, sin) th + k_s v (sin, -cos) th + p) was tried and is biased in closed loop. The law
turns v (cos, sin) th against the wind, so the measured ground velocity hardly changes when the wind does, and a
random-walk wind (a zero-mean change) then explains the steady velocity by a speed that "does not act": on seeds
7 of the random scenario, noise-free under STSMC, its k_t went to -0.5 to -0.75 where the episodes' were -0.12 to
0.22, while claiming a standard deviation of 0.04. The lumped d has no such confusion.

**Process model** over one period dt, from observation k-1 to k, with the (v, omega) the period applied, which
observation k holds as the wheels' odometry (``Obs.APPLIED_SPEED/TURN_RATE``; noise-free, so an input, not a
measurement; it already carries the latency and the actuator lag, so the filter needs neither):

    theta_k = theta + (omega + omega_s) dt                                           (eq. 23, third row)
    e_k     = e + (v (cos, sin)(theta + (omega + omega_s) dt / 2) + d) dt - (p_r(t_k) - p_r(t_k-1))   (eq. 23)
    d_k = d + w_d,   omega_s,k = omega_s + w_omega                                   (random walks)

the position by the midpoint rule (exact on a straight line; the heading turns by a few hundredths of a radian per
period), the reference's displacement extrapolated from the previous observation's p_r', p_r''
(:func:`wmr_baselines.reference_ahead.reference_ahead`, exact on a circle). Process noise per period, independent:
:data:`POSITION_WALK` on e and :data:`HEADING_WALK` on theta (the model's own errors), :data:`DRIFT_WALK` on d,
:data:`ANGULAR_SLIP_WALK` on omega_s.

**Measurement model** at k: z = (e_x, e_y, theta, x', y') with (x', y') = v (cos, sin) theta + d (eq. 23 at the
observation, v the applied speed of observation k), the heading's innovation wrapped into (-pi, pi]. Its covariance
is diagonal, the loop's NOMINAL noise levels squared (the env's arguments; in the ``"random"`` scenario an episode
draws its levels below them), each floored at :data:`NOISE_FLOOR` so that a noiseless loop keeps a well-posed
filter that follows its measurements.

**Start.** At an episode's first observation: e and theta as measured, d = x' - v (cos, sin) theta, omega_s = 0; the
covariance diag(R_p, R_p, R_theta, R_v, R_v, :data:`ANGULAR_SLIP_PRIOR`^2).

The update is the EKF's, H and F the Jacobians at the prior, and the covariance in Joseph's form
(P = (I - K H) P (I - K H)' + K R K', symmetric and positive by construction). All of it is numpy over the batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wmr_baselines.reference_ahead import reference_ahead
from wmr_gym.observation import OBS_DIM, Obs, observation_terms
from wmr_gym.validation import check_number

STATES = ("error_x", "error_y", "heading", "drift_x", "drift_y", "angular_slip")
"""The estimated state, in order (module docstring)."""
MEASURED = ("error_x", "error_y", "heading", "velocity_x", "velocity_y")
"""The measured quantities, in order."""
DIM, MEASURED_DIM = len(STATES), len(MEASURED)
POSITION_WALK = 1e-3
"""Process noise [m] per period on the position error: the midpoint rule's and the reference extrapolation's errors
(below 1e-4 m per period on the benchmark's references) with a margin."""
HEADING_WALK = 1e-3
"""Process noise [rad] per period on the heading."""
DRIFT_WALK = 0.05
"""Random-walk step [m/s] per period of d: the wind is a sum of two sinusoids of up to 2.25 m/s at 0.5 to 3 rad/s
(difficulty 1), whose rate reaches 13 m/s^2, 0.13 m/s per period, and the slip's part k v changes with the commanded
speed. Chosen among 0.01, 0.02, 0.05 and 0.1 on seeds 1000-1063 of WMRSlipRealistic-v0 under stsmc-predicted, none of
the benchmark's (assumption 33): against the noise-free twin (the same commands, no noise) the rms error of d was
0.076, 0.038, 0.023 and 0.026 m/s (of d read off the measurement, 0.031), of the position 3.1, 1.9, 1.7 and 1.7 mm
(measured: 5.8 mm), of the heading 4.6, 3.9, 3.8 and 3.8 mrad."""
ANGULAR_SLIP_WALK = 0.02
"""Random-walk step [rad/s] per period of omega_s (constant per episode in the benchmark; the mismatch of b adds a
part proportional to omega). Among 0.005, 0.02 and 0.1 on the seeds of :data:`DRIFT_WALK` the heading's rms error was
5.4, 3.9 and 3.7 mrad (d's walk 0.02); 0.02 keeps omega_s, which the MPC holds over its horizon, the smoother."""
ANGULAR_SLIP_PRIOR = 2.0
"""Prior standard deviation [rad/s] of omega_s at an episode's start: the random scenario's largest at difficulty 1."""
NOISE_FLOOR = {"position": 1e-4, "heading": 1e-4, "velocity": 1e-3}
"""Smallest measurement standard deviations [m, rad, m/s] the filter assumes (a noiseless loop's)."""


@dataclass(frozen=True)
class Noise:
    """The loop's nominal measurement noise, standard deviations of position [m], heading [rad], ground velocity [m/s]."""

    position: float = 0.0
    heading: float = 0.0
    velocity: float = 0.0

    def __post_init__(self) -> None:
        for name in ("position", "heading", "velocity"):
            check_number(f"{name} noise", getattr(self, name), positive=False, maximum=100.0)

    @property
    def covariance(self) -> np.ndarray:
        """(5, 5) R: the squared standard deviations, each floored at :data:`NOISE_FLOOR`."""
        p = max(self.position, NOISE_FLOOR["position"])
        h = max(self.heading, NOISE_FLOOR["heading"])
        v = max(self.velocity, NOISE_FLOOR["velocity"])
        return np.diag(np.array([p, p, h, v, v]) ** 2)


def wrapped(angle: np.ndarray) -> np.ndarray:
    """The angle in (-pi, pi]."""
    return np.arctan2(np.sin(angle), np.cos(angle))


class DisturbanceEKF:
    """The extended Kalman filter of the module docstring for control period ``dt`` [s] and the nominal ``noise``;
    ``drift_walk`` [m/s] and ``angular_slip_walk`` [rad/s]: the random walks' steps per period.

    Its state per robot, :attr:`state_dim` columns: the estimate (6), the covariance (36, row-major), the previous
    observation's p_r', p_r'' (4) and whether the episode has started (1)."""

    def __init__(self, dt: float, noise: Noise, drift_walk: float = DRIFT_WALK, angular_slip_walk: float = ANGULAR_SLIP_WALK) -> None:
        self.dt = check_number("dt", dt)
        if not isinstance(noise, Noise):
            raise ValueError(f"noise must be a wmr_baselines.estimation.Noise, got {type(noise).__name__}")
        self.noise = noise
        self.drift_walk = check_number("drift_walk", drift_walk, maximum=100.0)
        self.angular_slip_walk = check_number("angular_slip_walk", angular_slip_walk, maximum=100.0)
        self.measurement_covariance = noise.covariance
        walks = (POSITION_WALK, POSITION_WALK, HEADING_WALK, self.drift_walk, self.drift_walk, self.angular_slip_walk)
        self.process_covariance = np.diag(np.array(walks) ** 2)
        self.state_dim = DIM + DIM * DIM + 4 + 1

    def start(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(estimate (n, 6), covariance (n, 6, 6)) at an episode's first observation (module docstring)."""
        n = obs.shape[0]
        z = measurement(obs)
        v, c, s = obs[:, Obs.APPLIED_SPEED], np.cos(z[:, 2]), np.sin(z[:, 2])
        estimate = np.stack((z[:, 0], z[:, 1], z[:, 2], z[:, 3] - v * c, z[:, 4] - v * s, np.zeros(n)), axis=1)
        r = np.diag(self.measurement_covariance)
        prior = np.diag(np.array([r[0], r[1], r[2], r[3], r[4], ANGULAR_SLIP_PRIOR**2]))
        return estimate, np.repeat(prior[None], n, axis=0)

    @staticmethod
    def velocity(estimate: np.ndarray, theta: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 23's ground velocity v (cos, sin) theta + d (n,) x2 of the estimated d at heading ``theta`` and speed v."""
        return v * np.cos(theta) + estimate[:, 3], v * np.sin(theta) + estimate[:, 4]

    @staticmethod
    def velocity_jacobian(estimate: np.ndarray, theta: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(n, 2, 6) the derivative of the ground velocity by the state."""
        jacobian = np.zeros((estimate.shape[0], 2, DIM))
        jacobian[:, 0, 2], jacobian[:, 1, 2] = -v * np.sin(theta), v * np.cos(theta)
        jacobian[:, 0, 3] = jacobian[:, 1, 4] = 1.0
        return jacobian

    def predict(self, estimate: np.ndarray, covariance: np.ndarray, v: np.ndarray, omega: np.ndarray, reference_step: np.ndarray,
                ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """The prior at the next observation: eq. 23 over one period with the applied (v, omega) (n,) and the reference's
        displacement ``reference_step`` (n, 2) over it; F P F' + Q."""
        dt = self.dt
        turn = (omega + estimate[:, 5]) * dt
        middle = estimate[:, 2] + 0.5 * turn
        g_x, g_y = self.velocity(estimate, middle, v)
        prior = estimate.copy()
        prior[:, 0] += g_x * dt - reference_step[:, 0]
        prior[:, 1] += g_y * dt - reference_step[:, 1]
        prior[:, 2] += turn
        jacobian = np.repeat(np.eye(DIM)[None], estimate.shape[0], axis=0)
        jacobian[:, :2, :] += dt * self.velocity_jacobian(estimate, middle, v)
        jacobian[:, :2, 5] = 0.5 * dt * jacobian[:, :2, 2]  # the middle heading turns by omega_s dt / 2
        jacobian[:, 2, 5] = dt
        return prior, jacobian @ covariance @ jacobian.transpose(0, 2, 1) + self.process_covariance

    def update(self, estimate: np.ndarray, covariance: np.ndarray, z: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The posterior given the measurement z (n, 5) (:func:`measurement`) and the applied speed v (n,)."""
        n = estimate.shape[0]
        theta = estimate[:, 2]
        g_x, g_y = self.velocity(estimate, theta, v)
        innovation = z - np.stack((estimate[:, 0], estimate[:, 1], theta, g_x, g_y), axis=1)
        innovation[:, 2] = wrapped(innovation[:, 2])
        h = np.zeros((n, MEASURED_DIM, DIM))
        h[:, 0, 0] = h[:, 1, 1] = h[:, 2, 2] = 1.0
        h[:, 3:, :] = self.velocity_jacobian(estimate, theta, v)
        ph = covariance @ h.transpose(0, 2, 1)
        innovation_covariance = h @ ph + self.measurement_covariance
        gain = np.linalg.solve(innovation_covariance, ph.transpose(0, 2, 1)).transpose(0, 2, 1)  # K = P H' S^-1 (S symmetric)
        posterior = estimate + np.einsum("nij,nj->ni", gain, innovation)
        posterior[:, 2] = wrapped(posterior[:, 2])
        reduced = np.eye(DIM)[None] - gain @ h
        joseph = reduced @ covariance @ reduced.transpose(0, 2, 1) + gain @ self.measurement_covariance @ gain.transpose(0, 2, 1)
        return posterior, 0.5 * (joseph + joseph.transpose(0, 2, 1))

    def step(self, obs: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(estimate (n, 6), covariance (n, 6, 6), next state) after observation ``obs`` (n, OBS_DIM): an episode's first
        observation starts the filter, every other one is a prediction from the previous one and an update."""
        n = obs.shape[0]
        estimate, covariance = state[:, :DIM].copy(), state[:, DIM : DIM + DIM * DIM].reshape(n, DIM, DIM).copy()
        previous = np.zeros((n, OBS_DIM))
        previous[:, REFERENCE] = state[:, -5:-1]
        started = state[:, -1] > 0.5
        v, omega = obs[:, Obs.APPLIED_SPEED], obs[:, Obs.APPLIED_TURN_RATE]
        if started.any():
            rows = np.flatnonzero(started)
            dx, dy, *_ = reference_ahead(previous[rows], np.array([self.dt]))
            prior, spread = self.predict(estimate[rows], covariance[rows], v[rows], omega[rows], np.stack((dx[:, 0], dy[:, 0]), axis=1))
            estimate[rows], covariance[rows] = self.update(prior, spread, measurement(obs[rows]), v[rows])
        if not started.all():
            fresh = ~started
            estimate[fresh], covariance[fresh] = self.start(obs[fresh])
        next_state = np.concatenate((estimate, covariance.reshape(n, -1), obs[:, REFERENCE], np.ones((n, 1))), axis=1)
        return estimate, covariance, next_state


REFERENCE = [Obs.REF_VELOCITY_X, Obs.REF_VELOCITY_Y, Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]
"""The observation's entries of the reference's motion, which the next prediction extrapolates."""


def measurement(obs: np.ndarray) -> np.ndarray:
    """(n, 5) z = (e_x, e_y, theta, x', y') of observations (n, OBS_DIM): the measured ground velocity is the velocity
    error plus the reference's velocity."""
    return np.stack((obs[:, Obs.ERROR_X], obs[:, Obs.ERROR_Y], np.arctan2(obs[:, Obs.SIN_HEADING], obs[:, Obs.COS_HEADING]),
                     obs[:, Obs.VELOCITY_ERROR_X] + obs[:, Obs.REF_VELOCITY_X],
                     obs[:, Obs.VELOCITY_ERROR_Y] + obs[:, Obs.REF_VELOCITY_Y]), axis=1)  # fmt: skip


def filtered_observation(obs: np.ndarray, estimate: np.ndarray) -> np.ndarray:
    """(n, OBS_DIM) the observation with the estimate in place of the measurement: the position error, the heading, and
    the ground velocity v (cos, sin) theta + d, so that a law reading the disturbance from it
    (x' - v (cos, sin) theta, :mod:`wmr_baselines.mpc`) reads the estimated d; the reference and the odometry as
    observed."""
    c, s = np.cos(estimate[:, 2]), np.sin(estimate[:, 2])
    v = obs[:, Obs.APPLIED_SPEED]
    g_x, g_y = DisturbanceEKF.velocity(estimate, estimate[:, 2], v)
    ref_vx, ref_vy = obs[:, Obs.REF_VELOCITY_X], obs[:, Obs.REF_VELOCITY_Y]
    terms = observation_terms(estimate[:, 0], estimate[:, 1], g_x - ref_vx, g_y - ref_vy, c, s,
                              ref_vx, ref_vy, obs[:, Obs.REF_ACCELERATION_X], obs[:, Obs.REF_ACCELERATION_Y], v,
                              obs[:, Obs.APPLIED_TURN_RATE])  # fmt: skip
    return np.stack(terms, axis=1)


__all__ = ["DIM", "MEASURED", "REFERENCE", "STATES", "DisturbanceEKF", "Noise", "filtered_observation", "measurement", "wrapped"]
