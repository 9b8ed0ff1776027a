"""What every classical agent shares: stable-baselines3's predictor protocol over numpy batches.

An agent maps the observation (``wmr_gym.observation.Obs`` layout) to the command (v, omega) and
satisfies ``stable_baselines3.common.type_aliases.PolicyPredictor``::

    action, state = agent.predict(observation, state=None, episode_start=None, deterministic=True)

with ``observation`` of shape (OBS_DIM,) or (n, OBS_DIM) and ``action`` of shape (2,) or (n, 2)
(float32, [m/s], [rad/s]). The batch is computed by numpy in one pass, never row by row.

Controller state (an integrator such as the super-twisting z) lives in ``state``: an array
(n, state_dim) returned by ``predict`` and passed back on the next call, as ``evaluate_policy``
does with recurrent policies. ``state=None`` means the initial state, and the rows where
``episode_start`` is true are reset to it; agents without state return ``None``. The agent object
itself holds only gains, so one agent can drive any number of environments at once.
"""

from __future__ import annotations

import numpy as np

from wmr_gym.observation import checked_observations
from wmr_gym.scenarios import LIMITS
from wmr_gym.validation import check_number, check_real, check_real_array

GAIN_LIMIT = 1e6
"""Largest value of any gain (and of STSMC's z_max): with observations saturated at
``wmr_gym.observation.OBSERVATION_LIMIT`` and every divisor floored, no law's intermediate then
exceeds about 1e45, so none overflows float64."""
COMMAND_LIMIT = 1e6
"""Magnitude [m/s, rad/s] at which every command is saturated: beyond any wheel's reach (the env's
action box is at most 2000 m/s and 4e5 rad/s), and inside float32, so an action is always finite."""


def check_gain(name: str, value: object, *, positive: bool = True) -> float:
    """A gain as a float: a finite number > 0 (>= 0 when not ``positive``) and at most GAIN_LIMIT."""
    return check_number(name, value, positive=positive, maximum=GAIN_LIMIT)


class Agent:
    """Base of the classical agents: input checks, batching and state plumbing of ``predict``.

    Subclasses set ``name`` and ``state_dim`` (0: no state) and implement :meth:`act`.
    dt [s]: the environment's control period (the command is held over it), in the env's [1e-4, 1] s.

    Inputs are checked before any law runs: an observation (or state) that is not real numbers of the
    right shape, or holds a NaN or inf, raises; a finite one is saturated at +-OBSERVATION_LIMIT.
    Every law floors its divisors (``wmr_baselines.flatness.V_MIN``, ``wmr_baselines.robot_frame.V_REF_MIN``,
    ``wmr_baselines.bsmc.DIVISOR_MIN``) and bounds its gains by GAIN_LIMIT, so its intermediates stay
    finite, and the command is saturated at +-COMMAND_LIMIT: a finite observation never yields a
    NaN or infinite action.
    """

    name: str = ""
    state_dim: int = 0

    def __init__(self, dt: float = 0.01) -> None:
        self.dt = check_real("dt", dt, *LIMITS["dt"])

    def act(self, obs: np.ndarray, state: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(v, omega, next state) for float64 observations (n, OBS_DIM) and state (n, state_dim)."""
        raise NotImplementedError

    def initial_state(self, n: int) -> np.ndarray | None:
        """The state at an episode's start, (n, state_dim) zeros, or None for a stateless agent."""
        return np.zeros((n, self.state_dim)) if self.state_dim else None

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Commands (v, omega) for one observation (OBS_DIM,) or a batch (n, OBS_DIM).

        :param state: (n, state_dim) as returned by the previous call, or None (initial state).
        :param episode_start: (n,) bools; True resets that row's state.
        :param deterministic: ignored (the control laws are deterministic).
        :return: actions (2,) or (n, 2) float32, and the next state.
        """
        batch, single = checked_observations(observation)
        n = batch.shape[0]
        state = self._state_for(n, state, episode_start)
        v, omega, state = self.act(batch, state)
        action = np.clip(np.stack((v, omega), axis=1), -COMMAND_LIMIT, COMMAND_LIMIT).astype(np.float32)
        return (action[0] if single else action), state

    def _state_for(self, n: int, state: np.ndarray | None, episode_start: np.ndarray | None) -> np.ndarray | None:
        """The state to act from: initial where the episode starts, else the one passed in (copied)."""
        if self.state_dim == 0:
            return None
        if state is None:
            return self.initial_state(n)
        state = check_real_array("state", state, (n, self.state_dim)).copy()
        if episode_start is not None:
            start = np.asarray(episode_start, dtype=bool).reshape(-1)
            if start.shape != (n,):
                raise ValueError(f"episode_start must have {n} entries, got shape {np.shape(episode_start)}")
            state[start] = self.initial_state(int(start.sum()))
        return state

    def __repr__(self) -> str:
        gains = ", ".join(f"{k}={v!r}" for k, v in vars(self).items())
        return f"{type(self).__name__}({gains})"
