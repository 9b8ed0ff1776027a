"""FBTC: flatness-based tracking control (paper eq. 17-22).

Control law (eq. 22), e_i = lambda_i1 - lambda_id (e_1 = x - x_r, e_2 = y - y_r):

    (u_r1, u_r2) = B_rob^-1 (x_r'' - sigma_x2 e_1' - sigma_x1 e_1,  y_r'' - sigma_y2 e_2' - sigma_y1 e_2)

with the gains of eq. 21 placing both poles of each Brunovsky chain (eq. 16) by eq. 19-20,

    s^2 + sigma_2 s + sigma_1 = s^2 + 2 m eps_c s + eps_c^2,   sigma_1 = eps_c^2,  sigma_2 = 2 m eps_c,

so without uncertainty each error obeys e'' + 2 m eps_c e' + eps_c^2 e = 0. The paper's gains
(section IV) are the defaults: m_x = m_y = 1, eps_xc = eps_yc = 2 (a double pole at -2 rad/s).
B_rob^-1, the dynamic extension and the v = 0 guard: :mod:`wmr_baselines.flatness`.
"""

from __future__ import annotations

import numpy as np

from wmr_baselines.base import check_gain
from wmr_baselines.flatness import V_MIN, FlatnessAgent


class FBTC(FlatnessAgent):
    """Flatness-based tracking control, eq. 22 with the gains of eq. 21.

    m_x, m_y [-]: damping of eq. 19-20; eps_xc, eps_yc [rad/s]: their natural frequencies.
    """

    name = "fbtc"

    def __init__(
        self, m_x: float = 1.0, m_y: float = 1.0, eps_xc: float = 2.0, eps_yc: float = 2.0, dt: float = 0.01, v_min: float = V_MIN
    ) -> None:
        super().__init__(dt, v_min)
        self.m_x, self.m_y = check_gain("m_x", m_x), check_gain("m_y", m_y)
        self.eps_xc, self.eps_yc = check_gain("eps_xc", eps_xc), check_gain("eps_yc", eps_yc)
        self.sigma_1 = np.array([self.eps_xc**2, self.eps_yc**2])  # eq. 21
        self.sigma_2 = np.array([2.0 * self.m_x * self.eps_xc, 2.0 * self.m_y * self.eps_yc])

    def flat_acceleration(self, error, error_rate, ref_acceleration, state):
        return ref_acceleration - self.sigma_2 * error_rate - self.sigma_1 * error, state  # eq. 17-18, 22
