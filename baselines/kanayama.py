"""Kanayama's kinematic tracking controller (Y. Kanayama, Y. Kimura, F. Miyazaki, T. Noguchi, "A
stable tracking control method for an autonomous mobile robot", IEEE ICRA 1990).

With the robot-frame errors (x_e, y_e, theta_e) and reference motion (v_r, w_r) of
:mod:`wmr_baselines.robot_frame`:

    v     = v_r cos(theta_e) + K_x x_e
    omega = w_r + v_r (K_y y_e + K_th sin(theta_e)),   K_th = 2 sqrt(K_y)

Linearized about zero error at constant (v_r, w_r), the lateral loop is
y_e'' + v_r K_th y_e' + v_r^2 K_y y_e = 0 (coupling through w_r aside): K_th = 2 sqrt(K_y) makes it
critically damped, a double pole at -v_r sqrt(K_y); x_e decays at the rate K_x. Kanayama's law
knows nothing of slip or wind; it rejects them only through its gains.

Defaults K_x = 100 1/s, K_y = 3600 1/m^2 (K_th = 120 1/m), by the grid ``wmr tune kanayama
--sampler grid --objective return --episodes 32`` (grid K_x 10, 20, 40, 60, 100; K_y 64, 256, 900, 1600, 2500, 3600; 32 random
robots seeded 1000..1031, ranked by the environment's mean return): mean IAE 0.33 m s (return
968), against 2.08 (return 653) at Kanayama's own 10 and 64 (0.16 1/cm). Tracking improves with
gain up to the sampling limits the grid stops at: K_x dt = 1 makes the x_e loop deadbeat (beyond 2
it is unstable), and v_r sqrt(K_y) dt = 0.9 at the fastest reference (1.5 m/s). The price is
effort: P_avg 3790 on the paper scenario (its commands hit the wheel limits); K_x = 100,
K_y = 2500 comes close (return 966, IAE 0.30, paper P_avg 3140), K_x = 60, K_y = 2500 gives
return 953 (IAE 0.41) at a paper P_avg of 424. At these gains a few random episodes (standing
starts, large heading offsets) cost much more than the rest: over seeds 0..19 the mean IAE is
0.70 m s, the median 0.33.
For a control period dt longer than 10 ms scale K_x by 0.01 / dt and K_y by (0.01 / dt)^2.
"""

from __future__ import annotations

import math

import numpy as np

from wmr_baselines.base import Agent, check_gain
from wmr_baselines.robot_frame import robot_frame


class Kanayama(Agent):
    """Kanayama's tracking law. K_x [1/s], K_y [1/m^2]; K_th = 2 sqrt(K_y) [1/m]."""

    name = "kanayama"

    def __init__(self, K_x: float = 100.0, K_y: float = 3600.0, dt: float = 0.01) -> None:
        super().__init__(dt)
        self.K_x = check_gain("K_x", K_x)
        self.K_y = check_gain("K_y", K_y)
        self.K_th = 2.0 * math.sqrt(self.K_y)

    def act(self, obs: np.ndarray, state: None) -> tuple[np.ndarray, np.ndarray, None]:
        f = robot_frame(obs)
        v = f.v_r * np.cos(f.theta_e) + self.K_x * f.x_e
        omega = f.w_r + f.v_r * (self.K_y * f.y_e + self.K_th * np.sin(f.theta_e))
        return v, omega, state
