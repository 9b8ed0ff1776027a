"""Delay and lag compensation for the classical laws: a Smith-predictor-style forward prediction (beyond the paper).

Under the env's ``latency`` k (:mod:`wmr_gym.stressors`) the command issued at step j acts over period j + k, so a law
that answers the observation of time t_j acts on a robot that has since moved for k periods under the commands still
in flight. :class:`Predicted` wraps any classical law (an :class:`~wmr_baselines.base.Agent`) and hands it, instead of
the observation of t_j, the observation predicted for t_{j+k}: the time its command starts to act (O. J. M. Smith's
predictor, 1957, on the nominal model instead of a plant copy). The law itself is unchanged.

What the wrapper keeps per robot (its state, after the wrapped law's): the last K + 2 commands it issued (newest
first; K the nominal latency), the applied (v, omega) and heading observed one period before, the estimate of the
angular slip, the identification scores below, and whether the episode has started. All of it is reset at
``episode_start``; on an episode's first step the commands in flight are taken to be the applied (v, omega) then
observed, which is what the env holds at reset (the start's last command, pending for k periods).

The prediction, every period, for each robot:

1. **Commands in flight.** With latency L the commands issued at j - L, ..., j - 1 (the history's entries L - 1 to 0)
   act over periods j, ..., j + L - 1, each through the action box, the nominal wheel map (eq. 2-3 inverted),
   the actuator lag and the wheel limits, exactly as :func:`wmr_gym.stressors.actuate` applies them with the
   nominal r, b.
2. **Actuator lag.** A first-order lag of time constant tau per wheel (w' = (u - w) / tau), exactly discretised:
   the period's mean speed u + (w - u) (tau / dt)(1 - a) and the end speed u + (w - u) a, a = exp(-dt / tau). The
   lag's state w now is not remembered but recovered from the observation: the applied (v, omega) observed is the
   odometry of the wheels' mean speed over the last period (``Obs.APPLIED_SPEED/TURN_RATE``, nominal r, b), and
   with the command u that acted over it known, w_end = u + (mean - u) a / ((tau / dt)(1 - a)). So the
   model's lag state never drifts from the robot's.
3. **Eq. 23 forward.** The pose is stepped by eq. 23 with slip and wind unknown, replaced (``disturbance=True``) by
   their estimate from the measurement: d = p'_measured - v_applied (cos th, sin th) (eq. 23's first two rows: the
   translational slip and the wind together, in the world frame) and the angular slip omega_s from two consecutive
   headings, (theta_j - theta_{j-1}) / dt - omega_applied (eq. 23's third row), low-pass filtered
   (:data:`ANGULAR_SLIP_SMOOTHING`) because heading noise differentiated at 100 Hz is large. Both are held constant
   over the prediction, and each period is integrated exactly by :func:`wmr_gym.dynamics.exact_step` (the env's
   own closed form), the estimated d adding d dt. With ``trend=True`` (the default) d is extrapolated by its rate,
   the difference of consecutive estimates over dt averaged with weight :data:`DRIFT_RATE_SMOOTHING`: the wind is a
   sum of sinusoids, so over 50 ms it is nearer a line than a constant. ``disturbance=False`` predicts with eq. 23
   at d = omega_s = 0 (and no trend).
4. **The reference forward.** The agent does not know the reference as a function of time (the observation holds
   no time and no trajectory parameters), so it extrapolates it from what the observation gives, p_r' and p_r''
   now, held as a constant tangential acceleration and turn rate (a unicycle of the reference, exact on a circle,
   the trajectories' main part; :func:`wmr_baselines.reference_ahead.reference_ahead`, the MPC's model too), by
   :data:`REFERENCE_SUBSTEPS` midpoint steps; a reference at rest moves by p_r'' T^2 / 2. Over 5 periods on the
   default references its position error is below 1e-4 m.
5. **The predicted observation** is rebuilt by :func:`wmr_gym.observation.observation_terms` from the predicted
   error e + (p(T) - p) - (p_r(T) - p_r), the predicted ground velocity v_last (cos th(T), sin th(T)) + d, the
   predicted heading, the extrapolated p_r', p_r'' and the mean (v, omega) of the last predicted period: every
   entry the laws read, in the env's own layout.
6. **Lag inversion** (``lag_periods`` H, default 1; 0: off). The law's command (v, omega) is a wheel speed w* it
   wants now; through the lag the wheel only approaches it. The command sent is, per wheel, the one whose lagged
   speed reaches w* after H periods held, u = (w* - w a^H) / (1 - a^H), from the motor speed w predicted for when
   the command starts to act (steps 1-2): H = 1 reaches w* at the period's end (full inversion), a larger H is
   gentler. The wheel limits of the env bound what it can ask.

**Which latency and lag.** The loop's nominal parameters come from the env's configuration (:meth:`Predicted.for_env`,
and ``make_agent(name, env=env)``): the arguments ``latency`` and ``actuator_lag`` and the nominal r, b, wheel limit,
dt; never an episode's draws. In the env's ``"random"`` scenario those arguments are upper bounds: each episode
draws its latency in {0, ..., k} and its lag in [0, tau]. With ``identify=True`` (the default) the wrapper
therefore identifies them online among the candidates L in {0, ..., k} and tau in tau x :data:`LAG_SHARES`, from
what it knows and sees alone: each candidate predicts the applied (v, omega) the odometry will show from the
commands the agent issued (steps 1-2), and the candidate with the least sum of squared wheel-speed errors since the
episode's start is used (ties: the nominal one). The odometry is noise-free and unaffected by the model mismatch
(both maps use the nominal r, b), so a wrong candidate is told apart as soon as the commands vary.
``identify=False`` always predicts with the nominal (k, tau).

With latency 0 (or an identified latency of 0) the wrapped law sees the observation itself, and with lag 0 (or
``lag_periods=0``) its command is sent as it is: with both the wrapper is exactly the law.

What each part buys (mean IAE [m s] / P_avg over ``wmr bench``'s 100 held-out random episodes; the rows of
``docs/agents.md``): at latency 5, STSMC alone 14.9 / 1296 (2 of 100 diverged); with the prediction and the held
disturbance estimate 0.093 / 24; with its trend 0.054 / 26. Without the identification (always the nominal 5
periods, where the episode drew 0 to 5) 6.5: predicting too far is as harmful as not predicting; without the
disturbance estimate 3.9. At actuator lag 0.1 s, STSMC alone 0.665 / 51.6, with the lag inversion 0.040 / 23.0.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from wmr_baselines.base import COMMAND_LIMIT, Agent
from wmr_baselines.reference_ahead import reference_ahead
from wmr_gym.disturbances import Disturbance
from wmr_gym.dynamics import GEOMETRY_LIMITS, RobotGeometry, body_to_wheels, exact_step, wheels_to_body
from wmr_gym.observation import Obs, observation_terms
from wmr_gym.stressors import LARGEST_LEVELS, lag_weights
from wmr_gym.validation import check_integer, check_number, check_real

LAG_SHARES = (1.0, 0.75, 0.5, 0.25, 0.0)
"""Candidate lags as shares of the nominal tau (the ``"random"`` scenario draws it uniformly in [0, tau])."""
ANGULAR_SLIP_SMOOTHING = 0.05
"""Weight of a new heading-difference sample in the angular slip's exponential average (about 20 periods, 0.2 s at
the default dt): heading noise of 0.01 rad becomes 1.4 rad/s of noise on one sample, 0.23 rad/s after it."""
DRIFT_RATE_SMOOTHING = 0.1
"""Weight of a new sample of the translational disturbance's rate (its difference over one period) in its exponential
average (``trend=True``): chosen among 0.02, 0.05, 0.1 and 0.2 on seeds 1000-1099 (none of the benchmark's held-out
ones) at latency 5, where stsmc-predicted's mean IAE was 0.066, 0.053, 0.049 and 0.049 (P_avg 22.6, 23.0, 24.1, 27.6);
on the realistic env 0.1 and 0.05 give the same (0.066)."""
REFERENCE_SUBSTEPS = 8
"""Midpoint steps of the reference's extrapolation over the predicted interval."""
MAX_LATENCY = 100
"""Largest latency [periods] the wrapper predicts over (1 s at the default dt): its state holds that many commands."""


@dataclass(frozen=True)
class Loop:
    """The loop's nominal parameters: latency [periods], actuator lag tau [s], control period dt [s], wheel radius r and
    half track b [m], wheel speed limit [rad/s]; :func:`loop_of` reads them from an env's configuration."""

    latency: int = 0
    actuator_lag: float = 0.0
    dt: float = 0.01
    r: float = 0.1
    b: float = 0.15
    wheel_speed_limit: float = 60.0

    @cached_property
    def geometry(self) -> RobotGeometry:
        """The nominal r, b and wheel limit as the env's geometry (its wheel map, eq. 2-3, and action box)."""
        return RobotGeometry(self.r, self.b, self.wheel_speed_limit)

    def __post_init__(self) -> None:
        check_integer("latency", self.latency, 0, MAX_LATENCY)
        check_number("actuator_lag", self.actuator_lag, positive=False, maximum=LARGEST_LEVELS["actuator_lag"])
        check_number("dt", self.dt)
        for name, (low, high) in GEOMETRY_LIMITS.items():
            check_real(name, getattr(self, name), low, high, low_open=low == 0.0)


def loop_of(env: Any) -> Loop:
    """The nominal :class:`Loop` of a WMRSlip env (single or vector, wrapped or not): its arguments, not its draws."""
    config = getattr(getattr(env, "unwrapped", env), "config", None)
    if config is None or not hasattr(config, "stressors") or not hasattr(config, "geometry"):
        raise ValueError(f"env must be a WMRSlip environment (one with a config of stressors and geometry), got {type(env).__name__}")
    geometry, levels = config.geometry, config.stressors
    return Loop(int(levels.latency), float(levels.actuator_lag), float(config.dt), geometry.r, geometry.b, geometry.wheel_speed_limit)


def lag_constants(tau: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per lag tau [s]: the decay a = exp(-dt / tau) and the mean weight (tau / dt)(1 - a) of the env's own lag
    (:func:`wmr_gym.stressors.lag_weights`) and a / mean weight, all 0 at tau = 0 (no lag)."""
    lagging = tau > 0.0
    decay, mean_weight = lag_weights(tau, dt)
    return decay, mean_weight, np.where(lagging, decay / np.where(lagging, mean_weight, 1.0), 0.0)


class Predicted(Agent):
    """A classical law fed the observation predicted over the loop's delay (module docstring).

    :param law: the wrapped agent (any :class:`~wmr_baselines.base.Agent`; its state rides in this one's).
    :param loop: the nominal :class:`Loop` (default: no latency, no lag: the wrapper is the law).
    :param disturbance: predict with the estimated slip and wind (True) or with eq. 23 at zero disturbance.
    :param identify: identify the episode's latency in {0..k} and lag in tau x :data:`LAG_SHARES` online (True) or
        always use the nominal ones.
    :param trend: extrapolate the translational disturbance estimate by its rate (True) or hold it.
    :param lag_periods: H of the lag inversion (module docstring, step 6), 0 (off) or at least 1.
    """

    privileged = False
    """It hands the law only the predicted observation, never the env's privileged preview: no privileged law is wrapped."""

    def __init__(self, law: Agent, loop: Loop | None = None, disturbance: bool = True, identify: bool = True, trend: bool = True,
                 lag_periods: float = 1.0) -> None:  # fmt: skip
        if not isinstance(law, Agent) or getattr(law, "privileged", False):
            raise ValueError(f"law must be a classical agent (a wmr_baselines Agent) without a privileged preview, got {law!r}")
        loop = Loop(dt=law.dt) if loop is None else loop
        if not isinstance(loop, Loop):
            raise ValueError(f"loop must be a wmr_baselines.prediction.Loop, got {type(loop).__name__}")
        if loop.dt != law.dt:
            raise ValueError(f"dt: the law assumes a control period of {law.dt} s, the loop's is {loop.dt} s")
        for name, value in (("disturbance", disturbance), ("identify", identify), ("trend", trend)):
            if not isinstance(value, bool):
                raise ValueError(f"{name} must be True or False, got {value!r}")
        self.lag_periods = check_real("lag_periods", lag_periods, 0.0, 1e6)
        if 0.0 < self.lag_periods < 1.0:
            raise ValueError(f"lag_periods must be 0 (no lag inversion) or at least 1, got {lag_periods!r}")
        super().__init__(loop.dt)
        self.law, self.loop, self.disturbance, self.identify, self.trend = law, loop, disturbance, identify, trend
        self.name = f"{law.name}-predicted"
        k = loop.latency
        latencies = np.arange(k, -1, -1) if identify else np.array([k])
        shares = np.array(LAG_SHARES if identify and loop.actuator_lag > 0.0 else (1.0,))
        self._latencies = np.repeat(latencies, len(shares))  # candidates, the nominal first (it wins ties)
        self._decay, self._mean_weight, self._recovery = lag_constants(np.tile(shares, len(latencies)) * loop.actuator_lag, loop.dt)
        self._depth = k + 2  # the commands of the last k + 2 periods: the identification looks one period further back
        self._candidates = len(self._latencies)
        # state: law's | commands v, omega (depth each) | last applied v, omega | last cos, sin | omega_s | last d (x, y), its rate
        # (x, y) | scores of the candidates | started
        self._law_dim = law.state_dim
        self.state_dim = self._law_dim + 2 * self._depth + 9 + self._candidates + 1

    def for_env(self, env: Any) -> Predicted:
        """This agent for ``env``'s nominal loop (:func:`loop_of`): what ``wmr bench`` calls for each condition's env."""
        return Predicted(self.law, loop_of(env), self.disturbance, self.identify, self.trend, self.lag_periods)

    def with_sent(self, state: np.ndarray, v: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """A copy of ``state`` (n, state_dim) whose newest command in flight is (v, omega) (n,): what was sent in the last
        period when a wrapper changed this agent's command after it (a learned residual over it, ``wmr_train.action_map``),
        so that the prediction and the identification run on the commands the robot received, not on this agent's own."""
        state = np.array(state, dtype=np.float64)
        state[:, self._law_dim], state[:, self._law_dim + self._depth] = v, omega
        return state

    @property
    def passthrough(self) -> bool:
        """Whether the wrapper is the law itself (latency 0: nothing in flight to predict over; and no lag to invert)."""
        return self.loop.latency == 0 and (self.loop.actuator_lag == 0.0 or self.lag_periods == 0.0)

    def initial_state(self, n: int) -> np.ndarray | None:
        state = np.zeros((n, self.state_dim))
        if self._law_dim:
            state[:, : self._law_dim] = self.law.initial_state(n)
        return state

    def _wheels(self, v: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Right and left wheel speeds of (v, omega), eq. 2-3 inverted with the nominal r, b."""
        return body_to_wheels(self.loop.geometry, v, omega)

    def _body(self, right: np.ndarray, left: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v, omega) of wheel speeds, eq. 2-3 with the nominal r, b (the odometry)."""
        return wheels_to_body(self.loop.geometry, right, left)

    def act(self, obs: np.ndarray, state: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        if self.passthrough:
            law_state = None if self._law_dim == 0 else state[:, : self._law_dim]
            v, omega, law_state = self.law.act(obs, law_state)
            if self._law_dim:
                state[:, : self._law_dim] = law_state
            return v, omega, state
        n, depth, law_dim = obs.shape[0], self._depth, self._law_dim
        at = law_dim
        history_v, history_omega = state[:, at : at + depth], state[:, at + depth : at + 2 * depth]
        at += 2 * depth
        last_v, last_omega, last_cos, last_sin, omega_s = (state[:, at + i] for i in range(5))
        last_dx, last_dy, rate_x, rate_y = (state[:, at + 5 + i] for i in range(4))
        scores = state[:, at + 9 : at + 9 + self._candidates]
        started = state[:, -1] > 0.5
        applied_v, applied_omega = obs[:, Obs.APPLIED_SPEED], obs[:, Obs.APPLIED_TURN_RATE]
        c, s = obs[:, Obs.COS_HEADING], obs[:, Obs.SIN_HEADING]
        new = ~started
        history_v[new], history_omega[new] = applied_v[new, None], applied_omega[new, None]  # the env's pending at reset
        last_v[new], last_omega[new], last_cos[new], last_sin[new], omega_s[new] = applied_v[new], applied_omega[new], c[new], s[new], 0.0
        scores[new] = 0.0

        # identification: each candidate's predicted odometry of the last period against the observed one
        if self.identify and self._candidates > 1:
            lat = self._latencies
            u_r, u_l = self._wheels(history_v[:, lat], history_omega[:, lat])  # acted over the last period
            p_r, p_l = self._wheels(history_v[:, lat + 1], history_omega[:, lat + 1])  # over the one before
            seen_r, seen_l = self._wheels(last_v, last_omega)  # the odometry of the period before
            limit = self.loop.wheel_speed_limit
            observed_r, observed_l = self._wheels(applied_v, applied_omega)
            errors = 0.0
            for u, p, seen, observed in ((u_r, p_r, seen_r, observed_r), (u_l, p_l, seen_l, observed_l)):
                motor = np.clip(p + (seen[:, None] - p) * self._recovery, -limit, limit)  # lag state at the last period's start
                mean = np.clip(u + (motor - u) * self._mean_weight, -limit, limit)
                errors = errors + (mean - observed[:, None]) ** 2
            scores[started] += errors[started]
        best = np.argmin(scores, axis=1) if self._candidates > 1 else np.zeros(n, dtype=int)
        latency = self._latencies[best]

        # the disturbance estimate (eq. 23): translational from the measured velocity, angular from the headings
        ref_v = obs[:, [Obs.REF_VELOCITY_X, Obs.REF_VELOCITY_Y]]
        velocity = obs[:, [Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y]] + ref_v
        turned = np.arctan2(last_cos * s - last_sin * c, last_cos * c + last_sin * s)
        sample = turned / self.dt - applied_omega
        omega_s[started] += ANGULAR_SLIP_SMOOTHING * (sample[started] - omega_s[started])
        if self.disturbance:
            drift_x, drift_y = velocity[:, 0] - applied_v * c, velocity[:, 1] - applied_v * s
            for rate, drift, last in ((rate_x, drift_x, last_dx), (rate_y, drift_y, last_dy)):
                rate[started] += DRIFT_RATE_SMOOTHING * ((drift[started] - last[started]) / self.dt - rate[started])
                rate[new] = 0.0
            last_dx[:], last_dy[:] = drift_x, drift_y
            if not self.trend:
                rate_x, rate_y = np.zeros(n), np.zeros(n)
            slip = omega_s.copy()
        else:
            drift_x, drift_y, slip = np.zeros(n), np.zeros(n), np.zeros(n)
            rate_x, rate_y = np.zeros(n), np.zeros(n)

        drift = (drift_x, drift_y, rate_x, rate_y)
        predicted, motor_r, motor_l, decay = self._predict(obs, history_v, history_omega, latency, best, drift, slip)
        law_state = None if law_dim == 0 else state[:, :law_dim]
        v, omega, law_state = self.law.act(predicted, law_state)
        if law_dim:
            state[:, :law_dim] = law_state
        if self.lag_periods > 0.0 and self.loop.actuator_lag > 0.0:
            v, omega = self._lag_inverted(v, omega, motor_r, motor_l, decay)
        v_sent = np.clip(np.clip(v, -COMMAND_LIMIT, COMMAND_LIMIT), -self._max_speed, self._max_speed).astype(np.float32).astype(float)
        omega_sent = np.clip(np.clip(omega, -COMMAND_LIMIT, COMMAND_LIMIT), -self._max_turn, self._max_turn).astype(np.float32)
        history_v[:, 1:], history_omega[:, 1:] = history_v[:, :-1].copy(), history_omega[:, :-1].copy()
        history_v[:, 0], history_omega[:, 0] = v_sent, omega_sent.astype(float)
        last_v[:], last_omega[:], last_cos[:], last_sin[:] = applied_v, applied_omega, c, s
        state[:, -1] = 1.0
        return v, omega, state

    @property
    def _max_speed(self) -> float:
        return self.loop.geometry.max_speed  # the action box (wmr_gym.env.action_space_for)

    @property
    def _max_turn(self) -> float:
        return self.loop.geometry.max_turn_rate

    def _predict(self, obs: np.ndarray, history_v: np.ndarray, history_omega: np.ndarray, latency: np.ndarray, best: np.ndarray,
                 drift: tuple[np.ndarray, ...], omega_s: np.ndarray) -> np.ndarray:  # fmt: skip
        """The observation predicted ``latency`` periods ahead (rows of latency 0: the observation itself); ``drift``: the
        translational disturbance estimate (x, y) [m/s] now and its rate [m/s^2]."""
        drift_x, drift_y, rate_x, rate_y = drift
        dt, limit = self.dt, self.loop.wheel_speed_limit
        n = obs.shape[0]
        decay, mean_weight, recovery = self._decay[best], self._mean_weight[best], self._recovery[best]
        rows = np.arange(n)
        # the lag's state now, recovered from the last period's odometry and the command that acted over it (step 2)
        u_r, u_l = self._wheels(history_v[rows, latency], history_omega[rows, latency])
        seen_r, seen_l = self._wheels(obs[:, Obs.APPLIED_SPEED], obs[:, Obs.APPLIED_TURN_RATE])
        motor_r = np.clip(u_r + (seen_r - u_r) * recovery, -limit, limit)
        motor_l = np.clip(u_l + (seen_l - u_l) * recovery, -limit, limit)
        x, y = np.zeros(n), np.zeros(n)
        c, s = obs[:, Obs.COS_HEADING].copy(), obs[:, Obs.SIN_HEADING].copy()
        theta = np.arctan2(s, c)
        v, omega = obs[:, Obs.APPLIED_SPEED].copy(), obs[:, Obs.APPLIED_TURN_RATE].copy()
        slip = Disturbance(0.0, 0.0, omega_s, None, None, None, None)
        for period in range(int(latency.max(initial=0))):
            moving = period < latency
            index = np.maximum(latency - 1 - period, 0)  # issued at j - L + period: the oldest in flight first
            cmd_v = np.clip(history_v[rows, index], -self._max_speed, self._max_speed)
            cmd_omega = np.clip(history_omega[rows, index], -self._max_turn, self._max_turn)
            u_r, u_l = self._wheels(cmd_v, cmd_omega)
            mean_r = np.clip(u_r + (motor_r - u_r) * mean_weight, -limit, limit)
            mean_l = np.clip(u_l + (motor_l - u_l) * mean_weight, -limit, limit)
            step_v, step_omega = self._body(mean_r, mean_l)
            middle = (period + 0.5) * dt  # the disturbance's trend, integrated over the period
            nx, ny, ntheta, nc, ns = exact_step(x, y, theta, c, s, step_v, step_omega, slip, dt, (drift_x + rate_x * middle) * dt,
                                                (drift_y + rate_y * middle) * dt)  # fmt: skip
            x, y, theta = np.where(moving, nx, x), np.where(moving, ny, y), np.where(moving, ntheta, theta)
            c, s = np.where(moving, nc, c), np.where(moving, ns, s)
            v, omega = np.where(moving, step_v, v), np.where(moving, step_omega, omega)
            motor_r = np.where(moving, np.clip(u_r + (motor_r - u_r) * decay, -limit, limit), motor_r)
            motor_l = np.where(moving, np.clip(u_l + (motor_l - u_l) * decay, -limit, limit), motor_l)
        horizon = latency * dt
        ahead = reference_ahead(obs, horizon[:, None], REFERENCE_SUBSTEPS)  # module docstring, step 4
        ref_dx, ref_dy, ref_vx, ref_vy, ref_ax, ref_ay = (value[:, 0] for value in ahead)
        terms = observation_terms(
            obs[:, Obs.ERROR_X] + x - ref_dx, obs[:, Obs.ERROR_Y] + y - ref_dy,
            v * c + drift_x + rate_x * horizon - ref_vx, v * s + drift_y + rate_y * horizon - ref_vy, c, s,
            ref_vx, ref_vy, ref_ax, ref_ay, v, omega,
        )  # fmt: skip
        predicted = np.stack(terms, axis=1)
        return np.where((latency > 0)[:, None], predicted, obs), motor_r, motor_l, decay

    def _lag_inverted(self, v: np.ndarray, omega: np.ndarray, motor_r: np.ndarray, motor_l: np.ndarray, decay: np.ndarray,
                      ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """The command whose lagged wheels reach the law's (v, omega) after ``lag_periods`` periods H held: per wheel
        u = (w* - w a^H) / (1 - a^H), from the motor speed w predicted for when the command acts; no lag: the law's."""
        reach = decay**self.lag_periods
        lagging = decay > 0.0
        scale = np.where(lagging, 1.0 / np.where(lagging, 1.0 - reach, 1.0), 1.0)
        goal_r, goal_l = self._wheels(v, omega)
        return self._body((goal_r - motor_r * reach) * scale, (goal_l - motor_l * reach) * scale)

    def __repr__(self) -> str:
        return (f"Predicted({self.law!r}, {self.loop!r}, disturbance={self.disturbance}, identify={self.identify}, trend={self.trend}, "
                f"lag_periods={self.lag_periods})")
