"""Flatness-based control of the WMR (paper section II): the parts FBTC, FSMC and STSMC share.

With flat outputs lambda = (x, y) (eq. 9-11) and the forward speed made a state by the dynamic
extension v' = u_r1 (eq. 12), the flat outputs' second derivatives are affine in the inputs,

    (x'', y'') = B_rob(theta, v) (u_r1, u_r2),   B_rob = [[cos th, -v sin th], [sin th, v cos th]]   (eq. 13-14)

so a desired flat acceleration a = (a_x, a_y), chosen by a feedback law (eq. 17-18, 35-36), is
produced by u = B_rob^-1 a (eq. 15):

    u_r1 = cos(th) a_x + sin(th) a_y,    u_r2 = omega = (-sin(th) a_x + cos(th) a_y) / v.

Decisions where the paper is silent:

- **The v = 0 singularity** (eq. 14: det B_rob = v). In the paper's own scenario the 3 m/s wind
  against the 1 m/s circle forces the commanded v through zero, and a standing start begins there.
  The division uses sign(v) max(|v|, v_min) (sign(0) = +1) with ``v_min`` = 0.5 m/s by default,
  chosen with ``fsmc`` at the paper's gains: v_min = 0.01, 0.1, 0.2, 0.5, 0.7, 1.0 m/s give a
  paper-scenario IAE (e_x + e_y) of 0.426, 0.426, 0.428, 0.408, 0.399, 0.391 m s at P_avg 72, 72,
  68, 49, 46, 39, and a mean IAE over 20 random-scenario seeds of 0.190, 0.190, 0.190, 0.191,
  0.195, 0.208 m s. A small v_min only lets omega spike to the wheels' 40 rad/s; beyond 0.5 the
  random scenario's tracking degrades. The environment's wheel limits bound what the guard lets
  through.
- **The dynamic extension** is integrated by the agent, explicit Euler at the control period:
  v_k = v_{k-1} + u_r1 dt, and v_{k-1} is the *observed applied* speed (``Obs.APPLIED_SPEED``), not
  the agent's own previous command. When the wheel limits cut a command, the integrator restarts
  from what the wheels did (back-calculation anti-windup with infinite gain), so it never winds up;
  and since the observation then carries the integrator's whole state, the flatness agents need no
  hidden state (``predict`` returns ``state=None`` unless a law adds its own, as STSMC does).
- **The error velocity e'** is the observation's *measured* ground velocity minus p_r'
  (``Obs.VELOCITY_ERROR_X/Y``): eq. 23's x', slip and wind included. With the model's own
  e' = v cos(th) - x_r' (eq. 1) the wind is invisible to e' and to the sliding variable: on the
  paper scenario FSMC's IAE is then 8.04 m s instead of 0.408 (19.7x higher, as the issue's quick
  check said; ``tests/test_baselines.py`` checks the factor exceeds 10). Under the env's
  ``velocity_noise`` (``wmr_gym.stressors``) this is the noisy measurement as observed, unfiltered:
  no agent is handed the true ground velocity, and none filters it (``wmr bench --stressors``
  shows what the noise costs each law).
"""

from __future__ import annotations

import numpy as np

from wmr_baselines.base import Agent
from wmr_gym.observation import Obs
from wmr_gym.validation import check_real

V_MIN = 0.5
"""Default floor [m/s] on |v| in the division of eq. 15 (see the module docstring)."""
V_MIN_LIMITS = (1e-3, 10.0)
"""Accepted range [m/s] of ``v_min``: below 1 mm/s the division of eq. 15 only amplifies round-off."""


def invert_b_rob(cos_th: np.ndarray, sin_th: np.ndarray, v: np.ndarray, a_x: np.ndarray, a_y: np.ndarray, v_min: float):
    """(u_r1, u_r2) = B_rob(theta, v)^-1 (a_x, a_y) (eq. 14-15), |v| floored at v_min keeping its sign."""
    v_guarded = np.where(v >= 0.0, 1.0, -1.0) * np.maximum(np.abs(v), v_min)
    return cos_th * a_x + sin_th * a_y, (-sin_th * a_x + cos_th * a_y) / v_guarded


class FlatnessAgent(Agent):
    """A flatness controller: its law gives the flat acceleration a (eq. 17-18, 35-36); this class
    turns a into the command through B_rob^-1 (eq. 15) and the dynamic extension (eq. 12).

    v_min [m/s]: floor on |v| in B_rob^-1 (eq. 14 is singular at v = 0), in [0.001, 10] m/s.
    """

    def __init__(self, dt: float = 0.01, v_min: float = V_MIN) -> None:
        super().__init__(dt)
        self.v_min = check_real("v_min", v_min, *V_MIN_LIMITS)

    def flat_acceleration(
        self, error: np.ndarray, error_rate: np.ndarray, ref_acceleration: np.ndarray, state: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(a (n, 2), next state) from e, e' and p_r'' (each (n, 2), x then y)."""
        raise NotImplementedError

    def act(self, obs: np.ndarray, state: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        error = obs[:, [Obs.ERROR_X, Obs.ERROR_Y]]  # e_1, e_2 (eq. 22)
        error_rate = obs[:, [Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y]]  # measured, see module docstring
        ref_acceleration = obs[:, [Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]]
        a, state = self.flat_acceleration(error, error_rate, ref_acceleration, state)
        v = obs[:, Obs.APPLIED_SPEED]
        u_r1, u_r2 = invert_b_rob(obs[:, Obs.COS_HEADING], obs[:, Obs.SIN_HEADING], v, a[:, 0], a[:, 1], self.v_min)
        return v + u_r1 * self.dt, u_r2, state  # eq. 12: v' = u_r1, omega = u_r2
