"""STSMC: flatness-based super-twisting sliding mode control (beyond the paper).

FSMC (eq. 35-37) with its switching term -kappa sgn(s) replaced by Levant's super-twisting
algorithm, a continuous second-order sliding mode law (A. Levant, "Sliding order and sliding
accuracy in sliding mode control", Int. J. Control 58(6), 1993; "Higher-order sliding modes,
differentiation and output-feedback control", Int. J. Control 76(9-10), 2003):

    s = e' + beta e                                                  (eq. 26-27)
    a = p_r'' - beta e' - k_1 |s|^(1/2) sgn(s) + z,   z' = -k_2 sgn(s)   (in place of eq. 35-36)
    (u_r1, u_r2) = B_rob^-1 a                                         (eq. 15, 37)

per axis. With a a disturbance Delta of the flat acceleration, s' = -k_1 |s|^(1/2) sgn(s) + z + Delta,
and z learns -Delta: s and s' reach zero in finite time if |Delta'| <= L and the gains are large
enough. The defaults are Levant's (2003) recommended k_1 = 1.5 sqrt(L), k_2 = 1.1 L: they satisfy
the necessary k_2 > L but not Levant's (1993) sufficient condition k_1^2 >= 4 L (k_2 + L) / (k_2 - L)
(= 84 L for k_2 = 1.1 L), which is conservative. z is integrated by explicit Euler at the control
period and clamped to |z| <= z_max (anti-windup: z must only reach the disturbance's size); it
is the agent's state, (n, 2), reset to 0 at an episode's start.

Measured disturbance (``fsmc``-style loop, |Delta| from the realized minus the commanded flat
acceleration): on the paper scenario |Delta'| has median 21, 90th percentile 50 and 99th 495 m/s^3,
on 20 random-scenario robots 10, 24 and 81; the rare spikes beyond are the wheel limits and the
v = 0 guard, which no finite L covers. |Delta| itself reaches 15 m/s^2 (99th percentile, paper).

Defaults, by the grid ``wmr tune stsmc --sampler grid --objective return --episodes 32`` (grid beta 5, 12, 20, 30, 50;
L 10, 20, 40, 80, 160; z_max 5, 10, 20; 32 random robots seeded 1000..1031, ranked by the
environment's mean return): beta = 30 1/s, L = 40 m/s^3 (k_1 = 9.5, k_2 = 44), z_max = 5 m/s^2,
mean IAE 0.027 m s (return 1022.9); z_max = 10 or 20, beta = 20 or 50 lose a little (1022.4 to
1022.6), and beta = 5 (the paper's) gives 0.057 (1017.3). So z only covers the
slow part of Delta and the k_1 term the rest. The surface slope, not the switching law, is most of
STSMC's edge over ``fsmc`` at the paper's gains (beta = 5): at beta = 5, L = 40, z_max = 20 its
mean IAE over seeds 0..19 is 0.086 m s against fsmc's 0.191.
"""

from __future__ import annotations

import math

import numpy as np

from wmr_baselines.base import check_gain
from wmr_baselines.flatness import V_MIN, FlatnessAgent
from wmr_baselines.fsmc import sliding_surface


class STSMC(FlatnessAgent):
    """Super-twisting FSMC.

    beta [1/s]: sliding surface slope (eq. 26-27, both axes); disturbance_rate_bound L [m/s^3]:
    the assumed bound on |Delta'|, giving k_1 = 1.5 sqrt(L) [m^(1/2)/s^(3/2)] and k_2 = 1.1 L
    [m/s^3] unless these are given; z_max [m/s^2]: clamp on the integral term.
    """

    name = "stsmc"
    state_dim = 2

    def __init__(
        self,
        beta: float = 30.0,
        disturbance_rate_bound: float = 40.0,
        k_1: float | None = None,
        k_2: float | None = None,
        z_max: float = 5.0,
        dt: float = 0.01,
        v_min: float = V_MIN,
    ) -> None:
        super().__init__(dt, v_min)
        self.beta = check_gain("beta", beta)
        self.disturbance_rate_bound = check_gain("disturbance_rate_bound", disturbance_rate_bound)
        self.k_1 = 1.5 * math.sqrt(self.disturbance_rate_bound) if k_1 is None else check_gain("k_1", k_1)
        self.k_2 = 1.1 * self.disturbance_rate_bound if k_2 is None else check_gain("k_2", k_2)
        self.z_max = check_gain("z_max", z_max)

    def flat_acceleration(self, error, error_rate, ref_acceleration, state):
        s = sliding_surface(error, error_rate, self.beta)
        z = np.clip(state, -self.z_max, self.z_max)  # a state passed in beyond the clamp is held at it, as the law's own would be
        a = ref_acceleration - self.beta * error_rate - self.k_1 * np.sqrt(np.abs(s)) * np.sign(s) + z
        return a, np.clip(z - self.k_2 * np.sign(s) * self.dt, -self.z_max, self.z_max)
