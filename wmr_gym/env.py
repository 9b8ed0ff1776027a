"""WMRSlip-v0: trajectory tracking by a differential-drive robot under wheel slip and wind."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from wmr_gym.actions import normalized_action_space, physical_action_space, to_physical
from wmr_gym.bounds import observation_bounds
from wmr_gym.numerics import single_robot
from wmr_gym.rendering import Scene, default_render_every, rendered
from wmr_gym.scenarios import MAX_EPISODE_STEPS_LIMIT, WMRConfig, check_reset_options, draw_episodes
from wmr_gym.simulation import ANCHOR_PERIOD, Feedback, advance, as_float32, disturbance_now, feedback, initial_state, sinusoids_at
from wmr_gym.validation import check_choice, check_integer, check_real_array


def action_space_for(config: WMRConfig) -> spaces.Box:
    """The env's action box: physical, or [-1, 1]^2 with ``action_scale="normalized"`` (:mod:`wmr_gym.actions`)."""
    return normalized_action_space() if config.action_scale == "normalized" else physical_action_space(config.geometry)


def action_scale_of(config: WMRConfig) -> np.ndarray | None:
    """(max_speed, max_turn_rate) that a normalized action is multiplied by, or None for physical actions."""
    return physical_action_space(config.geometry).high.astype(np.float64) if config.action_scale == "normalized" else None


def observation_space_for(config: WMRConfig) -> spaces.Box:
    low, high = observation_bounds(config)
    return spaces.Box(low, high, dtype=np.float32)


RENDER_MODES = ["human", "rgb_array"]


def scene_for(config: WMRConfig, render_mode: Any, render_every: Any) -> Scene | None:
    """The scene an env draws for ``render_mode`` (None: no rendering; else one of :data:`RENDER_MODES`), with
    the checked ``render_every`` (None: :func:`wmr_gym.rendering.default_render_every`)."""
    if render_mode is None:
        return None
    check_choice("render_mode", render_mode, RENDER_MODES)
    every = default_render_every(config.dt) if render_every is None else check_integer("render_every", render_every, 1,
                                                                                        MAX_EPISODE_STEPS_LIMIT)  # fmt: skip
    return Scene(render_mode, config, every)


class WMRSlipEnv(gym.Env):
    r"""
    ## Description

    A differential-drive wheeled mobile robot follows a reference trajectory while its wheels slip
    and wind pushes it, the uncertain kinematics of "Robust tracking control of wheeled mobile robot
    subject to uncertainties" (eq. 23):

        x'     = cos(th) v + v_t cos(th) + v_s sin(th) + p_x(t)
        y'     = sin(th) v + v_t sin(th) - v_s cos(th) + p_y(t)
        theta' = omega + omega_s

    with slip v_t = k_t v, v_s = k_s v (eq. 24) and wind p(t) a sum of sinusoids. The command is
    held over each period dt and integrated exactly (closed form, see ``wmr_gym.dynamics``).

    ## Action Space

    ``Box(2,)`` float32, body velocities as in ROS ``cmd_vel``. Out-of-box values are clipped, then
    each wheel speed (eq. 2-3 inverted) is clipped at ``wheel_speed_limit``; the applied values are
    observed and reported in ``info``.

    | Num | Action              | Min     | Max    | Unit  |
    |-----|---------------------|---------|--------|-------|
    | 0   | forward speed v     | -6.0    | 6.0    | m/s   |
    | 1   | turn rate omega     | -40.0   | 40.0   | rad/s |

    (bounds are r * wheel_speed_limit and r * wheel_speed_limit / b: the defaults shown.) With
    ``action_scale="normalized"`` the box is [-1, 1]^2 and a maps linearly onto the one above,
    (v, omega) = clip(a, -1, 1) * (max_speed, max_turn_rate) (:mod:`wmr_gym.actions`); the applied
    values in ``info`` and the observation stay physical.

    ## Observation Space

    ``Box(16,)`` float32, laid out by ``wmr_gym.observation.Obs`` (import it, never hard-code).
    No absolute position and no disturbance value: the task is translation invariant, and the
    disturbance is what the controller must reject.

    | Num | Observation                                  | Min    | Max   | Unit  |
    |-----|----------------------------------------------|--------|-------|-------|
    | 0-1 | position error e = p - p_r (world)           | -11.9  | 11.9  | m     |
    | 2-3 | velocity error e' = p' - p_r', p' measured   | -136.3 | 136.3 | m/s   |
    | 4-5 | cos(theta), sin(theta)                       | -1     | 1     |       |
    | 6-7 | reference velocity p_r'                      | -2.1   | 2.1   | m/s   |
    | 8-9 | reference acceleration p_r''                 | -4.5   | 4.5   | m/s^2 |
    | 10  | applied v over the last step                 | -6     | 6     | m/s   |
    | 11  | applied omega over the last step             | -40    | 40    | rad/s |
    | 12-13 | robot-frame error (x_e, y_e) = R(th)^T (p_r - p) | -16.9 | 16.9 | m |
    | 14-15 | sin, cos of th_e = atan2(y_r', x_r') - theta  | -1     | 1     |       |

    The bounds (defaults shown) are suprema over every episode the arguments and reset options
    allow (:mod:`wmr_gym.bounds`); the world-frame error is clipped at its bound, which no
    observation within an episode reaches.

    The measured velocity p' is the robot's true x', y' of eq. 23 at the observation's time. With
    the stressors below on, position, heading and p' carry measurement noise and the applied
    (v, omega) is the odometry of the wheel speeds with the nominal r, b; ``info`` keeps the truth.

    ## Rewards

    r = [1 - tanh((|e_1| + |e_2|) / error_scale)] + effort_weight f(P),   P = v'^2 + omega^2,
    with v' = (v_k - v_{k-1}) / dt of the applied speed: falling with the integrands of IAE and P_avg
    (eq. 42), bounded in [0, 1 + effort_weight]. Never negative, so diverging early (termination)
    only forfeits reward. The effort term's shape (``effort_shape``, s = ``effort_scale``):

    | effort_shape     | f(P)                                | slope df/dP          | felt over        |
    |------------------|-------------------------------------|----------------------|------------------|
    | "tanh" (default) | 1 - tanh(P / s)                     | -sech^2(P/s) / s     | P below ~2 s     |
    | "linear"         | max(0, 1 - P / s)                   | -1 / s               | P below s        |
    | "log"            | max(0, 1 - ln(1 + P) / ln(1 + s))   | -1 / ((1+P) ln(1+s)) | P below s        |

    Agents live at P = 10 to 300 (FSMC about 16, the shipped PPO about 320), where the default
    (s = 10) is flat; "linear" with s above the agents' range gives every unit of effort the same
    price, "log" every doubling. Defaults error_scale = 0.5 m, effort_weight = 0.05,
    effort_scale = 10, effort_shape = "tanh" (``reward={...}`` to change).

    The objective reward, ``reward={"objective_lambda": lambda}`` (lambda > 0), prices what the benchmark
    ranks: r_k = -(|e_1| + |e_2| + lambda P) / 0.1 m, so the return is -J_lambda / (0.1 m dt) with
    J_lambda = IAE + lambda t_f P_avg (eq. 42), the MPC's and the bound's objective; a diverged episode's
    last reward also charges the rest of the horizon (``objective_horizon``, 1000) at its final error,
    as the IAE holds it (``wmr_gym.reward.RewardWeights``). The default reward is unchanged by it.

    ## Starting State

    ``"paper"`` and ``"nominal"``: on the reference at (1, 0, pi/2), last applied (v, omega) = (1, 1).
    ``"random"``: the reference at t = 0 offset by up to ``initial_position_offset`` m (uniform in a
    disk) and ``initial_heading_offset`` rad; last applied (v, omega) the reference's own (eq. 10-11),
    or (0, 0) with probability ``standing_start_probability`` (a standing start).

    ## Episode End

    Termination when |p - p_r| > ``max_position_error`` (10 m: diverged; loose enough that every
    classical baseline finishes the paper scenario). Truncation after ``max_episode_steps`` steps
    (1000, 10 s at dt = 0.01 s; in a ``gymnasium.make``'d env its TimeLimit, 1000 unless
    ``max_episode_steps=N`` is given).

    ## Arguments

    ``gymnasium.make("WMRSlip-v0", **kwargs)`` with any field of ``wmr_gym.WMRConfig``; numbers
    may be Python or numpy numbers, never bools; a value of the wrong type raises a TypeError (also
    a ValueError), one outside its limits a ValueError, both naming the argument, at construction.

    | argument                   | default                                  | accepted                         |
    |----------------------------|------------------------------------------|----------------------------------|
    | scenario                   | "random"                                 | "random", "paper", "nominal"     |
    | difficulty                 | 1.0                                      | [0, 10]                          |
    | trajectories               | ("circle", "figure8", "random_smooth")   | a non-empty tuple of those       |
    | dt                         | 0.01 s                                   | [1e-4, 1] s                      |
    | max_episode_steps          | 1000                                     | integer in [1, 10^7]             |
    | r                          | 0.1 m                                    | [0.005, 2] m                     |
    | b                          | 0.15 m                                   | [0.005, 5] m                     |
    | wheel_speed_limit          | 60.0 rad/s                               | (0, 1000] rad/s                  |
    | max_position_error         | 10.0 m                                   | (0, 1e4] m                       |
    | initial_position_offset    | 0.2 m                                    | [0, 100] m                       |
    | initial_heading_offset     | pi/6 rad                                 | [0, pi] rad                      |
    | standing_start_probability | 0.25                                     | [0, 1]                           |
    | disturbance_ranges         | ``DisturbanceRanges()``                  | a dict of its fields (below)     |
    | reference_ranges           | ``ReferenceRanges()``                    | a dict of its fields (below)     |
    | reward                     | ``RewardWeights()``                      | a dict of its fields             |
    | action_scale               | "physical"                               | "physical", "normalized"         |
    | render_mode                | None                                     | "rgb_array", "human"             |
    | render_every               | round(1 / (25 dt)), at least 1 (4)       | integer in [1, 10^7]             |

    disturbance_ranges: max_slip_ratio [0, 1], max_angular_slip [0, 10] rad/s, max_wind_speed
    [0, 50] m/s, wind_frequency a range within [0.001, 100] rad/s. reference_ranges: speed within
    (0, 100] m/s, circle_radius and figure8_size within [0.01, 1000] m, figure8_rate and
    wiggle_frequency within [0.001, 100] rad/s, wiggle_share in [0, 1/sqrt(2)).

    The limits keep every quantity of an episode (speeds, accelerations, positions over 10^7 steps)
    finite and inside float32: beyond them lie no robot and only overflow. max_episode_steps=None:
    the env never truncates; ``gymnasium.make`` builds it so (:func:`make_env`) and its
    ``TimeLimit`` truncates after ``max_episode_steps=N`` steps (default 1000), as the vector env
    built by ``gymnasium.make_vec(..., max_episode_steps=N)`` does itself.

    ``reset(seed=..., options=...)``: seed None or a non-negative integer; options None or a dict
    overriding per episode: scenario, difficulty [0, 10], trajectory (a name of the trajectories),
    k_t and k_s [-10, 10], omega_s [-100, 100] rad/s, initial_pose (x, y, theta) with |x|, |y| <= 1e6 m
    and |theta| <= 2 pi, initial_action (v, omega) inside the action box. A rejected reset changes
    nothing: the generator and the current episode stay as they were.

    Stressors beyond the paper (``wmr_gym.stressors``), each off (0) by default; with all off the
    env is bit for bit what it was before they existed. ``"random"`` draws each one per episode
    uniformly in [0, value] (latency: an integer in {0, ..., k}; mismatch: each of r, b off by a
    fraction in [-m, m]); ``"paper"`` and ``"nominal"`` apply the value itself (r (1 + m), b (1 - m)).

    | Argument         | What                                                              | Unit    |
    |------------------|-------------------------------------------------------------------|---------|
    | position_noise   | std of the Gaussian noise on the observed x and y                 | m       |
    | heading_noise    | std of the noise on the observed heading (its cos and sin)        | rad     |
    | velocity_noise   | std of the noise on the measured ground velocity x', y'           | m/s     |
    | latency          | a command acts this many control periods late (pending in state)  | periods |
    | actuator_lag     | first-order lag time constant tau of each wheel, before the limit | s       |
    | model_mismatch   | true r, b differ from the nominal (controllers') r, b by a fraction | -     |

    ``WMRSlipRealistic-v0`` is this env with all of them on (``wmr_gym.REALISTIC_STRESSORS``).

    ## Rendering

    ``rgb_array``: a (384, 512, 3) uint8 frame of the reference, the robot's last 1000 positions,
    the robot, the reference point now (drawn over the robot), the wind and slip velocities, the
    time, the episode's slip and a caption (``set_render_caption``), on metre axes
    (:mod:`wmr_gym.rendering`); ``human``: the same in a matplotlib window. ``metadata["render_fps"]``
    is 1 / dt, one frame per control period, so ``RecordVideo`` files play in real time; a new
    picture is drawn every ``render_every`` periods and the last one returned in between.

    ## Version History

    * v0: initial version; the stressor arguments were added later, off by default, leaving
      the default episodes unchanged; then ``action_scale`` (default physical, unchanged), finite
      observation bounds (the error clip changes no observation of an episode), ``render_every``
      and ``render_fps`` = 1 / dt; then ``set_render_caption`` and the reference point drawn over
      the robot (frames only; episodes unchanged).
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 100}  # per env: 1 / dt

    def __init__(self, render_mode: str | None = None, render_every: int | None = None, **kwargs: Any) -> None:
        self.config = WMRConfig.from_kwargs(**kwargs)
        self._scene = scene_for(self.config, render_mode, render_every)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.config.dt}  # one frame per control period: real time
        self.action_space = action_space_for(self.config)
        self._action_scale = action_scale_of(self.config)
        self.observation_space = observation_space_for(self.config)
        self._state = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        options = check_reset_options(self.config, options)  # before the generator moves
        super().reset(seed=None if seed is None else check_integer("seed", seed, 0))
        block = self.np_random.random((1, self.config.episode_draws))
        start = draw_episodes(self.config, block, options)
        self._disturbance = single_robot(start.disturbance).without_idle_components()
        self._reference = single_robot(start.reference).without_idle_components()
        self._stressors = single_robot(start.stressors)
        state = single_robot(initial_state(self.config, start))
        self._state = replace(state, **sinusoids_at(self.config, self._reference, self._disturbance, state.t))
        result = feedback(self.config, self._state, self._reference, None, self._stressors)
        if self._scene is not None:
            self._scene.start(self._reference, self._disturbance, self._state.x, self._state.y)
        return as_float32(result.terms), self._info(result)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        v_cmd, omega_cmd = _checked_action(action)
        if self._action_scale is not None:
            v_cmd, omega_cmd = to_physical(np.array((v_cmd, omega_cmd)), self._action_scale).tolist()
        previous_v = self._state.v
        anchor = (self._state.steps + 1) % ANCHOR_PERIOD == 0
        self._state = advance(self.config, self._state, self._disturbance, self._reference, self._stressors, v_cmd, omega_cmd, anchor)
        result = feedback(self.config, self._state, self._reference, previous_v, self._stressors)
        if self._scene is not None:
            self._scene.moved(self._state.x, self._state.y)
            if self.render_mode == "human":
                self.render()
        return as_float32(result.terms), result.reward, result.terminated, result.truncated, self._info(result)

    def _info(self, result: Feedback) -> dict[str, Any]:
        s = self._state
        packed = np.array(
            (s.x, s.y, s.theta, result.ref_x, result.ref_y, result.error_x, result.error_y, s.v, s.omega, s.wheel_right, s.wheel_left)
        )
        return {
            "t": s.t,
            "pose": packed[0:3],
            "ref": packed[3:5],
            "position_error": packed[5:7],
            "applied_action": packed[7:9],
            "wheel_speeds": packed[9:11],
            "disturbance": disturbance_now(self._disturbance, s),
        }

    def render(self) -> np.ndarray | None:
        return rendered(self._scene, self._state)

    def set_render_caption(self, caption: str) -> None:
        """Text above the rendered frame's legend, such as the name of the agent driving; nothing without a render_mode."""
        if self._scene is not None:
            self._scene.set_caption(caption)

    def close(self) -> None:
        if self._scene is not None:
            self._scene.close()


def make_env(**kwargs: Any) -> WMRSlipEnv:
    """``gymnasium.make``'s entry point: a WMRSlipEnv whose episodes the ``TimeLimit`` that ``make``
    adds truncates (``max_episode_steps=None``), so ``gymnasium.make("WMRSlip-v0",
    max_episode_steps=N)`` ends episodes after N steps, as ``make_vec`` does, and ``-1`` never.

    ``make`` hands its ``max_episode_steps`` to that wrapper only, never to the env, so an env
    truncating on its own at its default would cut any N above it (``env.spec.max_episode_steps``
    gives N).
    """
    return WMRSlipEnv(**{"max_episode_steps": None, **kwargs})


_FAST_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))
"""Action dtypes whose ``tolist()`` gives Python floats (longdouble's gives numpy scalars: the full check converts it)."""


def _checked_action(action: Any) -> tuple[float, float]:
    """(v, omega) as floats; ValueError for a wrong shape or a non-finite entry, TypeError (also a
    ValueError) for entries that are not real numbers (state untouched)."""
    if type(action) is np.ndarray and action.shape == (2,) and action.dtype in _FAST_DTYPES:  # the usual case, checked fast
        v, omega = action.tolist()
        if math.isfinite(v) and math.isfinite(omega):
            return v, omega
    v, omega = check_real_array("action (v, omega)", action, (2,))
    return float(v), float(omega)
