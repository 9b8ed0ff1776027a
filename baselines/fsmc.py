"""FSMC: flatness-based sliding mode control (paper eq. 26-38), with sgn or with a boundary layer.

Sliding variables (eq. 26-27), e_1 = x - x_r, e_2 = y - y_r:

    s_x = e_1' + beta_1 e_1,   s_y = e_2' + beta_2 e_2

The reaching law s' = -kappa sgn(s) (eq. 30, sign as in eq. 33-34) gives the flat accelerations
(eq. 35-36) and, through B_rob^-1, the control (eq. 37):

    (u_r1, u_r2) = B_rob^-1 (x_r'' - beta_1 e_1' - kappa_1 sgn(s_x),  y_r'' - beta_2 e_2' - kappa_2 sgn(s_y))

``fsmc`` replaces sgn by the boundary-layer saturation of eq. 38, Sat(s) = s / a_s for |s| <= a_s
and sgn(s) beyond; ``fsmc-sign`` is eq. 37 with sgn itself (a_s = 0). On the surface s = 0 the
error decays as e' = -beta e (eq. 28-29); inside the boundary layer s itself decays at the rate
kappa / a_s. A disturbance of the flat acceleration bounded by kappa is rejected (eq. 32 with
V_s = s^2 / 2: V_s' = s (Delta - kappa sgn s) < 0 when |Delta| < kappa).

Paper's gains (section IV) as defaults: beta_1 = beta_2 = 5 [1/s], kappa_1 = kappa_2 = 10 [m/s^2],
a_s = 0.2 [m/s]. B_rob^-1, the dynamic extension, the v = 0 guard and why e' is the *measured*
velocity error: :mod:`wmr_baselines.flatness`.
"""

from __future__ import annotations

import numpy as np

from wmr_baselines.base import check_gain
from wmr_baselines.flatness import V_MIN, FlatnessAgent


def sliding_surface(error: np.ndarray, error_rate: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """s = e' + beta e (eq. 26-27), per axis."""
    return error_rate + beta * error


def boundary_layer(s: np.ndarray, a_s: float) -> np.ndarray:
    """Sat(s) of eq. 38: s / a_s inside |s| <= a_s, sgn(s) outside; a_s = 0 is sgn itself (eq. 37)."""
    return np.sign(s) if a_s == 0.0 else np.clip(s / a_s, -1.0, 1.0)


class FSMC(FlatnessAgent):
    """Flatness-based sliding mode control, eq. 37 with Sat of eq. 38 (``a_s`` = 0: sgn, ``fsmc-sign``).

    beta_1, beta_2 [1/s]: sliding surface slopes (eq. 26-27); kappa_1, kappa_2 [m/s^2]: switching
    gains (eq. 35-36); a_s [m/s]: boundary layer width (eq. 38), 0 for the pure sgn law.
    """

    def __init__(
        self,
        beta_1: float = 5.0,
        beta_2: float = 5.0,
        kappa_1: float = 10.0,
        kappa_2: float = 10.0,
        a_s: float = 0.2,
        dt: float = 0.01,
        v_min: float = V_MIN,
    ) -> None:
        super().__init__(dt, v_min)
        self.beta = np.array([check_gain("beta_1", beta_1), check_gain("beta_2", beta_2)])
        self.kappa = np.array([check_gain("kappa_1", kappa_1), check_gain("kappa_2", kappa_2)])
        self.a_s = check_gain("a_s", a_s, positive=False)
        self.name = "fsmc-sign" if self.a_s == 0.0 else "fsmc"

    def flat_acceleration(self, error, error_rate, ref_acceleration, state):
        s = sliding_surface(error, error_rate, self.beta)
        return ref_acceleration - self.beta * error_rate - self.kappa * boundary_layer(s, self.a_s), state  # eq. 35-38
