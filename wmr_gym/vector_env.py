"""The native vector environment of WMRSlip-v0: N robots stepped by one numpy call per equation."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from wmr_gym.actions import to_physical
from wmr_gym.env import RENDER_MODES, action_scale_of, action_space_for, observation_space_for, scene_for
from wmr_gym.episode_supply import EpisodeSupply
from wmr_gym.numerics import robot_slice, single_robot
from wmr_gym.rendering import rendered
from wmr_gym.scenarios import WMRConfig, check_reset_options
from wmr_gym.simulation import ANCHOR_PERIOD, Feedback, advance, as_float32, disturbance_now, feedback, initial_state
from wmr_gym.validation import ArgumentTypeError, check_integer, check_real_array, is_integer

QUIET = ("position_noise", "heading_noise", "velocity_noise")
"""The stressors a noise-free observation leaves out (:meth:`WMRSlipVectorEnv.noise_free_observation`)."""
MAX_NUM_ENVS = 2**20
"""Largest ``num_envs``: about 3 GB of state and stock at 2.7 kB per robot."""


class WMRSlipVectorEnv(VectorEnv):
    """N independent WMRSlip-v0 robots, computed together with numpy arrays.

    The physics, disturbances, references, observations and rewards are the single environment's
    own functions (``wmr_gym.simulation``) run on arrays of shape (N,), so robot i, seeded s_i,
    sees exactly what ``WMRSlipEnv`` reset with seed s_i sees. Each robot owns its generator;
    ``reset(seed=s)`` seeds robot i with s + i (as ``SyncVectorEnv`` does), and a list seeds
    each robot.

    Autoreset (Gymnasium 1.x): ``autoreset_mode="NextStep"`` (the default, as for Gymnasium's own
    vector envs) resets a robot on the step after its episode ended, returning its first
    observation with reward 0 and ignoring its action; ``"SameStep"`` resets it within the ending
    step and returns the last observation in ``info["final_obs"]`` (what stable-baselines3 expects,
    see ``wmr_gym.sb3``).

    Arguments: ``num_envs`` (an integer in [1, 2^20]) and ``autoreset_mode``; ``render_mode``
    (None, "rgb_array" or "human") and ``render_every`` as the single environment's: the frame shows
    robot 0 (its episodes one after the other, the others are not drawn); every other keyword is the
    single environment's (``wmr_gym.WMRConfig``, checked as there, ``action_scale`` included).
    ``info`` holds arrays with the robot index first: t, pose, ref, position_error, applied_action,
    wheel_speeds and disturbance (a dict).
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 100, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP, render_mode: str | None = None,
                 render_every: int | None = None, **kwargs: Any) -> None:  # fmt: skip
        num_envs = check_integer("num_envs", num_envs, 1, MAX_NUM_ENVS)
        modes = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)
        try:
            mode = AutoresetMode(autoreset_mode)
        except (ValueError, TypeError):
            mode = None
        if mode not in modes:
            raise ValueError(f"unknown autoreset_mode {autoreset_mode!r}; accepted: {[m.value for m in modes]}")
        self.config = WMRConfig.from_kwargs(**kwargs)
        self._scene = scene_for(self.config, render_mode, render_every)
        self.num_envs = int(num_envs)
        self.metadata = {**self.metadata, "autoreset_mode": mode, "render_fps": 1.0 / self.config.dt}
        self.render_mode = render_mode
        self.single_action_space = action_space_for(self.config)
        self._action_scale = action_scale_of(self.config)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.single_observation_space = observation_space_for(self.config)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._episodes = EpisodeSupply(self.config, [seeding.np_random()[0] for _ in range(self.num_envs)])
        self._ended = np.zeros(self.num_envs, dtype=bool)
        self._state = None
        self._periods = 0

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """Reset every robot; ``seed``: None, an int (robot i gets seed + i) or a list of N seeds;
        ``options``: as the single environment's, for every robot. Both are checked before anything
        changes: a rejected reset leaves the generators and the episodes as they were."""
        options = check_reset_options(self.config, options)
        if seed is not None:
            self._episodes = EpisodeSupply(self.config, [seeding.np_random(s)[0] for s in self._seeds(seed)])
        start = self._episodes.draw(np.arange(self.num_envs), options)
        self._disturbance, self._reference, self._stressors = start.disturbance, start.reference, start.stressors
        self._state = initial_state(self.config, start)
        self._periods = 0
        self._ended[:] = False
        result = feedback(self.config, self._state, self._reference, None, self._stressors)
        self._follow_first_robot()
        return as_float32(result.terms), self._info(result)

    def _seeds(self, seed: Any) -> list[int | None]:
        """The robots' seeds from ``reset(seed=...)``: an integer s (robot i gets s + i) or a list."""
        if is_integer(seed):
            return [check_integer("seed", seed, 0) + i for i in range(self.num_envs)]
        if not isinstance(seed, (list, tuple, np.ndarray)) or len(seed) != self.num_envs:
            raise ArgumentTypeError(f"seed must be a non-negative integer or a list of {self.num_envs} of them (or None), got {seed!r}")
        return [None if s is None else check_integer(f"seed[{i}]", s, 0) for i, s in enumerate(seed)]

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        actions = check_real_array("actions (v, omega per robot)", actions, (self.num_envs, 2))
        if self._action_scale is not None:
            actions = to_physical(actions, self._action_scale).astype(np.float64)
        previous_v = self._state.v
        self._periods += 1  # every robot's phasors were anchored at most ANCHOR_PERIOD periods ago (restarts anchor too)
        anchor = self._periods % ANCHOR_PERIOD == 0
        self._state = advance(self.config, self._state, self._disturbance, self._reference, self._stressors, actions[:, 0], actions[:, 1],
                              anchor)  # fmt: skip
        result = feedback(self.config, self._state, self._reference, previous_v, self._stressors)
        observation = as_float32(result.terms)
        reward = np.asarray(result.reward, dtype=np.float64)
        terminated, truncated = result.terminated, result.truncated
        mode = self.metadata["autoreset_mode"]
        if mode is AutoresetMode.NEXT_STEP and self._ended.any():
            restarted = np.flatnonzero(self._ended)
            fresh = self._restart(restarted)
            observation[restarted] = as_float32(fresh.terms)
            for name in ("ref_x", "ref_y", "error_x", "error_y"):
                getattr(result, name)[restarted] = getattr(fresh, name)
            reward[restarted] = 0.0
            terminated[restarted] = truncated[restarted] = False
        info = self._info(result)
        self._ended = terminated | truncated
        if mode is AutoresetMode.SAME_STEP and self._ended.any():
            info["final_obs"] = observation.copy()
            info["_final_obs"] = self._ended.copy()
            observation[self._ended] = as_float32(self._restart(np.flatnonzero(self._ended)).terms)
            self._ended[:] = False
        self._follow_first_robot()
        return observation, reward, terminated, truncated, info

    def privileged_preview(self, times: Any, rows: Any = None) -> dict[str, np.ndarray]:
        """Privileged information, for optimal-control bounds only (``mpc-oracle``), never part of the observation: the
        true disturbance of robots ``rows`` (default all; a slice or indices) and their reference over ``times``.

        :param times: (M + 1,) increasing times from now [s], the first 0: the nodes of a horizon.
        :return: ``k_t``, ``k_s``, ``omega_s`` (n,) (eq. 24, 39); ``wind`` (n, M, 2), the wind (p_x, p_y) averaged over each
            interval of ``times`` (its exact integral divided by the interval, eq. 23); ``reference`` (n, M, 2), the
            reference position at times[1:] minus its position now [m].
        """
        if self._state is None:
            raise RuntimeError("call reset() before privileged_preview()")
        times = check_real_array("times", times, (None,))
        if len(times) < 2 or times[0] != 0.0 or not (np.diff(times) > 0.0).all():
            raise ValueError(f"times must start at 0 and increase, got {times.tolist()}")
        index = np.arange(self.num_envs)[slice(None) if rows is None else rows]
        reference, disturbance, t = robot_slice(self._reference, index), robot_slice(self._disturbance, index), self._state.t[index]
        now = np.stack(reference.evaluate(t)[:2], axis=-1)
        ahead = np.stack([np.stack(reference.evaluate(t + tau)[:2], axis=-1) - now for tau in times[1:]], axis=1)
        wind = np.stack([np.stack(disturbance.wind_displacement(t + start, t + end), axis=-1) / (end - start)
                         for start, end in zip(times[:-1], times[1:], strict=True)], axis=1)  # fmt: skip
        return {"k_t": np.asarray(disturbance.k_t), "k_s": np.asarray(disturbance.k_s), "omega_s": np.asarray(disturbance.omega_s),
                "wind": wind, "reference": ahead}

    def noise_free_observation(self) -> np.ndarray:
        """Privileged information, for a teacher only (``wmr distill --teacher-view noise-free``), never part of the
        observation: (num_envs, OBS_DIM) float32, the observation of the robots' current states as the sensors would
        report it without measurement noise (:func:`wmr_gym.stressors.measure` at zero noise; latency, lag and model
        mismatch as they are). With ``SameStep`` autoreset (the SB3 form) a robot that ended is at its new start, as the
        returned observation is; without noise it is the observation itself."""
        if self._state is None:
            raise RuntimeError("call reset() before noise_free_observation()")
        stressors = self._stressors
        quiet = type(stressors)(**{**{name: getattr(stressors, name) for name in stressors.__slots__},
                                   **{name: 0.0 * getattr(stressors, name) for name in QUIET}})  # fmt: skip
        return as_float32(feedback(self.config, self._state, self._reference, None, quiet).terms)

    def privileged_actuators(self, rows: Any = None) -> dict[str, np.ndarray]:
        """Privileged information, for optimal-control bounds only (:mod:`wmr_bench.bound`), never part of the observation:
        the episode's own stressor draws (:mod:`wmr_gym.stressors`) and the actuators' state now of robots ``rows``
        (default all; a slice or indices).

        :return: ``latency`` (n,) [periods, int]; ``lag_decay``, ``lag_mean_weight`` (n,) (a = exp(-dt / tau) and
            (tau / dt)(1 - a)); ``r_scale``, ``b_scale`` (n,), true over nominal r and b; ``pending_v``, ``pending_omega``
            (n, L) the commands still pending (L the env's ``latency`` argument, newest first, robot i acting its first
            ``latency[i]`` of them oldest first); ``motor_right``, ``motor_left`` (n,) the lagged motor speeds [rad/s].
        """
        if self._state is None:
            raise RuntimeError("call reset() before privileged_actuators()")
        index = np.arange(self.num_envs)[slice(None) if rows is None else rows]
        draws, state = self._stressors, self._state
        names = ("latency", "lag_decay", "lag_mean_weight", "r_scale", "b_scale")
        out = {name: np.asarray(getattr(draws, name))[index].copy() for name in names}
        out.update({name: np.asarray(getattr(state, name))[:, index].T.copy() for name in ("pending_v", "pending_omega")})
        out.update({name: np.asarray(getattr(state, name))[index].copy() for name in ("motor_right", "motor_left")})
        return out

    def _follow_first_robot(self) -> None:
        """Robot 0's trail for the frames: a new episode of it (step count 0) restarts the scene."""
        if self._scene is None:
            return
        s = self._state
        if s.steps[0] == 0:
            self._scene.start(single_robot(self._reference), single_robot(self._disturbance), float(s.x[0]), float(s.y[0]))
        else:
            self._scene.moved(float(s.x[0]), float(s.y[0]))
        if self.render_mode == "human":
            self.render()

    def render(self) -> np.ndarray | None:
        """Robot 0's frame (``rgb_array``: (384, 512, 3) uint8), as the single environment draws it."""
        return rendered(self._scene, None if self._state is None or self._scene is None else single_robot(self._state))

    def set_render_caption(self, caption: str) -> None:
        """Text above robot 0's rendered frame, as :meth:`wmr_gym.env.WMRSlipEnv.set_render_caption`."""
        if self._scene is not None:
            self._scene.set_caption(caption)

    def close_extras(self, **kwargs: Any) -> None:
        if self._scene is not None:
            self._scene.close()

    def _restart(self, index: np.ndarray) -> Feedback:
        """Start new episodes for the robots at ``index``; what their first state shows."""
        self._episodes.restart(index, self._disturbance, self._reference, self._stressors, self._state)
        return feedback(self.config, robot_slice(self._state, index), robot_slice(self._reference, index), None,
                        robot_slice(self._stressors, index))  # fmt: skip

    def _info(self, result: Feedback) -> dict[str, Any]:
        s = self._state
        info = {
            "t": s.t,
            "pose": _columns(s.x, s.y, s.theta),
            "ref": _columns(result.ref_x, result.ref_y),
            "position_error": _columns(result.error_x, result.error_y),
            "applied_action": _columns(s.v, s.omega),
            "wheel_speeds": _columns(s.wheel_right, s.wheel_left),
            "disturbance": disturbance_now(self._disturbance, s),
        }
        everyone = np.ones(self.num_envs, dtype=bool)
        info.update({f"_{key}": everyone for key in list(info)})
        return info


def _columns(*values: np.ndarray) -> np.ndarray:
    """(N, len(values)) with the given (N,) arrays as columns (np.stack's result, at a fifth of its cost)."""
    out = np.empty((len(values[0]), len(values)))
    for i, value in enumerate(values):
        out[:, i] = value
    return out
