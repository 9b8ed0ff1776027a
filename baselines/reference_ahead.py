"""The reference ahead of now, from the observation alone (beyond the paper): one model for the MPC and the predictor.

An agent does not know the reference as a function of time (the observation holds no time and no trajectory
parameters), only its velocity p_r' and acceleration p_r'' now. Both :mod:`wmr_baselines.mpc` (the reference over
its horizon) and :mod:`wmr_baselines.prediction` (the reference over the loop's delay) extrapolate it the same way:
the reference as a unicycle with constant tangential acceleration and turn rate,

    s = |p_r'|,   a_t = p_r' . p_r'' / s,   omega_r = (p_r' x p_r'') / s^2,
    s(t) = max(s + a_t t, 0),   theta_r(t) = atan2(p_r'_y, p_r'_x) + omega_r t,
    p_r(t) - p_r = integral_0^t s(tau) (cos theta_r(tau), sin theta_r(tau)) dtau,

exact on a circle (the trajectories' main part), the integral by the midpoint rule with ``substeps`` steps per
interval between consecutive times. Its velocity there is s(t) (cos, sin) theta_r(t) and its acceleration
a_t (cos, sin) theta_r(t) + s(t) omega_r (-sin, cos) theta_r(t). A reference at rest (s <= 1e-6) moves by
p_r'' t^2 / 2 with velocity p_r' + p_r'' t.
"""

from __future__ import annotations

import numpy as np

from wmr_gym.observation import Obs

AT_REST = 1e-6
"""Reference speed [m/s] at or below which the reference is taken as at rest (no heading to turn)."""


def reference_ahead(obs: np.ndarray, times: np.ndarray, substeps: int = 8) -> tuple[np.ndarray, ...]:
    """The reference at ``times`` [s] from now (module docstring): (dx, dy, vx, vy, ax, ay), each (n, m).

    :param obs: (n, len(Obs)) observations (their p_r' and p_r'').
    :param times: (m,) increasing times shared by the rows, or (n, m) per row.
    :param substeps: midpoint steps per interval between consecutive times (the first from 0).
    :return: the displacement (dx, dy) from the reference now [m], its velocity [m/s] and acceleration [m/s^2] there.
    """
    vx, vy = obs[:, Obs.REF_VELOCITY_X], obs[:, Obs.REF_VELOCITY_Y]
    ax, ay = obs[:, Obs.REF_ACCELERATION_X], obs[:, Obs.REF_ACCELERATION_Y]
    speed = np.hypot(vx, vy)
    moving = speed > AT_REST
    safe = np.where(moving, speed, 1.0)
    turn_rate = np.where(moving, (vx * ay - vy * ax) / safe**2, 0.0)
    along = np.where(moving, (vx * ax + vy * ay) / safe, 0.0)
    heading = np.arctan2(vy, vx)
    times = np.broadcast_to(np.asarray(times, dtype=float), (obs.shape[0], np.shape(times)[-1]))
    out = np.empty((6, *times.shape))
    dx, dy, now = np.zeros_like(speed), np.zeros_like(speed), np.zeros_like(speed)
    for k in range(times.shape[1]):
        t = times[:, k]
        step = (t - now) / substeps
        for _ in range(substeps):  # the midpoint rule on the reference's unicycle
            s_mid = np.maximum(speed + along * (now + 0.5 * step), 0.0)
            th_mid = heading + turn_rate * (now + 0.5 * step)
            dx, dy = dx + step * s_mid * np.cos(th_mid), dy + step * s_mid * np.sin(th_mid)
            now = now + step
        s_t, th_t = np.maximum(speed + along * t, 0.0), heading + turn_rate * t
        cos_t, sin_t = np.cos(th_t), np.sin(th_t)
        arc = (dx, dy, s_t * cos_t, s_t * sin_t, along * cos_t - s_t * turn_rate * sin_t, along * sin_t + s_t * turn_rate * cos_t)
        rest = (0.5 * t * t * ax, 0.5 * t * t * ay, vx + ax * t, vy + ay * t, ax, ay)
        out[:, :, k] = [np.where(moving, a, b) for a, b in zip(arc, rest, strict=True)]
    return tuple(out)


__all__ = ["AT_REST", "reference_ahead"]
