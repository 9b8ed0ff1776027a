"""The trained PPO policy as an agent of the benchmark (``baselines.make_agent("ppo")``).

``PPOAgent`` satisfies stable-baselines3's predictor protocol on *raw* env observations: it applies
the VecNormalize statistics saved with the model, runs the policy, and rescales its [-1, 1] actions
to (v [m/s], omega [rad/s]) with the card's ``action_scale`` (:mod:`train.action_scaling`). Loading
checks the model's card against the current env code (:mod:`train.card`) and refuses a mismatch.

Importing this module is cheap (no torch): ``shipped_model_available()`` only looks for the files;
torch and stable-baselines3 load when a ``PPOAgent`` is built.
"""

from __future__ import annotations

import math
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from train.card import ModelFileError, card_path, read_card, statistics_path
from wmr_gym.observation import OBS_DIM

SHIPPED_MODEL = Path(__file__).with_name("models") / "ppo.zip"


def shipped_model_available() -> bool:
    """Whether the shipped model's three files (zip, statistics, card) are present."""
    return all(path.is_file() for path in (SHIPPED_MODEL, statistics_path(SHIPPED_MODEL), card_path(SHIPPED_MODEL)))


class PPOAgent:
    """A trained PPO policy acting on raw WMRSlip-v0 observations.

    :param model_path: the model .zip (its ``_vecnormalize.pkl`` and ``.json`` card beside it);
        default: the shipped model ``train/models/ppo.zip``.
    :param dt: the env's control period [s]; must equal the one the model was trained with.
    :param device: torch device.
    """

    name = "ppo"

    def __init__(self, model_path: str | Path | None = None, dt: float = 0.01, device: str = "cpu") -> None:
        path = SHIPPED_MODEL if model_path is None else Path(model_path)
        if not path.is_file():
            raise ModelFileError(f"PPO model file {path} is missing; train one with `wmr train` (see `wmr train --help`)")
        self.card = read_card(path)
        self.model_path = path
        trained_dt = self.card.get("env_kwargs", {}).get("dt", 0.01)
        if not isinstance(dt, (int, float)) or not math.isfinite(dt) or not math.isclose(dt, trained_dt):
            raise ValueError(f"dt must be the control period the model was trained with ({trained_dt} s), got {dt!r}")
        self.dt = float(dt)
        self.scale = np.asarray(self.card["action_scale"], dtype=np.float64)
        self.statistics = _load_statistics(statistics_path(path))
        self.policy = _load_policy(path, device)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """:param observation: (16,) or (n, 16) raw observations (``wmr_gym.observation.Obs`` layout).
        :return: actions (2,) or (n, 2) float32 (v [m/s], omega [rad/s]), and ``state`` unchanged
            (the policy is memoryless)."""
        from train.action_scaling import to_env_units

        obs = np.asarray(observation, dtype=np.float32)
        if obs.shape[-1:] != (OBS_DIM,) or obs.ndim not in (1, 2):
            raise ValueError(f"observation must have shape ({OBS_DIM},) or (n, {OBS_DIM}), got {obs.shape}")
        if not np.isfinite(obs).all():
            raise ValueError("observation must be finite")
        batch = obs.reshape(-1, OBS_DIM)
        normalized = self.statistics.normalize_obs(batch)
        action, _ = self.policy.predict(normalized, deterministic=deterministic)
        action = to_env_units(action, self.scale)
        return (action[0] if obs.ndim == 1 else action), state


def _load_statistics(path: Path) -> Any:
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        with open(path, "rb") as handle:
            statistics = pickle.load(handle)  # noqa: S301 - our own file, as VecNormalize.load does
    except FileNotFoundError:
        raise ModelFileError(f"VecNormalize statistics {path} are missing; the model cannot be used without them (retrain)") from None
    except Exception as error:
        raise ModelFileError(f"VecNormalize statistics {path} are unreadable ({type(error).__name__}: {error}); retrain") from None
    if not isinstance(statistics, VecNormalize) or statistics.obs_rms.mean.shape != (OBS_DIM,):
        raise ModelFileError(f"{path} does not hold VecNormalize statistics of {OBS_DIM} observations; retrain")
    return statistics


def _load_policy(path: Path, device: str) -> Any:
    from stable_baselines3 import PPO

    try:
        model = PPO.load(str(path), device=device)
    except (zipfile.BadZipFile, OSError, EOFError, KeyError, ValueError, RuntimeError, pickle.UnpicklingError) as error:
        reason = f"{type(error).__name__}: {error}"
        raise ModelFileError(f"PPO model file {path} is corrupt or not an SB3 PPO model ({reason}); retrain it") from None
    if model.observation_space.shape != (OBS_DIM,) or model.action_space.shape != (2,):
        spaces = f"{model.observation_space.shape} -> {model.action_space.shape}"
        raise ModelFileError(f"{path}: model spaces {spaces} are not WMRSlip-v0's; retrain")
    return model
