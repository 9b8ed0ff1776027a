"""``bsmc-kinematic``: kinematic backstepping sliding mode control in Kanayama's robot-frame errors.

The paper compares against a "BSMC" without giving its law. This module is the first of our two
stand-ins, the disturbance-blind one (the other, ``bsmc``, sees the measured ground velocity:
:mod:`wmr_baselines.bsmc`): the backstepping sliding-mode tracking law of J. Liu's sliding-mode
textbook (J. Liu, X. Wang, "Advanced Sliding Mode Control for Mechanical Systems", Springer 2012,
ch. on mobile robots) and of "Backstepping and Novel Sliding Mode Trajectory Tracking Controller
for Wheeled Mobile Robots" (Mathematics, 2024).

Robot-frame error kinematics without uncertainty (x_e, y_e, theta_e: :mod:`wmr_baselines.robot_frame`):

    x_e' = omega y_e - v + v_r cos(theta_e),   y_e' = -omega x_e + v_r sin(theta_e),   theta_e' = w_r - omega

Sliding variables s_1 = x_e and s_2 = theta_e + atan(v_r y_e) (backstepping: theta_e is the
virtual input of the y_e subsystem, theta_e = -atan(v_r y_e) makes y_e' = -v_r^2 y_e /
sqrt(1 + v_r^2 y_e^2)), with the reaching law s_i' = -k_i s_i / (|s_i| + delta_i). Differentiating,
with Q = v_r / (1 + v_r^2 y_e^2) and P = y_e / (1 + v_r^2 y_e^2),

    s_2' = w_r - omega + P v_r' + Q (-omega x_e + v_r sin(theta_e))

and solving s_1' and s_2' for the inputs gives, in this order,

    omega = [w_r + Q v_r sin(theta_e) + P v_r' + k_2 s_2 / (|s_2| + delta_2)] / (1 + Q x_e)
    v     = y_e omega + v_r cos(theta_e) + k_1 s_1 / (|s_1| + delta_1)

Lyapunov check (done for this module): V = (s_1^2 + s_2^2) / 2 has V' = -k_1 s_1^2 / (|s_1| + delta_1)
- k_2 s_2^2 / (|s_2| + delta_2) <= 0, zero only at s = 0; there V_y = y_e^2 / 2 has
V_y' = -v_r^2 y_e^2 / sqrt(1 + v_r^2 y_e^2) < 0 for v_r != 0, so y_e -> 0, then theta_e -> 0. Far
from the surface s_i decreases at the rate k_i (finite-time reaching), near it exponentially at
k_i / delta_i. A disturbance of s_i' smaller than k_i is rejected down to a layer of width about
delta_i |Delta| / (k_i - |Delta|).

Guards: theta_e is wrapped to (-pi, pi] (it comes from atan2); 1 + Q x_e vanishes when the robot is
1 / Q ahead of the reference (x_e = -1/Q), so the divisor is floored at ``DIVISOR_MIN``, beyond
which the law no longer cancels s_2' exactly but keeps omega's sign and finite size.

Defaults k_1 = 16 m/s, k_2 = 32 rad/s, delta_1 = 0.1 m, delta_2 = 0.2 rad, by the grid
``wmr tune bsmc-kinematic --sampler grid --objective return --episodes 32`` (grid k_1, k_2 in 4, 8, 16, 32; delta_1, delta_2 in
0.05, 0.1, 0.2; 32 random robots seeded 1000..1031, ranked by the environment's mean return).
The textbook's k = 6, delta = 0.02 is unstable at dt = 10 ms: near s = 0 the reaching law is
s' = -(k / delta) s, and explicit sampling needs k dt / delta < 2 (here 3), so it chatters even
on the reference; the defaults have k dt / delta = 1.6. The grid is flat (mean IAE 6.42 to 7.51
m s over the 81 sets with k dt / delta < 2): what limits BSMC is not its gains but its virtual
control. On the surfaces (x_e = 0, theta_e = -atan(v_r y_e)) y_e' = v_r sin(theta_e) can undo at
most v_r of lateral drift, so a cross wind faster than the reference is not rejected: the random
scenario blows up to 4.5 m/s against references of 0.5 to 1.5 m/s, the paper's 3 m/s per axis
against 1 m/s. The law is kinematic, faithful to its source, and that weak under wind: it sees only
the pose, never the measured ground velocity that FSMC and ``bsmc`` use.
"""

from __future__ import annotations

import numpy as np

from wmr_baselines.base import Agent, check_gain
from wmr_baselines.robot_frame import robot_frame

DIVISOR_MIN = 0.1
"""Floor on 1 + Q x_e in the omega law."""


class KinematicBSMC(Agent):
    """Kinematic backstepping sliding mode control in robot-frame errors. k_1 [m/s], k_2 [rad/s]: reaching gains;
    delta_1 [m], delta_2 [rad]: widths of the reaching law's smooth sign."""

    name = "bsmc-kinematic"

    def __init__(self, k_1: float = 16.0, k_2: float = 32.0, delta_1: float = 0.1, delta_2: float = 0.2, dt: float = 0.01) -> None:
        super().__init__(dt)
        self.k_1, self.k_2 = check_gain("k_1", k_1), check_gain("k_2", k_2)
        self.delta_1, self.delta_2 = check_gain("delta_1", delta_1), check_gain("delta_2", delta_2)

    def act(self, obs: np.ndarray, state: None) -> tuple[np.ndarray, np.ndarray, None]:
        f = robot_frame(obs)
        damping = 1.0 + (f.v_r * f.y_e) ** 2
        q, p = f.v_r / damping, f.y_e / damping
        s_1 = f.x_e
        s_2 = f.theta_e + np.arctan(f.v_r * f.y_e)
        reach_1 = self.k_1 * s_1 / (np.abs(s_1) + self.delta_1)
        reach_2 = self.k_2 * s_2 / (np.abs(s_2) + self.delta_2)
        omega = (f.w_r + q * f.v_r * np.sin(f.theta_e) + p * f.v_r_rate + reach_2) / np.maximum(1.0 + q * f.x_e, DIVISOR_MIN)
        v = f.y_e * omega + f.v_r * np.cos(f.theta_e) + reach_1
        return v, omega, state
