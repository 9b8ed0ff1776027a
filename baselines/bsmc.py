"""``bsmc``: disturbance-aware backstepping sliding mode control on the flat outputs.

The paper compares FSMC against a "BSMC" whose law and gains it never gives (section IV). This is
the second of our two stand-ins, the one that sees the disturbance (the first, ``bsmc-kinematic``,
sees only the pose: :mod:`wmr_baselines.bsmc_kinematic`). It gets exactly what FSMC gets: the measured
velocity error e' (eq. 23's x', y', slip and wind included, minus p_r') and the reference's p_r''.

Source: the basic backstepping sliding-mode controller of J. Liu's textbooks (J. Liu, X. Wang,
"Advanced Sliding Mode Control for Mechanical Systems", Springer 2012, and J. Liu, "Sliding Mode
Control Using MATLAB", Academic Press 2017, each in its chapter on backstepping sliding mode
control), designed to reject a bounded disturbance d, |d| <= D, of the plant x_1' = x_2,
x_2' = f + b u + d. Liu's steps, with x_d the reference:

    z_1 = x_1 - x_d,   alpha_1 = -c_1 z_1 + x_d',   z_2 = x_2 - alpha_1,   V_1 = z_1^2 / 2
    sigma = k_1 z_1 + z_2,   V = V_1 + sigma^2 / 2
    u = [-f + alpha_1' - k_1 (z_2 - c_1 z_1) - h (sigma + beta sgn(sigma))] / b

The flat outputs of the extended WMR (eq. 12-15) are such a plant, per axis: x_1 = x (or y),
x_2 = x', f = 0, b u = a the flat acceleration that B_rob^-1 turns into the command (eq. 15), and
d = Delta, the part of the realized p'' the command does not produce (slip, wind). Combining
flatness, backstepping and sliding mode so is as in A. J. Koshkouei, K. J. Burnham, A. S. I.
Zinober, "Flatness, backstepping and sliding mode controllers for nonlinear systems" (in
"Advances in Variable Structure and Sliding Mode Control", Springer LNCIS 334, 2006). With
z_1 = e and z_1' = z_2 - c_1 z_1 = e', alpha_1' = p_r'' - c_1 e', so c_1 and k_1 enter the law
only through c = c_1 + k_1, and with the boundary layer of eq. 38 in place of sgn:

    sigma = e' + c e,   a = p_r'' - c e' - h (sigma + beta Sat(sigma / phi)),   (u_r1, u_r2) = B_rob^-1 a

This is FSMC's sliding variable (eq. 26-27 with beta_FSMC = c) and FSMC's equivalent control; the
laws differ in the reaching law: FSMC's s' = -kappa Sat(s / a_s) (eq. 30, 38), a constant rate,
against Liu's sigma' = -h sigma - h beta Sat(sigma / phi), a constant plus a proportional rate.
B_rob^-1, the dynamic extension and the v = 0 guard are FSMC's (:mod:`wmr_baselines.flatness`).

Lyapunov argument. With the realized e'' = a - p_r'' + Delta, sigma' = -h sigma - h beta Sat + Delta
and e' = sigma - c e, so

    V' = e e' + sigma sigma' = -c e^2 + e sigma - h sigma^2 - h beta sigma Sat(sigma / phi) + sigma Delta
       <= -(e, sigma) M (e, sigma)^T - |sigma| (h beta - |Delta|)   for |sigma| >= phi,   M = [[c, -1/2], [-1/2, h]].

M > 0 iff 4 c h > 1 (Liu's condition det Q > 0: det Q = h (c_1 + k_1) - 1/4). A disturbance
|Delta| <= h beta per axis is rejected: outside the layer V' <= -2 lambda_min(M) V, so the state
enters |sigma| < phi; inside it sigma' = -H sigma + Delta with H = h (1 + beta / phi), so
|sigma| <= D / H and, from e' = -c e + sigma, |e| <= D / (c H) ultimately. Beyond h beta the
proportional term still bounds |sigma| by (|Delta| - h beta) / h. Without disturbance the error
inside the layer obeys e'' + (c + H) e' + c H e = 0, roots -c and -H, so |e| decays at the rate
min(c, H) (``tests/test_baselines.py`` fits it). Sampling at dt needs H dt < 2 (explicit Euler of
sigma' = -H sigma): grid points beyond it chatter (see below).

The disturbance it rejects, against the paper scenario's (eq. 39). Differentiating eq. 23 with
v_t = k_t v, v_s = k_s v (eq. 24), theta' = omega + omega_s, n = (cos th, sin th),
n_perp = (-sin th, cos th), g = (sin th, -cos th):

    Delta = p'' - B_rob (v', omega) = w' + v' (k_t n + k_s g) + v [(k_t omega + (1 + k_t) omega_s) n_perp + k_s (omega + omega_s) n]

With k_t = k_s = 0.3, omega_s = 2 rad/s, w = 3 cos(2t) (1, 1): the wind alone gives |w'_i| <= 6
m/s^2 per axis; on the circle omega is about -1 rad/s (theta' = 1), so the slip adds about
2.3 |v| m/s^2 across the robot, and against the gust the commanded |v| reaches about 4 m/s
(eq. 23: (1 + k_t) v n ~ p_r' - w), so |Delta| peaks near 8.5 + 9 ~ 18 m/s^2 (norm). Measured
(realized minus commanded flat acceleration, per axis, at the defaults): on the paper scenario
median 4.5, 90th percentile 7.5, 99th 25 m/s^2; on the 32 tuning robots 1.1, 3.5 and 7.7; rare
spikes to 330 m/s^2 are the wheel limits and the v = 0 guard, which no bounded gain covers. The
defaults' h beta = 10 m/s^2 (FSMC's kappa) rejects the paper's 90th percentile outright; beyond it
the layer's H = 65 1/s and the proportional term take over: sigma leaves the layer in 1.2 % of the
paper's periods, and the ultimate bound |e| <= D / (c H) = 7.7 mm at D = 25 m/s^2 (the 99th
percentile) matches the measured max |e| of 6.3 mm after the first second. bsmc-kinematic's
virtual control, by contrast, caps the lateral speed it can command at v_r, so it cannot reject
the paper's wind at any gain (:mod:`wmr_baselines.bsmc_kinematic`).

Defaults c = 50 1/s, h = 40 1/s, beta = 0.25 m/s (h beta = 10 m/s^2), phi = 0.4 m/s (H = 65 1/s),
by the grid ``wmr tune bsmc --sampler grid --objective return --episodes 32`` (32 random robots seeded 1000..1031,
ranked by the environment's mean return as the other sweeps). A first grid (c 5, 10, 20, 30, 50;
h 2, 5, 10, 20; beta 0.5, 1, 2, 4; phi 0.05, 0.1, 0.2) put its best on its edge (c = 50, h = 20,
beta = 0.5, phi = 0.2: return 1025.53, mean IAE 0.0187 m s), so the grid was moved to the one in
``wmr_bench.tuning.GRIDS`` (c 10, 20, 30, 50, 70, 100; h 5, 10, 20, 40; beta 0.25, 0.5, 1, 2;
phi 0.1, 0.2, 0.4). Its top set, c = 70, h = 40, beta = 0.25, phi = 0.4 (return 1026.16, IAE
0.0153), chatters on the paper scenario (P_avg 10656: c dt = 0.7 is near the sampling limit and
the loop feeds its own Delta, median 20 m/s^2 there), so the default is the second (return
1025.78, mean IAE 0.0177 m s, P_avg 59.8; paper scenario IAE 0.0327 m s, P_avg 176). The top
dozen sets lie within 1 of each other in return (1025.2 to 1026.2), so going further out buys
nothing the seeds tell apart; sets with H dt > 2 chatter (returns down to 839), none terminated.
At the defaults c dt = 0.5 and H dt = 0.65, too coarse for the continuous-time decay rate: the
nominal offset start decays at 20 to 38 1/s instead of 50 (the tests fit the rate at c = 5, 10).
Most of the edge over ``fsmc`` is the gains: at FSMC's surface slope and switching amplitude (c =
5, h beta = 10: h = 10, beta = 1, phi = 0.2) the paper-scenario IAE is 0.292 m s (fsmc 0.408) at
P_avg 63.5 (fsmc 48.7), and 0.116 m s over the tuning robots (fsmc 0.138).
"""

from __future__ import annotations

from wmr_baselines.base import check_gain
from wmr_baselines.flatness import V_MIN, FlatnessAgent
from wmr_baselines.fsmc import boundary_layer, sliding_surface


class BSMC(FlatnessAgent):
    """Backstepping sliding mode control (Liu's basic design) on the flat outputs, per axis.

    c [1/s]: slope of the sliding variable sigma = e' + c e (Liu's c_1 + k_1); h [1/s]: gain of
    the reaching law's proportional term; beta [m/s]: its switching term's size relative to h
    (switching amplitude h beta [m/s^2]); phi [m/s]: boundary layer width of Sat(sigma / phi).
    """

    name = "bsmc"

    def __init__(
        self, c: float = 50.0, h: float = 40.0, beta: float = 0.25, phi: float = 0.4, dt: float = 0.01, v_min: float = V_MIN
    ) -> None:
        super().__init__(dt, v_min)
        self.c, self.h = check_gain("c", c), check_gain("h", h)
        self.beta, self.phi = check_gain("beta", beta), check_gain("phi", phi)

    def flat_acceleration(self, error, error_rate, ref_acceleration, state):
        sigma = sliding_surface(error, error_rate, self.c)  # sigma = k_1 z_1 + z_2 = e' + (c_1 + k_1) e
        reaching = self.h * (sigma + self.beta * boundary_layer(sigma, self.phi))
        return ref_acceleration - self.c * error_rate - reaching, state  # alpha_1' - k_1 z_1' - h (sigma + beta Sat)
