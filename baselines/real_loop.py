"""The MPC on a real loop: delay compensation, the actuator lag in the prediction model, a state and disturbance
estimator (beyond the paper).

``mpc-real-loop`` is the realistic MPC (:mod:`wmr_baselines.mpc`, the observation only) with what a controller on
hardware adds for the loop it runs in, each part a switch so that its effect can be measured:

1. **Delay compensation** (``delay=True``): the MPC is fed the observation predicted over the loop's latency with the
   commands in flight, :class:`wmr_baselines.prediction.Predicted` (``mpc-predicted``'s, the same object: its online
   identification of the episode's latency and lag, its disturbance trend). Where the lag model (2) is on, the
   predictor's lag inversion (its step 6) is off: the MPC plans through the lag itself; where it is off, the
   inversion is on, as in ``mpc-predicted``.
2. **The actuator lag in the MPC's model** (``lag=True``). The env's lag (:mod:`wmr_gym.stressors`): each wheel's
   speed w follows its commanded speed u (eq. 2-3 inverted) by w' = (u - w) / tau. Eq. 2-3 are linear and both
   wheels have the same tau, so the body speeds the wheels give, v_m = r (w_R + w_L) / 2 and
   omega_m = r (w_R - w_L) / (2 b), follow the commanded (v, omega) by the same law, v_m' = (v - v_m) / tau,
   omega_m' = (omega - omega_m) / tau (the wheel limit clips the wheels, not modelled here; the commands are kept
   inside it, eq. 2-3, so the motors stay inside it too). The problem (:func:`lagged_problem`) has the motor speeds
   as states and the commands, held over each interval, as decision variables; over an interval of length h with
   command u held, exactly

       v_m(t) = u_v + (v_m0 - u_v) exp(-t / tau),   omega_m(t) = u_omega + (omega_m0 - u_omega) exp(-t / tau),

   and the pose follows eq. 23 with (v_m(t), omega_m(t)), by :func:`wmr_baselines.mpc.interval_pose` (RK4) per interval as the
   plain MPC's. The effort is eq. 42's integrand on the applied speeds, as the benchmark measures it:
   per interval ((v_m,end - v_m,start) / h)^2 + (the interval's mean omega_m)^2, the mean
   u + (omega_m0 - u)(tau / h)(1 - exp(-h / tau)). The motor state now is recovered from the odometry as the predictor
   recovers it (:mod:`wmr_baselines.prediction`, step 2): the applied (v, omega) observed is the motors' mean over the
   last period, under the command this agent sent before (in the predicted frame too: there the last predicted
   period is the one of that command), so v_m = u + (mean - u) a / ((tau / dt)(1 - a)), a = exp(-dt / tau). The
   model's tau is the loop's nominal one times ``lag_share`` (the random scenario draws each episode's in
   [0, nominal]). With a nominal lag of 0 there is nothing to model and the plain MPC's problem is solved.
3. **A state and disturbance estimator** (``estimator=True``): the extended Kalman filter of
   :mod:`wmr_baselines.estimation` on eq. 23, run first, on the observation as measured; the observation is replaced
   by the estimate (position error, heading, and the ground velocity v (cos, sin) theta + d, so the predictor's and
   the MPC's disturbance is the estimated d) and the MPC's angular slip is the filter's omega_s instead of two
   consecutive headings differenced. Its measurement covariance is the loop's nominal noise levels.

The agent knows the loop's nominal parameters only (:meth:`RealLoopMPC.for_env`, ``make_agent("mpc-real-loop",
env=env)``): the latency, lag, r, b, wheel limit of :func:`wmr_baselines.prediction.loop_of`, and the noise levels of
:func:`noise_of`; never an episode's draws.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wmr_baselines.base import Agent, check_gain
from wmr_baselines.estimation import DisturbanceEKF, Noise, filtered_observation
from wmr_baselines.mpc import GEOMETRY, MPC, PARAMETERS, SCALARS, interval_pose, problem, smoothed_abs
from wmr_baselines.prediction import Loop, Predicted, lag_constants, loop_of
from wmr_gym.disturbances import Disturbance
from wmr_gym.observation import Obs

LAGGED_SCALARS = (*SCALARS, "omega_0", "tau")
"""The lagged problem's scalar parameters: the plain MPC's (its v_0 the motors' forward speed now), then the motors'
turn rate now and the lag's time constant [s]."""
LAGGED_PARAMETERS = len(LAGGED_SCALARS)
SHARE_LIMITS = (0.0, 4.0)
"""Range of ``lag_share``, the model's tau over the loop's nominal one."""


def lagged_problem(intervals: int) -> dict[str, Any]:
    """One robot's problem with the actuator lag (module docstring, part 2) as CasADi SX: decision variables x (2N), the
    commanded v and omega of each interval; parameters p (:data:`LAGGED_SCALARS`, then the wind of each interval and the
    reference at each node, as :func:`wmr_baselines.mpc.problem`); objective f; the commands' wheel speeds g [rad/s]."""
    import casadi

    n = intervals
    z = casadi.SX.sym("z", 2 * n)
    p = casadi.SX.sym("p", LAGGED_PARAMETERS + 4 * n)
    speeds, turns = z[:n], z[n:]
    x, y, theta, motor_v, omega_s, k_t, k_s, lam, horizon, terminal_weight, smoothing, motor_omega, tau = (
        p[i] for i in range(LAGGED_PARAMETERS))  # fmt: skip
    h = horizon / n
    wind = casadi.reshape(p[LAGGED_PARAMETERS : LAGGED_PARAMETERS + 2 * n], 2, n)
    ref = casadi.reshape(p[LAGGED_PARAMETERS + 2 * n :], 2, n)
    slip = Disturbance(k_t, k_s, omega_s, None, None, None, None)
    decay = casadi.exp(-h / tau)
    tracking, effort, wheels = 0, 0, []
    for i in range(n):
        u_v, u_omega = speeds[i], turns[i]

        # the motors over the interval, exactly (module docstring): u + (m - u) exp(-t / tau)
        x, y, theta = interval_pose((x, y, theta), lambda t, u=u_v, m=motor_v: u + (m - u) * casadi.exp(-t / tau),
                                    lambda t, u=u_omega, m=motor_omega: u + (m - u) * casadi.exp(-t / tau), slip, wind[0, i],
                                    wind[1, i], h)  # fmt: skip
        weight = terminal_weight if i == n - 1 else 1.0
        tracking += weight * h * (smoothed_abs(x - ref[0, i], smoothing) + smoothed_abs(y - ref[1, i], smoothing))
        end_v, end_omega = u_v + (motor_v - u_v) * decay, u_omega + (motor_omega - u_omega) * decay
        mean_omega = u_omega + (motor_omega - u_omega) * (tau / h) * (1.0 - decay)
        rate = (end_v - motor_v) / h
        effort += h * (rate * rate + mean_omega * mean_omega)  # eq. 42's P integrand on the applied speeds
        wheels += [(u_v + GEOMETRY.b * u_omega) / GEOMETRY.r, (u_v - GEOMETRY.b * u_omega) / GEOMETRY.r]  # eq. 2-3
        motor_v, motor_omega = end_v, end_omega
    scale = 1.0 / (horizon * smoothing)
    return {"x": z, "p": p, "f": scale * (tracking + lam * effort), "g": casadi.vertcat(*wheels)}


class RealLoopLaw(MPC):
    """The MPC that :class:`RealLoopMPC` drives: :class:`~wmr_baselines.mpc.MPC` with the lag model when ``tau`` [s] > 0
    (:func:`lagged_problem`), and its angular slip taken from :attr:`angular_slip` (n,) when that is set (the estimator's
    omega_s, instead of two consecutive headings differenced). The other arguments are the MPC's."""

    name = "mpc-real-loop-law"

    def __init__(self, tau: float = 0.0, **gains: Any) -> None:
        super().__init__(**gains)
        self.tau = check_gain("tau", tau, positive=False)
        self.lagged = self.tau > 0.0
        self.builder = lagged_problem if self.lagged else problem
        self._base_dim = self.state_dim
        if self.lagged:
            self.state_dim += 2  # the command sent last (v, omega): the lag's input over the last period
        self.angular_slip: np.ndarray | None = None

    def command(self, plans: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not self.lagged:
            return super().command(plans, v0)
        return plans[:, 0].copy(), plans[:, self.intervals].copy()  # the first interval's command, held

    def carried(self, v: np.ndarray, omega: np.ndarray) -> np.ndarray:
        return np.stack((v, omega), axis=1) if self.lagged else super().carried(v, omega)

    def shifted(self, plans: np.ndarray) -> np.ndarray:
        if not self.lagged:
            return super().shifted(plans)
        count, h = self.intervals, self.interval
        middles = np.minimum(((np.arange(count) + 0.5) * h + self.dt) // h, count - 1).astype(int)  # both held per interval
        return np.concatenate((plans[:, :count][:, middles], plans[:, count:][:, middles]), axis=1)

    def motors(self, obs: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v_m, omega_m) now, recovered from the odometry and the command sent last (module docstring, part 2); at an
        episode's start the odometry itself (the env starts in steady state)."""
        applied_v, applied_omega = obs[:, Obs.APPLIED_SPEED], obs[:, Obs.APPLIED_TURN_RATE]
        started = state[:, 2] > 0.5
        sent_v = np.where(started, state[:, self._base_dim], applied_v)
        sent_omega = np.where(started, state[:, self._base_dim + 1], applied_omega)
        _, _, recovery = lag_constants(np.array([self.tau]), self.dt)
        return sent_v + (applied_v - sent_v) * recovery[0], sent_omega + (applied_omega - sent_omega) * recovery[0]

    def problem_parameters(self, obs: np.ndarray, state: np.ndarray, preview: dict[str, np.ndarray] | None) -> np.ndarray:
        parameters = super().problem_parameters(obs, state, preview)
        if self.angular_slip is not None:
            parameters[:, SCALARS.index("omega_s")] = self.angular_slip
        if not self.lagged:
            return parameters
        motor_v, motor_omega = self.motors(obs, state)
        parameters[:, SCALARS.index("v_0")] = motor_v
        n = obs.shape[0]
        return np.concatenate((parameters[:, :PARAMETERS], motor_omega[:, None], np.full((n, 1), self.tau), parameters[:, PARAMETERS:]),
                              axis=1)  # fmt: skip


def noise_of(env: Any) -> Noise:
    """The nominal measurement :class:`~wmr_baselines.estimation.Noise` of a WMRSlip env (single or vector, wrapped or not):
    its arguments, not its draws."""
    config = getattr(getattr(env, "unwrapped", env), "config", None)
    if config is None or not hasattr(config, "stressors"):
        raise ValueError(f"env must be a WMRSlip environment (one with a config of stressors), got {type(env).__name__}")
    levels = config.stressors
    return Noise(float(levels.position_noise), float(levels.heading_noise), float(levels.velocity_noise))


class RealLoopMPC(Agent):
    """``mpc-real-loop`` (module docstring): the realistic MPC with delay compensation (``delay``), the actuator lag in its
    model (``lag``; the model's tau = ``lag_share`` x the nominal), and the EKF (``estimator``), for the nominal ``loop``
    and measurement ``noise``; ``gains``: the MPC's (:class:`~wmr_baselines.mpc.MPC`: lam, horizon, ...)."""

    privileged = False

    def __init__(self, loop: Loop | None = None, noise: Noise | None = None, delay: bool = True, lag: bool = True, estimator: bool = True,
                 lag_share: float = 1.0, drift_walk: float | None = None, angular_slip_walk: float | None = None,
                 **gains: Any) -> None:  # fmt: skip
        for name, value in (("delay", delay), ("lag", lag), ("estimator", estimator)):
            if not isinstance(value, bool):
                raise ValueError(f"{name} must be True or False, got {value!r}")
        loop = Loop(dt=gains.get("dt", 0.01)) if loop is None else loop
        if not isinstance(loop, Loop):
            raise ValueError(f"loop must be a wmr_baselines.prediction.Loop, got {type(loop).__name__}")
        if "dt" in gains and gains["dt"] != loop.dt:
            raise ValueError(f"dt {gains['dt']!r} differs from the loop's control period {loop.dt} s; give one of them")
        noise = Noise() if noise is None else noise
        low, high = SHARE_LIMITS
        share = check_gain("lag_share", lag_share, positive=False)
        if not low <= share <= high:
            raise ValueError(f"lag_share must be in [{low}, {high}], got {lag_share!r}")
        super().__init__(loop.dt)
        self.loop, self.noise, self.delay, self.lag, self.estimator, self.lag_share = loop, noise, delay, lag, estimator, share
        self.gains = {key: value for key, value in gains.items() if key != "dt"}
        self.name = "mpc-real-loop"
        self.law = RealLoopLaw(tau=share * loop.actuator_lag if lag else 0.0, dt=loop.dt, **self.gains)
        lag_periods = 0.0 if self.law.lagged else 1.0  # the model plans through the lag; else the predictor inverts it
        self.inner: Agent = Predicted(self.law, loop, lag_periods=lag_periods) if delay else self.law
        walks = {key: value for key, value in (("drift_walk", drift_walk), ("angular_slip_walk", angular_slip_walk)) if value is not None}
        self.filter = DisturbanceEKF(loop.dt, noise, **walks) if estimator else None
        self._walks = walks
        self._filter_dim = self.filter.state_dim if estimator else 0
        self.state_dim = self._filter_dim + self.inner.state_dim

    def for_env(self, env: Any) -> RealLoopMPC:
        """This agent for ``env``'s nominal loop and noise (:func:`loop_of`, :func:`noise_of`): what ``wmr bench`` calls."""
        return RealLoopMPC(loop_of(env), noise_of(env), self.delay, self.lag, self.estimator, self.lag_share, **self._walks, **self.gains)

    def initial_state(self, n: int) -> np.ndarray | None:
        state = np.zeros((n, self.state_dim))
        state[:, self._filter_dim :] = self.inner.initial_state(n)
        return state

    @property
    def solver_mode(self) -> str:
        """How IPOPT evaluates the MPC's problem (:attr:`wmr_baselines.mpc.MPC.solver_mode`)."""
        return self.law.solver_mode

    @property
    def last_fallbacks(self) -> np.ndarray:
        """The MPC's fallbacks of the last call per robot (:attr:`wmr_baselines.mpc.MPC.last_fallbacks`)."""
        return self.law.last_fallbacks

    @property
    def last_solve_times(self) -> np.ndarray:
        """The MPC's solve times [s] of the last call per robot."""
        return self.law.last_solve_times

    def act(self, obs: np.ndarray, state: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        split = self._filter_dim
        if self.filter is not None:
            estimate, _, state[:, :split] = self.filter.step(obs, state[:, :split])
            obs = filtered_observation(obs, estimate)
            self.law.angular_slip = estimate[:, 5]
        try:
            v, omega, inner = self.inner.act(obs, state[:, split:])
        finally:
            self.law.angular_slip = None
        state[:, split:] = inner
        return v, omega, state

    def __repr__(self) -> str:
        return (f"RealLoopMPC({self.loop!r}, {self.noise!r}, delay={self.delay}, lag={self.lag}, estimator={self.estimator}, "
                f"lag_share={self.lag_share}, gains={self.gains!r})")


__all__ = ["LAGGED_SCALARS", "RealLoopLaw", "RealLoopMPC", "lagged_problem", "noise_of"]
