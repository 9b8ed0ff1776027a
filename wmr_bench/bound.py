"""The clairvoyant bound: each episode's whole-horizon optimal control, knowing all of that episode.

For one episode and one effort weight lambda > 0 it solves, over the episode's K control periods,

    min  J_lam = IAE + lam t_f P_avg
               = dt (|e_0| / 2 + sum_{k=1}^{K-1} |e_k| + |e_K| / 2)  +  lam dt sum_{k=1}^K (v'_k^2 + omega_k^2)
    s.t. (x_k, y_k, theta_k) = the env's exact step of eq. 23 from (x_{k-1}, y_{k-1}, theta_{k-1}) with (v_k, omega_k) held
         over period k (:func:`wmr_gym.dynamics.exact_step` itself, on CasADi symbols), the episode's slip k_t, k_s,
         omega_s (eq. 24) and the exact integral of its wind over the period;
         v'_k = (v_k - v_{k-1}) / dt (the dynamic extension, eq. 12, as eq. 42's P_avg counts it; v_0 the start's applied
         speed);  |v_k +- b omega_k| / r <= wheel_speed_limit (eq. 2-3);  |e_k| <= max_position_error (no termination)

with |e_k| = |e_x,k| + |e_y,k| (eq. 42: IAE = IAE_x + IAE_y, the trapezoidal rule of :mod:`wmr_gym.metrics`) made exact
by slack variables s >= +-e, the reference, slip and wind of the episode over all of it (what
:meth:`wmr_gym.vector_env.WMRSlipVectorEnv.privileged_preview` knows, over the whole episode) and its true start. So
J_lam is the benchmark's own figure: IAE (eq. 42) plus lambda times the effort integral, t_f P_avg = dt sum |u_k|^2, with
lambda in the MPCs' units (:mod:`wmr_baselines.mpc`). The env draws no process noise: its measurement noise, when on,
changes the observation only, which this problem does not use.

On the real loop (latency, actuator lag, model mismatch on, e.g. WMRSlipRealistic-v0; assumptions 30 and 31) the problem
acts on the true state with the episode's own stressor draws, known to it (privileged:
:meth:`wmr_gym.vector_env.WMRSlipVectorEnv.privileged_actuators`), as :func:`wmr_gym.stressors.actuate` applies them: the
command acting over period k is the one issued L periods before (the first L periods act the L commands the env starts
with pending; the last L commands never act and are fixed at 0); its nominal wheel speeds u (eq. 2-3 inverted with the
nominal r, b) drive each wheel's first-order lag, exactly discretised: the period's mean speed u + (w - u) m, the motor's
next speed u + (w - u) a (:func:`wmr_gym.stressors.lagged`; the motor speeds w are 2 K more decision variables); the mean
speeds give the true body velocity (eq. 2-3 with the true r, b), which eq. 23 integrates and which the effort counts
(``info["applied_action"]`` holds it, :func:`wmr_gym.metrics.average_power` reads it), v'_1 from the start's applied
speed. The env clips the mean and the motor speed at the wheel limit; the problem has no clip: it keeps both within the
limit (constraints) and the commands in the env's action box (bounds), so on its feasible set its model is the env's
exactly (:func:`actuated_problem`). Without latency, lag and mismatch the problem is the one above, unchanged.

Direct multiple shooting over all K periods: decision variables the commands (v_k, omega_k), the poses
(x_k, y_k, theta_k) and the slacks of every period, 7 K in all; IPOPT (exact sparse Hessian, MUMPS) through CasADi's
``nlpsol`` on SX, one solver per process and setting (:func:`build_solver`), the episode's data and lambda its
parameters.

The problem is not convex. Each solve starts from the best of several trajectories of the same episode (the warm-start
agents' own rollouts, the optimum at the neighbouring lambda), and the point kept is the lowest J_lam of the solution
and of every warm start (each is a command sequence the env ran: an upper bound on the optimum), and then of every other
lambda's kept point: no lambda's point lies below another's supporting line IAE + lam t_f P_avg = J_lam. So per episode and
lambda the bound's J_lam is never above any warm-start agent's (tested). Each kept command sequence is run in the env
itself (:func:`env_metrics`), and the point's IAE and P_avg are the env's: every point of the bound is achieved.

A solve that fails (IPOPT's status) is counted (``failed_solves``) and its point falls back to the best warm start;
an episode with no finite candidate at all raises :class:`BoundError`. On the real loop the warm starts are the agents'
own commands (:class:`CommandRecorder`), whose J the env's own actuation gives, its clip included (:func:`trajectory`):
a trajectory along which the clip acts lies outside the problem's feasible set but still among the candidates kept.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from wmr_gym.disturbances import Disturbance
from wmr_gym.dynamics import apply_wheel_limits, exact_step

WARM_START_AGENTS = ("fsmc", "stsmc", "bsmc", "fsmc-tuned", "stsmc-tuned", "bsmc-tuned")
"""The agents whose rollouts of an episode start its solves (``mpc`` may be added: about 3 ms per period)."""
REALISTIC_WARM_START_AGENTS = ("stsmc-predicted", "bsmc-predicted", "stsmc-predicted-realistic-tuned", "bsmc-predicted-realistic-tuned",
                               "stsmc-realistic-tuned", "bsmc-realistic-tuned", "fsmc-realistic-tuned")  # fmt: skip
"""The warm starts on WMRSlipRealistic-v0: its strongest laws (docs/results/realistic-tuned), the ``-predicted`` ones built
for its loop."""
SOLVES_PER_POINT = 2
"""Solves per episode and lambda, each from a different one of the best candidates (lowest J_lam first)."""
MAX_ITERATIONS = 500
"""IPOPT iterations per solve (reaching them is a failed solve)."""
TOLERANCE = 1e-8
"""IPOPT's tolerance (its scaled NLP error)."""
SINC_SERIES_BELOW = 1e-4
"""|u| below which sin(u) / u is its series 1 - u^2 / 6 + u^4 / 120 (error below 1e-22)."""


class BoundError(ValueError):
    """An episode or setting the bound cannot be computed for; its message is one line."""


@dataclass(frozen=True)
class Setting:
    """What the problem's structure depends on: periods K, dt [s], r, b [m] (nominal), wheel_speed_limit [rad/s],
    max_position_error [m]; ``latency``: None for the loop without latency, lag and mismatch (the problem of the module
    docstring), else the episode's latency L [periods] of the real loop's problem (:func:`actuated_problem`)."""

    periods: int
    dt: float
    r: float
    b: float
    wheel_speed_limit: float
    max_position_error: float
    latency: int | None = None

    @property
    def actuated(self) -> bool:
        """Whether this is the real loop's problem (latency, actuator lag, model mismatch)."""
        return self.latency is not None


@dataclass(frozen=True)
class Actuators:
    """One episode's real loop as the env draws it (:meth:`wmr_gym.vector_env.WMRSlipVectorEnv.privileged_actuators`):
    the env's stressor levels, this robot's draws (a :class:`wmr_gym.stressors.Stressors` of floats), the commands pending
    at the start (newest first, the env's latency argument of them) and the motor speeds (right, left) [rad/s] there."""

    levels: Any
    draws: Any
    pending_v: tuple[float, ...]
    pending_omega: tuple[float, ...]
    motors: tuple[float, float]

    def acting_pending(self) -> np.ndarray:
        """(L, 2) the pending commands in the order they act, periods 1..L (L the robot's latency)."""
        latency = int(self.draws.latency)
        return np.array([[self.pending_v[latency - 1 - k], self.pending_omega[latency - 1 - k]] for k in range(latency)]).reshape(-1, 2)


@dataclass(frozen=True)
class EpisodeData:
    """One episode as the bound sees it: seed; start (x_0, y_0, theta_0, v_0, omega_0) (v_0, omega_0: the applied
    command before the first period); slip (k_t, k_s, omega_s); reference (K + 1, 2) [m] at t_k = k dt; drift (K, 2) [m],
    the wind's exact integral over each period."""

    seed: int
    setting: Setting
    start: np.ndarray
    slip: np.ndarray
    reference: np.ndarray
    drift: np.ndarray
    actuators: Actuators | None = None
    """The real loop's draws (None: no latency, lag or mismatch)."""


class CasadiMath:
    """cos, sin and sinc_of on CasADi symbols: the namespace :func:`wmr_gym.dynamics.exact_step` computes with here."""

    @staticmethod
    def cos(value: Any) -> Any:
        import casadi

        return casadi.cos(value)

    @staticmethod
    def sin(value: Any) -> Any:
        import casadi

        return casadi.sin(value)

    @staticmethod
    def sinc_of(sin_u: Any, u: Any) -> Any:
        """sin(u) / u, its series near 0 (no 0 / 0 in the values or the derivatives)."""
        import casadi

        small = casadi.fabs(u) < SINC_SERIES_BELOW
        return casadi.if_else(small, 1.0 - u * u / 6.0 + u**4 / 120.0, sin_u / casadi.if_else(small, 1.0, u))


def check_lam(lam: Any) -> float:
    """lam as a float; ValueError (one line, naming ``lam``) unless it is a finite number > 0."""
    try:
        value = float(lam)
    except (TypeError, ValueError):
        raise ValueError(f"lam must be a finite number > 0, got {lam!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"lam must be a finite number > 0, got {lam!r}")
    return value


# ------------------------------------------------------------------------------------------------ the episodes' data


def env_for(seeds: Sequence[int], env_kwargs: Mapping[str, Any] | None = None, env_id: str | None = None) -> Any:
    """A vector env of ``env_id`` (default WMRSlip-v0; its registered arguments) in the random scenario (or
    ``env_kwargs`` over them), one robot per seed, reset on ``seeds``; (env, info)."""
    from wmr_gym.vector_env import WMRSlipVectorEnv

    env = WMRSlipVectorEnv(num_envs=len(seeds), **{**registered_kwargs(env_id), "scenario": "random", **(env_kwargs or {})})
    config = env.config
    if config.max_episode_steps is None:
        raise BoundError("the bound needs a finite episode (max_episode_steps)")
    if config.action_scale != "physical":
        raise BoundError("the bound commands physical (v, omega): action_scale must be 'physical'")
    _, info = env.reset(seed=[int(s) for s in seeds])
    return env, info


def registered_kwargs(env_id: str | None) -> dict[str, Any]:
    """The registered arguments of ``env_id`` (None: none, WMRSlip-v0's)."""
    if env_id is None:
        return {}
    import gymnasium

    import wmr_gym  # noqa: F401 (registers the env ids)

    try:
        return dict(gymnasium.spec(env_id).kwargs)
    except gymnasium.error.Error:
        raise BoundError(f"env_id {env_id!r} is not a registered env") from None


def episodes(seeds: Sequence[int], env_kwargs: Mapping[str, Any] | None = None, env_id: str | None = None) -> list[EpisodeData]:
    """The episodes of ``seeds``: their start from the env's reset and the rest from its ``privileged_preview`` over
    every period of the episode (the slip, the wind's integral over each period, the reference at every t_k); on a loop
    with latency, actuator lag or model mismatch, its ``privileged_actuators`` (each episode's draws, pending commands and
    motor speeds)."""
    from wmr_gym.stressors import Stressors

    env, info = env_for(seeds, env_kwargs, env_id)
    config = env.config
    periods, dt = config.max_episode_steps, config.dt
    times = dt * np.arange(periods + 1)
    preview = env.privileged_preview(times)
    loop = env.privileged_actuators() if config.stressors.actuated else None
    env.close()
    out = []
    for i, seed in enumerate(seeds):
        actuators = None
        if loop is not None:
            draws = Stressors(0.0, 0.0, 0.0, int(loop["latency"][i]), *(float(loop[name][i]) for name in ("lag_decay", "lag_mean_weight",
                              "r_scale", "b_scale")), 0)  # fmt: skip
            pending = tuple(tuple(float(v) for v in loop[name][i]) for name in ("pending_v", "pending_omega"))
            actuators = Actuators(config.stressors, draws, *pending, (float(loop["motor_right"][i]), float(loop["motor_left"][i])))
        setting = Setting(periods, dt, config.r, config.b, config.wheel_speed_limit, config.max_position_error,
                          None if actuators is None else actuators.draws.latency)  # fmt: skip
        start = np.array([*info["pose"][i], *info["applied_action"][i]])
        reference = np.concatenate((info["ref"][i][None], info["ref"][i] + preview["reference"][i]))
        drift = preview["wind"][i] * np.diff(times)[:, None]
        slip = np.array([preview["k_t"][i], preview["k_s"][i], preview["omega_s"][i]])
        out.append(EpisodeData(int(seed), setting, start, slip, reference, drift, actuators))
    return out


@dataclass
class ScalarRobot:
    """The actuators' state one robot carries between periods (the fields of ``RobotState`` that
    :func:`wmr_gym.stressors.actuate` reads), on floats."""

    pending_v: tuple[float, ...]
    pending_omega: tuple[float, ...]
    motor_right: float
    motor_left: float


def trajectory(episode: EpisodeData, commands: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(K + 1, 3) the poses, (K + 1, 2) the applied (v, omega) (row 0 the start's, as ``info["applied_action"]``) and
    (K + 1, 2) the motor speeds of ``commands`` (K, 2) on the episode's loop: each period through the env's own actuation
    (:func:`wmr_gym.stressors.actuate`: latency, the nominal wheel map, the lag, the wheel limits, the true r, b) and
    its exact step (numpy floats). Without :attr:`EpisodeData.actuators` the applied commands are ``commands``."""
    from wmr_gym.dynamics import RobotGeometry
    from wmr_gym.stressors import actuate

    loop = episode.actuators
    if loop is None:
        applied = np.concatenate((episode.start[None, 3:5], commands))
        return rollout(episode, commands), applied, np.zeros((len(commands) + 1, 2))
    s = episode.setting
    geometry = RobotGeometry(s.r, s.b, s.wheel_speed_limit)
    robot = ScalarRobot(loop.pending_v, loop.pending_omega, *loop.motors)
    x, y, theta = (float(value) for value in episode.start[:3])
    slip = Disturbance(*(float(value) for value in episode.slip), None, None, None, None)
    poses, applied, motors = np.empty((len(commands) + 1, 3)), np.empty((len(commands) + 1, 2)), np.empty((len(commands) + 1, 2))
    poses[0], applied[0], motors[0] = (x, y, theta), episode.start[3:5], loop.motors
    for k, (v_cmd, omega_cmd) in enumerate(commands):
        a = actuate(geometry, loop.levels, loop.draws, robot, float(v_cmd), float(omega_cmd))
        robot = ScalarRobot(a.pending_v, a.pending_omega, a.motor_right, a.motor_left)
        x, y, theta, _, _ = exact_step(x, y, theta, math.cos(theta), math.sin(theta), a.v, a.omega, slip, s.dt,
                                       float(episode.drift[k, 0]), float(episode.drift[k, 1]))  # fmt: skip
        poses[k + 1], applied[k + 1], motors[k + 1] = (x, y, theta), (a.v, a.omega), (a.motor_right, a.motor_left)
    return poses, applied, motors


def rollout(episode: EpisodeData, commands: np.ndarray) -> np.ndarray:
    """(K + 1, 3) the poses of the applied ``commands`` (K, 2) (v_k, omega_k), by the env's exact step (numpy)."""
    x, y, theta = (float(value) for value in episode.start[:3])
    slip = Disturbance(*(float(value) for value in episode.slip), None, None, None, None)
    poses = np.empty((len(commands) + 1, 3))
    poses[0] = x, y, theta
    for k, (v, omega) in enumerate(commands):
        x, y, theta, _, _ = exact_step(x, y, theta, math.cos(theta), math.sin(theta), float(v), float(omega), slip,
                                       episode.setting.dt, float(episode.drift[k, 0]), float(episode.drift[k, 1]))  # fmt: skip
        poses[k + 1] = x, y, theta
    return poses


@lru_cache(maxsize=4)
def _symbolic_step(dt: float) -> Any:
    """One period of the problem's model as a CasADi Function: (x, y, theta, v, omega, k_t, k_s, omega_s, drift_x, drift_y)
    -> (x, y, theta), by :func:`wmr_gym.dynamics.exact_step` on SX symbols, as :func:`problem` steps."""
    import casadi

    names = ("x", "y", "theta", "v", "omega", "k_t", "k_s", "omega_s", "drift_x", "drift_y")
    x, y, theta, v, omega, k_t, k_s, omega_s, drift_x, drift_y = (casadi.SX.sym(name) for name in names)
    slip = Disturbance(k_t, k_s, omega_s, None, None, None, None)
    nx, ny, ntheta, _, _ = exact_step(x, y, theta, casadi.cos(theta), casadi.sin(theta), v, omega, slip, dt, drift_x, drift_y,
                                      xp=CasadiMath)  # fmt: skip
    return casadi.Function("step", [x, y, theta, v, omega, k_t, k_s, omega_s, drift_x, drift_y], [nx, ny, ntheta])


def actuated_period(setting: Setting, pose: Sequence[Any], motors: Sequence[Any], acting: Sequence[Any], slip: Disturbance,
                    drift: Sequence[Any], loop: Sequence[Any]) -> tuple[Any, ...]:  # fmt: skip
    """One period of the real loop's problem on CasADi symbols (or floats): the acting command (v, omega) (the one issued
    L periods before, or a pending one) to the nominal wheel speeds u (eq. 2-3 inverted,
    :func:`wmr_gym.dynamics.body_to_wheels`), each wheel's mean speed u + (w - u) m and motor speed u + (w - u) a
    (:func:`wmr_gym.stressors.lagged`, with no clip: the problem keeps both within the wheel limit), the true body velocity
    (eq. 2-3 with the true r, b: :func:`wmr_gym.dynamics.wheels_to_body`) and eq. 23's exact step. ``loop``: (a, m,
    r_true, b_true). Returns (x, y, theta, motor_right, motor_left, mean_right, mean_left, v, omega)."""
    from wmr_gym.dynamics import RobotGeometry, body_to_wheels, wheels_to_body
    from wmr_gym.stressors import Wheelbase, lagged

    decay, mean_weight, r_true, b_true = loop
    commanded = body_to_wheels(RobotGeometry(setting.r, setting.b, setting.wheel_speed_limit), *acting)
    means = [lagged(u, w, mean_weight) for u, w in zip(commanded, motors, strict=True)]
    ends = [lagged(u, w, decay) for u, w in zip(commanded, motors, strict=True)]
    v, omega = wheels_to_body(Wheelbase(r_true, b_true), *means)
    x, y, theta = pose
    nx, ny, ntheta, _, _ = exact_step(x, y, theta, CasadiMath.cos(theta), CasadiMath.sin(theta), v, omega, slip, setting.dt, *drift,
                                      xp=CasadiMath)  # fmt: skip
    return nx, ny, ntheta, *ends, *means, v, omega


@lru_cache(maxsize=4)
def _actuated_step(setting: Setting) -> Any:
    """:func:`actuated_period` as a CasADi Function of (x, y, theta, motor_right, motor_left, v_acting, omega_acting, k_t,
    k_s, omega_s, drift_x, drift_y, a, m, r_true, b_true)."""
    import casadi

    names = ("x", "y", "theta", "wr", "wl", "v", "omega", "k_t", "k_s", "omega_s", "drift_x", "drift_y", "a", "m", "r", "b")
    z = [casadi.SX.sym(name) for name in names]
    slip = Disturbance(z[7], z[8], z[9], None, None, None, None)
    out = actuated_period(setting, z[0:3], z[3:5], z[5:7], slip, z[10:12], z[12:16])
    return casadi.Function("actuated_step", z, list(out))


def loop_parameters(episode: EpisodeData) -> np.ndarray:
    """(a, m, r_true, b_true) of an episode's real loop."""
    loop, s = episode.actuators, episode.setting
    return np.array([loop.draws.lag_decay, loop.draws.lag_mean_weight, s.r * loop.draws.r_scale, s.b * loop.draws.b_scale])


def acting_commands(episode: EpisodeData, commands: Any) -> list[tuple[Any, Any]]:
    """The (v, omega) acting over each period 1..K: the pending ones of the start over the first L periods, then
    ``commands`` (K, 2, numbers or symbols) L periods late (the last L never act)."""
    latency = episode.setting.latency or 0
    pending = episode.actuators.acting_pending() if episode.actuators is not None else np.zeros((0, 2))
    periods = episode.setting.periods
    return [(pending[k, 0], pending[k, 1]) if k < latency else (commands[k - latency][0], commands[k - latency][1]) for k in range(periods)]


def symbolic_rollout(episode: EpisodeData, commands: np.ndarray) -> np.ndarray:
    """(K + 1, 3) the poses of ``commands`` (K, 2) by the problem's own symbolic step (:func:`_symbolic_step`, on the real
    loop :func:`_actuated_step`), evaluated."""
    poses = np.empty((len(commands) + 1, 3))
    poses[0] = episode.start[:3]
    if episode.actuators is not None:
        step, loop = _actuated_step(episode.setting), loop_parameters(episode)
        motors = np.array(episode.actuators.motors)
        for k, acting in enumerate(acting_commands(episode, commands)):
            out = [float(value) for value in step(*poses[k], *motors, *acting, *episode.slip, *episode.drift[k], *loop)]
            poses[k + 1], motors = out[:3], np.array(out[3:5])
        return poses
    step = _symbolic_step(episode.setting.dt)
    for k, (v, omega) in enumerate(commands):
        poses[k + 1] = [float(value) for value in step(*poses[k], v, omega, *episode.slip, *episode.drift[k])]
    return poses


def objective(episode: EpisodeData, commands: np.ndarray, lam: float) -> dict[str, float]:
    """``iae``, ``p_avg`` (eq. 42, :mod:`wmr_gym.metrics`) and ``j`` = iae + lam t_f p_avg of ``commands`` (K, 2) played
    from the episode's start (by :func:`rollout`)."""
    from wmr_gym.metrics import average_power, integral_absolute_error

    dt = episode.setting.dt
    if episode.actuators is None:
        error = rollout(episode, commands)[:, :2] - episode.reference
        applied = np.concatenate((episode.start[None, 3:5], commands))
    else:  # the true body velocity the env applies and info["applied_action"] reports, from the start's (row 0)
        poses, applied, _ = trajectory(episode, commands)
        error = poses[:, :2] - episode.reference
    iae = float(integral_absolute_error(error, dt).sum())
    p_avg = average_power(applied, dt)
    return {"iae": iae, "p_avg": p_avg, "j": iae + lam * len(commands) * dt * p_avg}


# ------------------------------------------------------------------------------------------------------ the problem


def _unpack(setting: Setting, w: Any) -> tuple[Any, ...]:
    """(v, omega, x, y, theta, slack_x, slack_y), each K of the decision vector w (7 K); on the real loop also
    (motor_right, motor_left) (9 K)."""
    k = setting.periods
    return tuple(w[i * k : (i + 1) * k] for i in range(9 if setting.actuated else 7))


PARAMETERS = 7
"""A problem's scalar parameters: x_0, y_0, theta_0, v_0, k_t, k_s, omega_s; then lambda, the reference (x_r, y_r) at
t_0..t_K and the wind's drift (x, y) over each period."""


def _episode_parameters(p: Any, k_count: int) -> tuple[Any, ...]:
    """The episode's part of a problem's parameter vector p (:data:`PARAMETERS`, :func:`parameters`): the start (x_0, y_0,
    theta_0, v_0), the slip, lambda, the reference (x_r, y_r) at t_0..t_K, the wind's drift (x, y) over each period, and
    the offset of what follows them."""
    x0, y0, theta0, v0, k_t, k_s, omega_s = (p[i] for i in range(PARAMETERS))
    lam = p[PARAMETERS]
    offset = PARAMETERS + 1
    reference = p[offset : offset + k_count + 1], p[offset + k_count + 1 : offset + 2 * (k_count + 1)]
    offset += 2 * (k_count + 1)
    drift = p[offset : offset + k_count], p[offset + k_count : offset + 2 * k_count]
    return (x0, y0, theta0, v0), Disturbance(k_t, k_s, omega_s, None, None, None, None), lam, reference, drift, offset + 2 * k_count


def _slacks(slack_x: Any, slack_y: Any, e_x: Any, e_y: Any) -> list[Any]:
    """The four constraints >= 0 that make a period's slacks its |e_x| and |e_y| at the optimum."""
    return [slack_x - e_x, slack_x + e_x, slack_y - e_y, slack_y + e_y]


def _iae(dt: float, first_x: Any, first_y: Any, slack_x: Any, slack_y: Any) -> Any:
    """eq. 42's IAE by the trapezoidal rule of :mod:`wmr_gym.metrics`: the fixed first error (first_x, first_y) and the
    K periods' slacks, the last sample halved."""
    import casadi

    weights = np.ones(slack_x.shape[0])
    weights[-1] = 0.5  # the trapezoidal rule's last sample; the first, e_0, is fixed
    first = 0.5 * (casadi.fabs(first_x) + casadi.fabs(first_y))
    return dt * (first + casadi.dot(casadi.DM(weights), slack_x + slack_y))


def problem(setting: Setting) -> dict[str, Any]:
    """The problem of one episode (module docstring) as CasADi SX: decision variables x (7 K), parameters p, objective f,
    constraints g (dynamics 3 K = 0, slacks 4 K >= 0, wheel speeds 2 K in the limits, squared error K <= its bound)."""
    import casadi

    k_count, dt = setting.periods, setting.dt
    w = casadi.SX.sym("w", 7 * k_count)
    p = casadi.SX.sym("p", PARAMETERS + 1 + 2 * (k_count + 1) + 2 * k_count)
    v, omega, x, y, theta, slack_x, slack_y = _unpack(setting, w)
    (x0, y0, theta0, v0), slip, lam, (ref_x, ref_y), (drift_x, drift_y), _ = _episode_parameters(p, k_count)
    dynamics, slacks, wheels, distance = [], [], [], []
    px, py, ptheta, pv = x0, y0, theta0, v0
    effort = 0
    for k in range(k_count):
        nx, ny, ntheta, _, _ = exact_step(px, py, ptheta, casadi.cos(ptheta), casadi.sin(ptheta), v[k], omega[k], slip, dt,
                                          drift_x[k], drift_y[k], xp=CasadiMath)  # fmt: skip
        dynamics += [x[k] - nx, y[k] - ny, theta[k] - ntheta]
        e_x, e_y = x[k] - ref_x[k + 1], y[k] - ref_y[k + 1]
        slacks += _slacks(slack_x[k], slack_y[k], e_x, e_y)
        wheels += [(v[k] + setting.b * omega[k]) / setting.r, (v[k] - setting.b * omega[k]) / setting.r]  # eq. 2-3
        distance.append(e_x * e_x + e_y * e_y)
        rate = (v[k] - pv) / dt  # v' of eq. 12, as eq. 42 counts it
        effort += rate * rate + omega[k] * omega[k]
        px, py, ptheta, pv = x[k], y[k], theta[k], v[k]
    g = casadi.vertcat(*dynamics, *slacks, *wheels, *distance)
    return {"x": w, "p": p, "f": _iae(dt, x0 - ref_x[0], y0 - ref_y[0], slack_x, slack_y) + lam * dt * effort, "g": g}


LOOP_PARAMETERS = 6
"""The real loop's problem's further scalar parameters: a, m, r_true, b_true, the motor speeds (right, left) at the start;
then the L pending commands (v, then omega) in the order they act."""


def actuated_problem(setting: Setting) -> dict[str, Any]:
    """The real loop's problem (module docstring, "On the real loop") as CasADi SX: decision variables x (9 K: the
    commands, poses, slacks and the motor speeds after each period), parameters p (:func:`parameters`), objective f,
    constraints g (dynamics 5 K = 0, slacks 4 K >= 0, the wheels' mean speeds 2 K in the limits, squared error K <= its
    bound); the commands' action box, the motors' limits and the L commands that never act (fixed at 0) are bounds on x
    (:func:`variable_bounds`)."""
    import casadi

    k_count, dt, latency = setting.periods, setting.dt, setting.latency
    w = casadi.SX.sym("w", 9 * k_count)
    p = casadi.SX.sym("p", PARAMETERS + 1 + 2 * (k_count + 1) + 2 * k_count + LOOP_PARAMETERS + 2 * latency)
    v, omega, x, y, theta, slack_x, slack_y, motor_r, motor_l = _unpack(setting, w)
    (x0, y0, theta0, v0), slip, lam, (ref_x, ref_y), (drift_x, drift_y), offset = _episode_parameters(p, k_count)
    loop = [p[offset + i] for i in range(4)]
    pr, pl = p[offset + 4], p[offset + 5]
    offset += LOOP_PARAMETERS
    pending_v, pending_omega = p[offset : offset + latency], p[offset + latency : offset + 2 * latency]
    dynamics, slacks, wheels, distance = [], [], [], []
    px, py, ptheta, pv = x0, y0, theta0, v0
    effort = 0
    for k in range(k_count):
        acting = (pending_v[k], pending_omega[k]) if k < latency else (v[k - latency], omega[k - latency])
        nx, ny, ntheta, nr, nl, mean_r, mean_l, body_v, body_omega = actuated_period(setting, (px, py, ptheta), (pr, pl), acting, slip,
                                                                                     (drift_x[k], drift_y[k]), loop)  # fmt: skip
        dynamics += [x[k] - nx, y[k] - ny, theta[k] - ntheta, motor_r[k] - nr, motor_l[k] - nl]
        e_x, e_y = x[k] - ref_x[k + 1], y[k] - ref_y[k + 1]
        slacks += _slacks(slack_x[k], slack_y[k], e_x, e_y)
        wheels += [mean_r, mean_l]
        distance.append(e_x * e_x + e_y * e_y)
        rate = (body_v - pv) / dt  # v' of eq. 12 of the true body velocity, as the env's applied_action and eq. 42 count it
        effort += rate * rate + body_omega * body_omega
        px, py, ptheta, pv, pr, pl = x[k], y[k], theta[k], body_v, motor_r[k], motor_l[k]
    g = casadi.vertcat(*dynamics, *slacks, *wheels, *distance)
    return {"x": w, "p": p, "f": _iae(dt, x0 - ref_x[0], y0 - ref_y[0], slack_x, slack_y) + lam * dt * effort, "g": g}


def variable_bounds(setting: Setting) -> tuple[np.ndarray, np.ndarray]:
    """(lbx, ubx) of the real loop's problem: the commands in the env's action box, the last L (which never act) fixed at
    0, the motor speeds within the wheel limit; the rest free."""
    from wmr_gym.dynamics import RobotGeometry

    geometry = RobotGeometry(setting.r, setting.b, setting.wheel_speed_limit)
    k, latency, limit = setting.periods, setting.latency, setting.wheel_speed_limit
    lbx, ubx = np.full(9 * k, -np.inf), np.full(9 * k, np.inf)
    for block, largest in ((0, geometry.max_speed), (1, geometry.max_turn_rate)):
        lbx[block * k : (block + 1) * k], ubx[block * k : (block + 1) * k] = -largest, largest
        lbx[(block + 1) * k - latency : (block + 1) * k] = ubx[(block + 1) * k - latency : (block + 1) * k] = 0.0
    lbx[7 * k :], ubx[7 * k :] = -limit, limit
    return lbx, ubx


@lru_cache(maxsize=4)
def build_solver(setting: Setting, max_iterations: int = MAX_ITERATIONS) -> tuple[Any, np.ndarray, np.ndarray]:
    """IPOPT on :func:`problem` (on the real loop :func:`actuated_problem`; built once per process and setting) and its
    constraint bounds (lbg, ubg)."""
    import casadi

    options = {"print_time": False, "error_on_fail": False,
               "ipopt": {"print_level": 0, "sb": "yes", "max_iter": max_iterations, "tol": TOLERANCE,
                         "linear_solver": "mumps", "mu_strategy": "adaptive"}}  # fmt: skip
    solver = casadi.nlpsol("bound", "ipopt", actuated_problem(setting) if setting.actuated else problem(setting), options)
    k = setting.periods
    limit = setting.wheel_speed_limit
    dynamics = 5 * k if setting.actuated else 3 * k
    lbg = np.concatenate((np.zeros(dynamics), np.zeros(4 * k), np.full(2 * k, -limit), np.full(k, -np.inf)))
    ubg = np.concatenate((np.zeros(dynamics), np.full(4 * k, np.inf), np.full(2 * k, limit), np.full(k, setting.max_position_error**2)))
    return solver, lbg, ubg


def parameters(episode: EpisodeData, lam: float) -> np.ndarray:
    """The problem's parameter vector of ``episode`` at ``lam``; on the real loop followed by :data:`LOOP_PARAMETERS` and
    the pending commands."""
    base = np.concatenate((episode.start[:3], episode.start[3:4], episode.slip, [lam], episode.reference[:, 0],
                           episode.reference[:, 1], episode.drift[:, 0], episode.drift[:, 1]))  # fmt: skip
    if episode.actuators is None:
        return base
    pending = episode.actuators.acting_pending()
    return np.concatenate((base, loop_parameters(episode), episode.actuators.motors, pending[:, 0], pending[:, 1]))


def initial_guess(episode: EpisodeData, commands: np.ndarray) -> np.ndarray:
    """The decision vector of ``commands`` (K, 2): them, their poses (:func:`rollout`) and slacks |e|; on the real loop
    (:func:`trajectory`) also the motor speeds, the L commands that never act set to 0."""
    if episode.actuators is not None:
        commands = np.array(commands, dtype=float)
        latency = episode.setting.latency
        if latency:
            commands[-latency:] = 0.0
        poses, _, motors = trajectory(episode, commands)
        poses, motors = poses[1:], motors[1:]
    else:
        poses = rollout(episode, commands)[1:]
    error = np.abs(poses[:, :2] - episode.reference[1:])
    guess = np.concatenate((commands[:, 0], commands[:, 1], poses[:, 0], poses[:, 1], poses[:, 2], error[:, 0], error[:, 1]))
    return guess if episode.actuators is None else np.concatenate((guess, motors[:, 0], motors[:, 1]))


@dataclass
class Solve:
    """One IPOPT solve: its commands (K, 2) (through the wheel limits), whether IPOPT succeeded, its status, iterations
    and wall time [s]."""

    commands: np.ndarray
    success: bool
    status: str
    iterations: int
    seconds: float


def solve(episode: EpisodeData, lam: float, commands: np.ndarray, max_iterations: int = MAX_ITERATIONS) -> Solve:
    """The problem of ``episode`` at ``lam`` solved from ``commands`` (K, 2)."""
    lam = check_lam(lam)
    solver, lbg, ubg = build_solver(episode.setting, max_iterations)
    guess = initial_guess(episode, np.asarray(commands, dtype=float))
    bounds = {} if episode.actuators is None else dict(zip(("lbx", "ubx"), variable_bounds(episode.setting), strict=True))
    began = time.perf_counter()
    try:
        result = solver(x0=guess, p=parameters(episode, lam), lbg=lbg, ubg=ubg, **bounds)
        solution = np.asarray(result["x"]).reshape(-1)
        stats = solver.stats()
        success, status = bool(stats.get("success", False)), str(stats.get("return_status", ""))
        iterations = int(stats.get("iter_count", 0))
    except RuntimeError as error:
        solution, success, status, iterations = guess, False, f"error: {str(error).splitlines()[0]}", 0
    seconds = time.perf_counter() - began
    if not np.isfinite(solution).all():
        solution, success, status = guess, False, status + " (non-finite)"
    v, omega = _unpack(episode.setting, solution)[:2]
    if episode.actuators is None:
        v, omega, _, _ = apply_wheel_limits_array(episode.setting, v, omega)
    else:  # the action box (within the solver's tolerance); the env clips the lag's mean and motor speeds itself
        lbx, ubx = variable_bounds(episode.setting)
        k = len(v)
        v, omega = np.clip(v, lbx[:k], ubx[:k]), np.clip(omega, lbx[k : 2 * k], ubx[k : 2 * k])
    return Solve(np.stack((v, omega), axis=1), success, status, iterations, seconds)


def apply_wheel_limits_array(setting: Setting, v: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, ...]:
    """The env's wheel limits (eq. 2-3) on commands within them but for the solver's tolerance."""
    from wmr_gym.dynamics import RobotGeometry

    return apply_wheel_limits(RobotGeometry(setting.r, setting.b, setting.wheel_speed_limit), np.asarray(v), np.asarray(omega))


# --------------------------------------------------------------------------------------- warm starts and the sweep


@dataclass
class Candidate:
    """A command sequence (K, 2) of an episode and where it came from (an agent's name, or ``bound@lam=...``); its env
    metrics (:func:`wmr_gym.metrics.episode_metrics`) when known."""

    source: str
    commands: np.ndarray
    metrics: dict[str, Any] | None = None


class CommandRecorder:
    """An agent whose commands (each ``predict``'s actions, through the env's action box) are kept: on the real loop the
    applied (v, omega) is not the command. ``for_env`` adapts the agent inside to the loop (a ``-predicted`` law,
    :func:`wmr_bench.episodes.for_loop`) and keeps recording; every other attribute is the agent's."""

    def __init__(self, agent: Any, box: tuple[float, float]) -> None:
        self.agent, self.box, self.actions = agent, box, []

    def for_env(self, env: Any) -> CommandRecorder:
        adapt = getattr(self.agent, "for_env", None)
        if callable(adapt):
            self.agent = adapt(env)
        return self

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True, **extra: Any) -> Any:
        action, state = self.agent.predict(observation, state=state, episode_start=episode_start, deterministic=deterministic, **extra)
        box = np.array(self.box)
        self.actions.append(np.clip(np.asarray(action, dtype=float), -box, box))
        return action, state

    def __getattr__(self, name: str) -> Any:
        return getattr(self.__dict__["agent"], name)


def agent_rollouts(seeds: Sequence[int], agents: Sequence[str] = WARM_START_AGENTS, env_kwargs: Mapping[str, Any] | None = None,
                   env_id: str | None = None) -> dict[int, list[Candidate]]:  # fmt: skip
    """seed -> each agent's rollout of that episode (its commands and its env metrics), by the benchmark's own episode
    runner (:func:`wmr_bench.episodes.run_condition`) on ``env_id`` (default WMRSlip-v0), each agent built for its loop.
    Without latency, lag and mismatch the commands are the applied ones (the wheel limits' image of them), else the
    agent's own (:class:`CommandRecorder`)."""
    from wmr_baselines import make_agent
    from wmr_bench.episodes import Condition, run_condition
    from wmr_gym import ENV_ID
    from wmr_gym.scenarios import WMRConfig

    unknown = sorted(set(env_kwargs or {}) - {"difficulty"})
    if unknown:
        raise BoundError(f"the warm starts run on a registered env at a difficulty: give env_id, not env_kwargs {unknown}")
    config = WMRConfig.from_kwargs(**{**registered_kwargs(env_id), **(env_kwargs or {})})
    actuated = config.stressors.actuated
    built = {name: make_agent(name) for name in agents}
    if actuated:
        box = (config.geometry.max_speed, config.geometry.max_turn_rate)
        built = {name: CommandRecorder(agent, box) for name, agent in built.items()}
    difficulty = {} if not env_kwargs else {"difficulty": env_kwargs.get("difficulty", 1.0)}
    condition = Condition("random", **difficulty, env_id=env_id or ENV_ID)
    ran = run_condition(built, condition, list(seeds), keep_series=len(seeds), robots_per_chunk=len(built) * len(seeds))
    recorded = {name: np.stack(agent.actions, axis=1) for name, agent in built.items()} if actuated else {}  # (n, steps, 2)
    row = {int(seed): i for i, seed in enumerate(seeds)}
    out: dict[int, list[Candidate]] = {int(s): [] for s in seeds}
    for episode in ran:
        applied = episode.series.applied
        if len(applied) - 1 < episode.metrics["steps"] or episode.metrics["diverged"]:
            commands = None  # a diverged rollout is no trajectory of the problem; its J still counts (below)
        elif actuated:
            commands = recorded[episode.agent][row[int(episode.seed)], : config.max_episode_steps].copy()
        else:
            commands = applied[1:].copy()
        out[int(episode.seed)].append(Candidate(episode.agent, commands, episode.metrics))
    return out


def env_metrics(seeds: Sequence[int], commands: Sequence[np.ndarray], env_kwargs: Mapping[str, Any] | None = None,
                env_id: str | None = None) -> list[dict[str, Any]]:  # fmt: skip
    """The env's own metrics (:func:`wmr_gym.metrics.episode_metrics`) of each seed's episode run with its command
    sequence (K, 2): every point of the bound is a command sequence the env ran."""
    from wmr_gym.metrics import EpisodeTrace, episode_metrics

    env, info = env_for(seeds, env_kwargs, env_id)
    horizon, dt = env.config.max_episode_steps, env.config.dt
    plan = np.stack([np.asarray(c, dtype=float) for c in commands])  # (n, K, 2)
    record = {key: [info[key]] for key in ("position_error", "applied_action", "wheel_speeds")}
    terminated = np.zeros(len(seeds), dtype=bool)
    ended_at = np.full(len(seeds), horizon)
    for step in range(horizon):
        _, _, now_terminated, _, info = env.step(plan[:, step])
        for key in record:
            record[key].append(info[key])
        newly = now_terminated & ~terminated
        ended_at[newly] = step + 1
        terminated |= now_terminated
    env.close()
    series = {key: np.stack(values, axis=1) for key, values in record.items()}
    return [episode_metrics(EpisodeTrace(*(series[key][i, : ended_at[i] + 1] for key in record), dt, horizon, bool(terminated[i])))
            for i in range(len(seeds))]  # fmt: skip


def j_of(metrics: Mapping[str, Any], lam: float, setting: Setting) -> float:
    """J_lam = IAE + lam t_f P_avg of an episode's metrics (t_f = K dt)."""
    return float(metrics["iae"]) + lam * setting.periods * setting.dt * float(metrics["p_avg"])


@dataclass
class Point:
    """The bound of one episode at one lambda: the kept command sequence's env metrics, J_lam, where it came from
    (``bound``: a solve; else the warm start kept), the solves' statuses, times and iterations, and every warm-start
    agent's J_lam."""

    seed: int
    lam: float
    j: float
    metrics: dict[str, Any]
    source: str
    solves: list[dict[str, Any]] = field(default_factory=list)
    agents_j: dict[str, float] = field(default_factory=dict)

    @property
    def failed_solves(self) -> int:
        return sum(not s["success"] for s in self.solves)


def episode_sweep(episode: EpisodeData, lams: Sequence[float], starts: Sequence[Candidate], solves_per_point: int = SOLVES_PER_POINT,
                  max_iterations: int = MAX_ITERATIONS) -> tuple[list[Point], list[np.ndarray]]:  # fmt: skip
    """The bound of ``episode`` at every lambda of ``lams`` (solved from the largest down, each lambda's optimum a warm
    start of the next), from the warm starts ``starts``; the points (in the order of ``lams``) and their commands."""
    lams = [check_lam(lam) for lam in lams]
    setting = episode.setting
    pool: list[Candidate] = [c for c in starts if c.commands is not None and np.isfinite(c.commands).all()]
    points: dict[float, Point] = {}
    kept: dict[float, np.ndarray] = {}
    for lam in sorted(set(lams), reverse=True):
        scored = sorted(((objective(episode, c.commands, lam)["j"], i, c) for i, c in enumerate(pool)), key=lambda item: item[:2])
        solved = []
        for _, _, candidate in scored[:solves_per_point]:
            result = solve(episode, lam, candidate.commands, max_iterations)
            value = objective(episode, result.commands, lam)["j"]
            solved.append((value, result, candidate.source))
        options = [(value, f"bound (from {source})", result.commands, result) for value, result, source in solved if np.isfinite(value)]
        options += [(value, candidate.source, candidate.commands, None) for value, _, candidate in scored if np.isfinite(value)]
        if not options:
            raise BoundError(f"episode {episode.seed}: no finite trajectory at lam={lam:g} (every solve failed, no warm start)")
        value, source, commands, _ = min(options, key=lambda item: item[0])
        agents_j = {c.source: j_of(c.metrics, lam, setting) for c in starts if c.metrics is not None}
        points[lam] = Point(episode.seed, lam, value, {}, source,
                            [{"from": s, "success": r.success, "status": r.status, "iterations": r.iterations, "seconds": r.seconds}
                             for _, r, s in solved], agents_j)  # fmt: skip
        kept[lam] = commands
        pool.append(Candidate(f"bound@lam={lam:g}", commands))
    for lam in points:  # each lambda's point the best of every lambda's: no point below another lambda's supporting line
        value, other = min((objective(episode, kept[mu], lam)["j"], mu) for mu in kept)
        if value < points[lam].j:
            points[lam].j, points[lam].source = value, points[other].source
            kept[lam] = kept[other]
    return [points[lam] for lam in lams], [kept[lam] for lam in lams]


def bound_group(seeds: Sequence[int], lams: Sequence[float], agents: Sequence[str] = WARM_START_AGENTS,
                solves_per_point: int = SOLVES_PER_POINT, env_kwargs: Mapping[str, Any] | None = None,
                max_iterations: int = MAX_ITERATIONS, env_id: str | None = None) -> list[Point]:  # fmt: skip
    """The bound of each seed's episode of ``env_id`` (default WMRSlip-v0) at every lambda (a task of ``wmr front``'s
    pool): the warm-start agents' rollouts, the sweep per episode, then every kept command sequence run in the env, whose
    metrics (and J) the points take. A kept warm start keeps its own env metrics. Points: seed-major, lambdas in the given
    order."""
    data = episodes(seeds, env_kwargs, env_id)
    rollouts = agent_rollouts(seeds, agents, env_kwargs, env_id)
    points, plans = [], []
    for episode in data:
        found, commands = episode_sweep(episode, lams, rollouts[episode.seed], solves_per_point, max_iterations)
        points += found
        plans += commands
    measured = env_metrics([p.seed for p in points], plans, env_kwargs, env_id)
    by_source = {(int(s), c.source): c for s, cs in rollouts.items() for c in cs}
    setting = data[0].setting
    for point, metrics in zip(points, measured, strict=True):
        own = by_source.get((point.seed, point.source))
        point.metrics = dict(own.metrics if own is not None and own.metrics is not None else metrics)
        point.j = j_of(point.metrics, point.lam, setting)
    return points


__all__ = ["Actuators", "BoundError", "EpisodeData", "Point", "bound_group", "check_lam", "episode_sweep", "episodes", "objective",
           "rollout", "solve", "trajectory"]
