"""Trained models stored as data only: loading one runs no code from its files.

A model is a directory:

=================== ==========================================================================
file                what it holds, and how it is read
=================== ==========================================================================
``card.json``       plain JSON (:mod:`wmr_train.card`): what made the model, the environment it
                    expects, the algorithm and policy by name with JSON constructor arguments,
                    the action map, and the SHA-256 of every other file (``files``)
``policy.pt``       the policy's ``state_dict``: tensors only, ``torch.load(weights_only=True)``
``optimizer.pt``    the optimizer's ``state_dict`` (resumable models), read the same way
``normalization.json`` VecNormalize's observation (and return) statistics as numbers, or absent
=================== ==========================================================================

Reading checks the card (format, fingerprint) and then the SHA-256 of each file the card names
*before* the file is parsed; a file the card does not name is never read. Nothing is unpickled:
SB3's own ``.zip`` (cloudpickled ``data``) and VecNormalize's ``.pkl`` are refused here and can be
converted, explicitly trusted, by ``wmr import-model`` (:mod:`wmr_train.importing`). Classes named in a
card (the policy, its activation, optimizer and feature extractor, the algorithm) are imported only
from torch, stable-baselines3, sb3-contrib and this project, so a card cannot name arbitrary code.

Writing puts the whole directory in place at once (:func:`wmr_gym.atomic.replace_directory_atomically`):
an interrupted save leaves the previous model whole.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import math
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wmr_gym.atomic import replace_directory_atomically
from wmr_gym.observation import OBS_DIM
from wmr_train.card import ModelFileError, check_card, current_name

FORMAT = "wmr-model/1"
CARD, POLICY, OPTIMIZER, NORMALIZATION = "card.json", "policy.pt", "optimizer.pt", "normalization.json"
TRUSTED_MODULES = ("torch.nn.", "torch.optim.", "stable_baselines3.", "sb3_contrib.", "wmr_train.")
"""Module prefixes a card may name classes from: libraries and this project, never a model's own code."""
ALGORITHMS = {
    "PPO": "stable_baselines3.PPO", "A2C": "stable_baselines3.A2C", "SAC": "stable_baselines3.SAC",
    "TD3": "stable_baselines3.TD3", "DDPG": "stable_baselines3.DDPG",
    "RecurrentPPO": "sb3_contrib.RecurrentPPO", "TQC": "sb3_contrib.TQC", "TRPO": "sb3_contrib.TRPO",
    "CAPSPPO": "wmr_train.caps.CAPSPPO", "BCPPO": "wmr_train.bc_ppo.BCPPO",
}  # fmt: skip
"""Algorithms a card may name (continuous actions), by class name."""
_NOT_STORED = ("lr_schedule",)
"""Policy constructor arguments that are functions: a constant schedule replaces them on loading
(the optimizer's learning rate is set by the algorithm at every update)."""


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def trusted_class(qualified_name: Any, what: str) -> type:
    """The class ``module.Name`` if its module is one of :data:`TRUSTED_MODULES`; ModelFileError otherwise."""
    if isinstance(qualified_name, str):
        qualified_name = current_name(qualified_name)
    if not isinstance(qualified_name, str) or not qualified_name.startswith(TRUSTED_MODULES):
        raise ModelFileError(f"{what} {qualified_name!r} is not a class of torch, stable-baselines3, sb3-contrib or wmr-gym; refused")
    module, _, name = qualified_name.rpartition(".")
    try:
        found = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        raise ModelFileError(f"{what} {qualified_name!r} does not exist in the installed libraries") from None
    if not isinstance(found, type):
        raise ModelFileError(f"{what} {qualified_name!r} is not a class; refused")
    return found


def algorithm_class(name: Any) -> type:
    if name not in ALGORITHMS:
        raise ModelFileError(f"algorithm {name!r} is not one of {', '.join(ALGORITHMS)}")
    module, _, attribute = ALGORITHMS[name].rpartition(".")
    try:
        return getattr(importlib.import_module(module), attribute)
    except ImportError:
        raise ModelFileError(f"algorithm {name} needs {module}, which is not installed (pip install {module.replace('_', '-')})") from None


def qualified_name(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


# --- policy constructor arguments <-> JSON ---------------------------------------------------------

def _plain(value: Any, where: str) -> Any:
    """A policy constructor argument as JSON data: spaces and classes by description, never pickled."""
    from gymnasium import spaces

    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    if isinstance(value, (list, tuple)):
        return [_plain(item, f"{where}[{index}]") for index, item in enumerate(value)]
    if isinstance(value, dict):
        return {str(key): _plain(item, f"{where}.{key}") for key, item in value.items()}
    if isinstance(value, spaces.Box):
        bounds = [[v if math.isfinite(v) else str(v) for v in np.asarray(b, dtype=np.float64).ravel().tolist()]
                  for b in (value.low, value.high)]
        return {"space": "Box", "shape": list(value.shape), "dtype": str(value.dtype), "low": bounds[0], "high": bounds[1]}
    if isinstance(value, type):
        return {"class": qualified_name(value)}
    raise ValueError(f"policy argument {where} of type {type(value).__name__} cannot be stored as data")


def _unplain(value: Any, where: str) -> Any:
    from gymnasium import spaces

    if isinstance(value, list):
        return [_unplain(item, f"{where}[{index}]") for index, item in enumerate(value)]
    if not isinstance(value, dict):
        return value
    if set(value) == {"class"}:
        return trusted_class(value["class"], f"policy argument {where}")
    if value.get("space") == "Box":
        try:
            shape, dtype = tuple(int(n) for n in value["shape"]), np.dtype(value["dtype"])
            low, high = (np.asarray(value[k], dtype=np.float64).astype(dtype).reshape(shape) for k in ("low", "high"))
            return spaces.Box(low, high, shape=shape, dtype=dtype)
        except (KeyError, TypeError, ValueError) as error:
            raise ModelFileError(f"policy argument {where} is not a valid Box description ({error})") from None
    return {key: _unplain(item, f"{where}.{key}") for key, item in value.items()}


def policy_description(policy: Any) -> dict[str, Any]:
    """The policy's class and constructor arguments (SB3's ``_get_constructor_parameters``) as JSON data."""
    arguments = {k: v for k, v in policy._get_constructor_parameters().items() if k not in _NOT_STORED}
    lstm = getattr(policy, "lstm_actor", None)
    if lstm is not None:  # sb3-contrib's recurrent policy leaves its LSTM out of _get_constructor_parameters
        arguments.update(lstm_hidden_size=lstm.hidden_size, n_lstm_layers=lstm.num_layers, shared_lstm=policy.shared_lstm,
                         enable_critic_lstm=policy.enable_critic_lstm, lstm_kwargs=policy.lstm_kwargs)  # fmt: skip
    return {"class": qualified_name(type(policy)), "arguments": _plain(arguments, "policy")}


# --- observation statistics ------------------------------------------------------------------------

@dataclass(frozen=True)
class Normalization:
    """VecNormalize's statistics as numbers. ``normalize`` is VecNormalize's own formula,
    clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs), computed in float64 and
    returned as float32, as ``VecNormalize.normalize_obs`` does."""

    obs_mean: np.ndarray
    obs_var: np.ndarray
    obs_count: float
    ret_mean: float
    ret_var: float
    ret_count: float
    clip_obs: float
    clip_reward: float
    epsilon: float
    gamma: float
    norm_obs: bool
    norm_reward: bool

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        if not self.norm_obs:
            return observation
        normalized = np.clip((observation - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon), -self.clip_obs, self.clip_obs)
        return normalized.astype(np.float32)

    @classmethod
    def of(cls, vec_normalize: Any) -> Normalization:
        v = vec_normalize
        return cls(np.array(v.obs_rms.mean, dtype=np.float64), np.array(v.obs_rms.var, dtype=np.float64), float(v.obs_rms.count),
                   float(v.ret_rms.mean), float(v.ret_rms.var), float(v.ret_rms.count), float(v.clip_obs), float(v.clip_reward),
                   float(v.epsilon), float(v.gamma), bool(v.norm_obs), bool(v.norm_reward))  # fmt: skip

    def apply_to(self, vec_normalize: Any) -> Any:
        """Set these statistics on an SB3 VecNormalize (for training on, or SB3's evaluation); returns it."""
        v = vec_normalize
        v.obs_rms.mean, v.obs_rms.var, v.obs_rms.count = self.obs_mean.copy(), self.obs_var.copy(), self.obs_count
        v.ret_rms.mean, v.ret_rms.var, v.ret_rms.count = np.float64(self.ret_mean), np.float64(self.ret_var), self.ret_count
        v.clip_obs, v.clip_reward, v.epsilon, v.gamma = self.clip_obs, self.clip_reward, self.epsilon, self.gamma
        v.norm_obs, v.norm_reward = self.norm_obs, self.norm_reward
        return v

    def to_json(self) -> str:
        fields = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()}
        return json.dumps(fields, indent=1, allow_nan=False) + "\n"

    @classmethod
    def from_json(cls, text: str, observation_dim: int) -> Normalization:
        data = json.loads(text)
        if not isinstance(data, dict) or set(data) != set(cls.__dataclass_fields__):
            raise ValueError(f"fields must be {sorted(cls.__dataclass_fields__)}")
        mean, var = (np.asarray(data[k], dtype=np.float64) for k in ("obs_mean", "obs_var"))
        if mean.shape != (observation_dim,) or var.shape != (observation_dim,) or not (np.isfinite(mean).all() and (var >= 0).all()):
            raise ValueError(f"obs_mean and obs_var must be {observation_dim} finite numbers (var >= 0)")
        scalars = ("obs_count", "ret_mean", "ret_var", "ret_count", "clip_obs", "clip_reward", "epsilon", "gamma")
        numbers = {k: float(data[k]) for k in scalars}
        if not all(math.isfinite(x) for x in numbers.values()) or numbers["epsilon"] <= 0 or numbers["clip_obs"] <= 0:
            raise ValueError("counts, clips, epsilon and gamma must be finite (epsilon, clip_obs > 0)")
        return cls(mean, var, norm_obs=bool(data["norm_obs"]), norm_reward=bool(data["norm_reward"]), **numbers)


# --- the directory ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class StoredModel:
    """A model directory whose card passed its checks and whose files match the card's hashes."""

    directory: Path
    card: dict[str, Any]

    @property
    def algorithm(self) -> type:
        return algorithm_class(self.card["algorithm"])

    def tensors(self, name: str, device: str = "cpu") -> Any:
        """A tensor file of the model (``policy.pt``, ``optimizer.pt``): plain tensors and containers only."""
        import torch

        try:
            return torch.load(self.directory / name, map_location=device, weights_only=True)
        except Exception as error:  # weights_only refuses any pickled object that is not plain tensors and containers
            raise ModelFileError(f"{self.directory / name} is not a plain tensor file ({type(error).__name__}); refused") from None

    def policy(self, device: str = "cpu") -> Any:
        """The policy (SB3's BasePolicy), built from the card's description, weights loaded, in eval mode."""
        description = self.card["policy"]
        policy_class = trusted_class(description.get("class"), "policy class")
        arguments = _unplain(description.get("arguments", {}), "policy")
        try:
            policy = policy_class(lr_schedule=lambda _: 0.0, **arguments)
            policy.load_state_dict(self.tensors(POLICY, device))
        except ModelFileError:
            raise
        except (TypeError, ValueError, RuntimeError) as error:
            reason = f"{type(error).__name__}: {error}"
            raise ModelFileError(f"{self.directory}: the policy cannot be rebuilt from its card ({reason})") from None
        policy.set_training_mode(False)
        return policy.to(device)

    def optimizer_state(self) -> dict[str, Any]:
        if OPTIMIZER not in self.card["files"]:
            raise ModelFileError(f"{self.directory} holds no optimizer state ({OPTIMIZER}): it cannot be resumed")
        return self.tensors(OPTIMIZER)

    def normalization(self, observation_dim: int = OBS_DIM) -> Normalization | None:
        """The observation statistics, of ``observation_dim`` entries (the policy's input: more than
        the env's when the action map adds the base agent's command, ``wmr_train.action_map``)."""
        if NORMALIZATION not in self.card["files"]:
            return None
        try:
            return Normalization.from_json((self.directory / NORMALIZATION).read_text(), observation_dim)
        except (ValueError, TypeError, KeyError, UnicodeDecodeError) as error:
            raise ModelFileError(f"{self.directory / NORMALIZATION}: not valid statistics ({error})") from None


def refuse_pickled(path: Path) -> None:
    """ModelFileError naming ``wmr import-model`` when ``path`` is an SB3 zip or a pickle, not a model directory."""
    if path.is_file() and (zipfile.is_zipfile(path) or path.suffix in (".pkl", ".pickle", ".zip")):
        raise ModelFileError(
            f"{path} is an SB3 zip or a pickle, whose loading runs any code it holds; wmr-gym loads only model directories "
            f"holding data. If you trust the file, convert it: `wmr import-model {path} OUT_DIR --trusted`")


def read_model(directory: str | Path) -> StoredModel:
    """The model at ``directory``, its card checked (:func:`wmr_train.card.check_card`) and every file's
    SHA-256 matching the card before anything else is read; ModelFileError otherwise."""
    directory = Path(directory)
    refuse_pickled(directory)
    card_file = directory / CARD
    if not card_file.is_file():
        raise ModelFileError(f"{directory} is not a model directory: {card_file} is missing (train one with `wmr train`, "
                             f"or convert an SB3 model with `wmr import-model`)")  # fmt: skip
    try:
        card = json.loads(card_file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ModelFileError(f"model card {card_file} is unreadable ({error})") from None
    if not isinstance(card, dict) or card.get("format") != FORMAT:
        raise ModelFileError(f"model card {card_file} is not of format {FORMAT!r}; convert the model with `wmr import-model`")
    files = card.get("files")
    if not isinstance(files, dict) or POLICY not in files or not all(isinstance(h, str) for h in files.values()):
        raise ModelFileError(f"model card {card_file} must list its files with their SHA-256, {POLICY} among them")
    for name, expected in files.items():
        path = directory / name
        if name not in (POLICY, OPTIMIZER, NORMALIZATION):
            raise ModelFileError(f"model card {card_file} names an unexpected file {name!r}")
        if not path.is_file():
            raise ModelFileError(f"{path} is missing; the model is incomplete")
        if sha256(path) != expected:
            raise ModelFileError(f"{path} does not match the SHA-256 in {card_file}: the file was changed or damaged; refused")
    for key in ("algorithm", "policy", "action_map"):
        if key not in card:
            raise ModelFileError(f"model card {card_file} lacks {key!r}")
    algorithm_class(card["algorithm"])
    check_card(card, str(directory))
    return StoredModel(directory, card)


def write_model(directory: str | Path, card: dict[str, Any], policy: Any, optimizer: Any = None, normalization: Normalization | None = None,
                algorithm: str = "PPO") -> Path:  # fmt: skip
    """Store a policy (an SB3 BasePolicy), optionally its optimizer and statistics, with ``card``
    completed by the format, algorithm, policy description and file hashes; the directory is
    replaced whole. Returns the directory."""
    import torch

    algorithm_class(algorithm)

    def write(temporary: Path) -> None:
        torch.save(policy.state_dict(), temporary / POLICY)
        if optimizer is not None:
            torch.save(optimizer.state_dict(), temporary / OPTIMIZER)
        if normalization is not None:
            (temporary / NORMALIZATION).write_text(normalization.to_json())
        files = {path.name: sha256(path) for path in sorted(temporary.iterdir())}
        document = {**card, "format": FORMAT, "algorithm": algorithm, "policy": policy_description(policy), "files": files}
        (temporary / CARD).write_text(json.dumps(document, indent=2, allow_nan=False, default=str) + "\n")

    return replace_directory_atomically(directory, write)


def save_model(model: Any, directory: str | Path, card: dict[str, Any]) -> Path:
    """Store an SB3 algorithm's policy, optimizer and VecNormalize statistics (if it trains on one)."""
    statistics = model.get_vec_normalize_env()
    steps = {"num_timesteps": int(model.num_timesteps), "n_updates": int(getattr(model, "_n_updates", 0))}
    return write_model(directory, {**card, **steps}, model.policy, getattr(model.policy, "optimizer", None),
                       None if statistics is None else Normalization.of(statistics), type(model).__name__)  # fmt: skip


def rewrite_card(model: StoredModel, **fields: Any) -> None:
    """Update fields of a stored model's card (the files and their hashes stay as they are)."""
    from wmr_gym.atomic import write_text

    write_text(model.directory / CARD, json.dumps({**model.card, **fields}, indent=2, allow_nan=False, default=str) + "\n")
