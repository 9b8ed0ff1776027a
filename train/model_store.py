"""Trained models stored as data only: loading one runs no code from its files.

A model is a directory:

=================== ==========================================================================
file                what it holds, and how it is read
=================== ==========================================================================
``card.json``       plain JSON (:mod:`wmr_train.card`): what made the model, the environment it
                    expects, the algorithm and policy by name with JSON constructor arguments,
                    the action map, and the SHA-256 of every other file (``files``)
``card.sha256``     the SHA-256 of ``card.json`` (``sha256sum`` format): the model's digest, which
                    covers the card and, through its ``files``, every other file
``policy.pt``       the policy's ``state_dict``: tensors only, ``torch.load(weights_only=True)``; an SBX model's
                    (``wmr train --backend sbx``, card field ``backend``) is that of the SB3 policy holding its
                    JAX weights (:mod:`wmr_train.sbx_backend`), so that torch alone runs it
``optimizer.pt``    the optimizer's ``state_dict`` (resumable models), read the same way; an off-policy
                    algorithm's (SAC, TD3, TQC, CrossQ) is a dict of its optimizers' (``actor``,
                    ``critic``, and ``ent_coef`` with the tensor ``log_ent_coef`` where it learns one)
``replay_buffer.npz`` an off-policy run's replay buffer (its last model and checkpoints, so that a resumed
                    run continues with it): numpy arrays, ``numpy.load(allow_pickle=False)``
``normalization.json`` VecNormalize's observation (and return) statistics as numbers, or absent
``sbx_state.npz``   an SBX model's training state instead of ``optimizer.pt`` (its networks, their targets, optax
                    states, entropy coefficient and PRNG keys, each array named by its pytree path):
                    numpy arrays, ``numpy.load(allow_pickle=False)``
``snapshots.pt``    a snapshot ensemble's earlier members (card field ``snapshots``,
                    :mod:`wmr_train.snapshot_ensemble`): a list of the weights each acts with
                    (:func:`acting_weights`), the rest of each taken from ``policy.pt``; read as ``policy.pt``
``snapshots_normalization.json`` their observation statistics, a JSON list of ``normalization.json``'s
                    objects (null for a member without), in the order of ``snapshots.pt``
=================== ==========================================================================

Reading checks the card's own SHA-256 against ``card.sha256`` before the card is parsed (strictly:
:func:`wmr_files.data_files.strict_json`), then the card (format, fingerprint), then the SHA-256 of each
file the card names *before* the file is parsed. The directory must hold exactly the card, its digest
and the files the card lists: a symlink, a sub-folder, a listed file missing or a file present but
unlisted is refused, naming it. Nothing is unpickled:
SB3's own ``.zip`` (cloudpickled ``data``) and VecNormalize's ``.pkl`` are refused here and can be
converted, explicitly trusted, by ``wmr import-model`` (:mod:`wmr_train.importing`). Classes named in a
card (the policy, its activation, optimizer and feature extractor) must be exact names of the tables of
:mod:`wmr_train.card` (:func:`wmr_train.card.known_class`), and the algorithm a name of :data:`ALGORITHMS`:
no module a card names is ever imported, so a card cannot run code. A model written before card digests
existed is sealed, byte for byte, by ``wmr import-model OLD_DIR NEW_DIR`` (:func:`seal_model`).

Writing puts the whole directory in place at once (:func:`wmr_files.atomic.replace_directory_atomically`):
an interrupted save leaves the previous model whole.
"""

from __future__ import annotations

import importlib
import json
import math
import re
import shutil
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from wmr_files.atomic import replace_directory_atomically
from wmr_files.data_files import plain_files, sha256, strict_json
from wmr_gym.observation import OBS_DIM
from wmr_train import sbx_backend
from wmr_train.card import ARGUMENT_CLASSES, POLICIES, ModelFileError, check_card, known_class

FORMAT = "wmr-model/1"
CARD, POLICY, OPTIMIZER, NORMALIZATION, REPLAY_BUFFER = "card.json", "policy.pt", "optimizer.pt", "normalization.json", "replay_buffer.npz"
SBX_STATE = "sbx_state.npz"
SNAPSHOTS, SNAPSHOT_NORMALIZATION = "snapshots.pt", "snapshots_normalization.json"
CARD_DIGEST = "card.sha256"
"""The SHA-256 of ``card.json``, as ``sha256sum`` writes it (``sha256sum -c card.sha256`` checks it)."""
DATA_FILES = (POLICY, OPTIMIZER, NORMALIZATION, REPLAY_BUFFER, SBX_STATE, SNAPSHOTS, SNAPSHOT_NORMALIZATION)
ALGORITHMS = {
    "PPO": "stable_baselines3.PPO", "A2C": "stable_baselines3.A2C", "SAC": "stable_baselines3.SAC",
    "TD3": "stable_baselines3.TD3", "DDPG": "stable_baselines3.DDPG",
    "RecurrentPPO": "sb3_contrib.RecurrentPPO", "TQC": "sb3_contrib.TQC", "TRPO": "sb3_contrib.TRPO", "CrossQ": "sb3_contrib.CrossQ",
    "CAPSPPO": "wmr_train.caps.CAPSPPO", "BCPPO": "wmr_train.bc_ppo.BCPPO",
}  # fmt: skip
"""Algorithms a card may name (continuous actions), by class name."""
SELECTED_FOLDERS = ("ppo", "sac", "td3", "tqc", "crossq")
"""The folders a ``wmr train`` run selects its model into (``wmr_train.cli.selected_name``)."""
_NOT_STORED = ("lr_schedule",)
"""Policy constructor arguments that are functions: a constant schedule replaces them on loading
(the optimizer's learning rate is set by the algorithm at every update)."""


def digest_line(card_file: Path) -> str:
    """``card.sha256``'s content for ``card_file``."""
    return f"{sha256(card_file)}  {CARD}\n"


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

    if isinstance(value, list):
        return [_unplain(item, f"{where}[{index}]") for index, item in enumerate(value)]
    if not isinstance(value, dict):
        return value
    if set(value) == {"class"}:
        return known_class(value["class"], ARGUMENT_CLASSES, f"policy argument {where}")
    if value.get("space") == "Box":
        return _box(value, where)
    return {key: _unplain(item, f"{where}.{key}") for key, item in value.items()}


def _box(value: dict[str, Any], where: str) -> Any:
    """A Box from its description: an integer shape, a float dtype, bounds of numbers or the strings 'inf', '-inf'."""
    from gymnasium import spaces

    def bound(entry: Any) -> float:
        if isinstance(entry, str) and entry in ("inf", "-inf"):
            return float(entry)
        if isinstance(entry, bool) or not isinstance(entry, (int, float)):
            raise ValueError(f"bound {entry!r} is not a number")
        return float(entry)

    try:
        if set(value) != {"space", "shape", "dtype", "low", "high"}:
            raise ValueError(f"fields must be space, shape, dtype, low, high, got {sorted(value)}")
        shape = value["shape"]
        if not isinstance(shape, list) or not all(isinstance(n, int) and not isinstance(n, bool) and 0 < n <= 4096 for n in shape):
            raise ValueError(f"shape {shape!r} is not a list of positive integers")
        if value["dtype"] not in ("float32", "float64"):
            raise ValueError(f"dtype {value['dtype']!r} is not float32 or float64")
        dtype = np.dtype(value["dtype"])
        low, high = (np.array([bound(entry) for entry in value[k]] if isinstance(value[k], list) else [None], dtype=np.float64)
                     for k in ("low", "high"))  # fmt: skip
        low, high = (bounds.astype(dtype).reshape(shape) for bounds in (low, high))
        if not (low <= high).all():
            raise ValueError("low exceeds high")
        return spaces.Box(low, high, shape=tuple(shape), dtype=dtype)
    except (KeyError, TypeError, ValueError) as error:
        raise ModelFileError(f"policy argument {where} is not a valid Box description ({error})") from None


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

    @staticmethod
    def stacked(normalizations: list[Normalization | None]) -> Normalization | None:
        """K members' statistics as one: ``obs_mean`` and ``obs_var`` stacked (K, 1, d), so that ``normalize`` maps a
        batch (n, d) to every member's (K, n, d) by the same formula at once; None unless each member normalizes its
        observations with the same clip_obs and epsilon (the checkpoints of one run do)."""
        if not normalizations or any(n is None or not n.norm_obs for n in normalizations):
            return None
        first = normalizations[0]
        if any((n.clip_obs, n.epsilon) != (first.clip_obs, first.epsilon) for n in normalizations):
            return None
        return replace(first, obs_mean=np.stack([n.obs_mean for n in normalizations])[:, None],
                       obs_var=np.stack([n.obs_var for n in normalizations])[:, None])  # fmt: skip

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
        """The statistics of ``text``; ValueError naming the field unless every number is a finite JSON number
        (never a string or a bool), the variances >= 0, ``epsilon`` and ``clip_obs`` > 0, the flags true or false."""
        data = strict_json(text, "the statistics")
        if not isinstance(data, dict) or set(data) != set(cls.__dataclass_fields__):
            raise ValueError(f"fields must be {sorted(cls.__dataclass_fields__)}")

        def number(name: str, value: Any) -> float:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"field {name} must be a finite number, got {value!r}")
            return float(value)

        vectors = {}
        for name in ("obs_mean", "obs_var"):
            entries = data[name]
            if not isinstance(entries, list) or len(entries) != observation_dim:
                raise ValueError(f"field {name} must be a list of {observation_dim} numbers, got {str(entries)[:80]}")
            vectors[name] = np.array([number(f"{name}[{i}]", entry) for i, entry in enumerate(entries)], dtype=np.float64)
        if (vectors["obs_var"] < 0).any():
            raise ValueError(f"field obs_var[{int(np.flatnonzero(vectors['obs_var'] < 0)[0])}] is negative")
        scalars = ("obs_count", "ret_mean", "ret_var", "ret_count", "clip_obs", "clip_reward", "epsilon", "gamma")
        numbers = {k: number(k, data[k]) for k in scalars}
        for name in ("epsilon", "clip_obs"):
            if numbers[name] <= 0:
                raise ValueError(f"field {name} must be > 0, got {numbers[name]!r}")
        flags = {}
        for name in ("norm_obs", "norm_reward"):
            if not isinstance(data[name], bool):
                raise ValueError(f"field {name} must be true or false, got {data[name]!r}")
            flags[name] = data[name]
        return cls(vectors["obs_mean"], vectors["obs_var"], **flags, **numbers)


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
        return self._policy_with(self.tensors(POLICY, device), POLICY, device)

    def snapshots(self, policy: Any, device: str = "cpu", observation_dim: int = OBS_DIM) -> list[tuple[Any, Normalization | None]]:
        """A snapshot ensemble's earlier members (card field ``snapshots``), each (its policy, as :meth:`policy`, and
        its observation statistics); [] for a model without. ``policy``: the model's own, from :meth:`policy`, whose
        weights each member's acting weights complete. ModelFileError unless the card's ``snapshots.steps``, the
        policies of ``snapshots.pt`` and the statistics of ``snapshots_normalization.json`` are as many."""
        if "snapshots" not in self.card:
            return []
        steps = self.card["snapshots"].get("steps") if isinstance(self.card["snapshots"], dict) else None
        if not isinstance(steps, list) or not steps or not {SNAPSHOTS, SNAPSHOT_NORMALIZATION} <= set(self.card["files"]):
            raise ModelFileError(f"{self.directory}: card field 'snapshots' must hold the members' 'steps', and the card's files "
                                 f"{SNAPSHOTS} and {SNAPSHOT_NORMALIZATION}")  # fmt: skip
        weights = self.tensors(SNAPSHOTS, device)
        own = policy.state_dict()
        try:
            statistics = strict_json((self.directory / SNAPSHOT_NORMALIZATION).read_text(encoding="utf-8"), SNAPSHOT_NORMALIZATION)
            if not isinstance(statistics, list):
                raise ValueError("not a list")
            normalizations = [None if entry is None else Normalization.from_json(json.dumps(entry), observation_dim)
                              for entry in statistics]  # fmt: skip
        except (ValueError, TypeError, KeyError, UnicodeDecodeError) as error:
            raise ModelFileError(f"{self.directory / SNAPSHOT_NORMALIZATION}: not a list of valid statistics ({error})") from None
        if not isinstance(weights, list) or not len(weights) == len(normalizations) == len(steps):
            raise ModelFileError(f"{self.directory}: {SNAPSHOTS}, {SNAPSHOT_NORMALIZATION} and card field 'snapshots.steps' must "
                                 f"hold as many members ({len(steps)} steps)")  # fmt: skip
        acting = set(acting_weights(own))
        if not all(isinstance(state, dict) and set(state) == acting for state in weights):
            raise ModelFileError(f"{self.directory / SNAPSHOTS}: each member must hold exactly the acting weights of {POLICY} "
                                 f"({', '.join(sorted(acting))[:200]})")  # fmt: skip
        return [(self._policy_with({**own, **state}, f"{SNAPSHOTS}[{i}]", device), normalizations[i]) for i, state in enumerate(weights)]

    def refuse_snapshots(self, purpose: str) -> None:
        """ModelFileError when the model is a snapshot ensemble, which acts as its members' mean and so cannot ``purpose``
        as one policy would (be resumed, trained from, exported to SB3)."""
        if "snapshots" in self.card:
            raise ModelFileError(f"{self.directory} is a snapshot ensemble (policies acting by their mean action): it cannot "
                                 f"{purpose}; use one of its run's checkpoints")  # fmt: skip

    def _policy_with(self, state: Any, where: str, device: str) -> Any:
        """The card's policy with the weights ``state`` (a ``state_dict`` of the file entry ``where``), in eval mode."""
        description = self.card["policy"]
        if not isinstance(description, dict) or not isinstance(description.get("arguments", {}), dict):
            raise ModelFileError(f"{self.directory}: card field 'policy' must be an object with a class and arguments")
        policy_class = known_class(description.get("class"), POLICIES, "card field 'policy.class'")
        arguments = _unplain(description.get("arguments", {}), "policy")
        try:
            policy = policy_class(lr_schedule=lambda _: 0.0, **arguments)
            policy.load_state_dict(state)
        except ModelFileError:
            raise
        except (TypeError, ValueError, RuntimeError, KeyError, AttributeError) as error:
            reason = " ".join(f"{type(error).__name__}: {error}".split())[:300]
            raise ModelFileError(f"{self.directory}: the policy cannot be rebuilt from its card ({reason})") from None
        import torch

        if not all(bool(torch.isfinite(tensor).all()) for tensor in policy.state_dict().values() if tensor.is_floating_point()):
            raise ModelFileError(f"{self.directory / where} holds NaN or infinite weights; refused")
        policy.set_training_mode(False)
        return policy.to(device)

    def optimizer_state(self) -> dict[str, Any]:
        if OPTIMIZER not in self.card["files"]:
            raise ModelFileError(f"{self.directory} holds no optimizer state ({OPTIMIZER}): it cannot be resumed")
        return self.tensors(OPTIMIZER)

    def replay_buffer(self) -> dict[str, np.ndarray] | None:
        """The stored replay buffer's arrays, None when the model holds none."""
        return self.arrays(REPLAY_BUFFER)

    def sbx_state(self) -> dict[str, np.ndarray]:
        """An SBX model's training state (:func:`wmr_train.sbx_backend.state_arrays`)."""
        state = self.arrays(SBX_STATE)
        if state is None:
            raise ModelFileError(f"{self.directory} holds no SBX training state ({SBX_STATE}): it cannot be resumed with --backend sbx")
        return state

    def arrays(self, name: str) -> dict[str, np.ndarray] | None:
        """An array file of the model (``replay_buffer.npz``, ``sbx_state.npz``; no pickle: ``allow_pickle=False``), None
        when the model holds none."""
        if name not in self.card["files"]:
            return None
        try:
            with np.load(self.directory / name, allow_pickle=False) as arrays:
                return {key: arrays[key] for key in arrays.files}
        except (OSError, ValueError, zipfile.BadZipFile) as error:
            raise ModelFileError(f"{self.directory / name} is not a plain array file ({type(error).__name__}); refused") from None

    def normalization(self, observation_dim: int = OBS_DIM) -> Normalization | None:
        """The observation statistics, of ``observation_dim`` entries (the policy's input: more than
        the env's when the action map adds the base agent's command, ``wmr_train.action_map``)."""
        if NORMALIZATION not in self.card["files"]:
            return None
        try:
            return Normalization.from_json((self.directory / NORMALIZATION).read_text(encoding="utf-8"), observation_dim)
        except (ValueError, TypeError, KeyError, UnicodeDecodeError) as error:
            raise ModelFileError(f"{self.directory / NORMALIZATION}: not valid statistics ({error})") from None


CHECKPOINT_FOLDER = re.compile(r"^(?P<prefix>[a-z0-9]+)_(?P<steps>\d+)_steps$")
"""A checkpoint's folder in a run: ``checkpoints/<prefix>_<N>_steps`` (:class:`wmr_train.callbacks.Checkpoints`; the
prefix is the run's selected folder, :data:`SELECTED_FOLDERS`)."""


def run_checkpoints(run: str | Path, prefix: str | None = None) -> list[tuple[int, Path]]:
    """(N, folder) of each checkpoint of the ``wmr train`` run ``run`` (:data:`CHECKPOINT_FOLDER`; only ``prefix``'s where
    given), by N; [] for a run without."""
    folder = Path(run) / "checkpoints"
    found = [(int(match["steps"]), path) for path in (folder.iterdir() if folder.is_dir() else [])
             if (match := CHECKPOINT_FOLDER.match(path.name)) and path.is_dir() and prefix in (None, match["prefix"])]  # fmt: skip
    return sorted(found)


ACTOR_PREFIX = "actor."


def acting_weights(state: dict[str, Any]) -> dict[str, Any]:
    """The entries of a policy's ``state_dict`` its deterministic action depends on: an off-policy policy's actor
    (``actor.*``: SAC, TD3, TQC, CrossQ, whose critics and targets do not act), else the whole ``state_dict``."""
    actor = {name: tensor for name, tensor in state.items() if name.startswith(ACTOR_PREFIX)}
    return actor or dict(state)


def refuse_pickled(path: Path) -> None:
    """ModelFileError naming ``wmr import-model`` when ``path`` is an SB3 zip or a pickle, not a model directory."""
    if path.is_file() and (zipfile.is_zipfile(path) or path.suffix in (".pkl", ".pickle", ".zip")):
        raise ModelFileError(
            f"{path} is an SB3 zip or a pickle, whose loading runs any code it holds; wmr-gym loads only model directories "
            f"holding data. If you trust the file, convert it: `wmr import-model {path} OUT_DIR --trusted`")


def read_model(directory: str | Path) -> StoredModel:
    """The model at ``directory``: its card's digest matching ``card.sha256``, the card parsed strictly and
    checked (:func:`wmr_train.card.check_card`), the directory holding exactly the files the card lists
    and every file's SHA-256 matching the card, all before anything else is read; ModelFileError otherwise."""
    directory = Path(directory)
    refuse_pickled(directory)
    card_file = directory / CARD
    if directory.is_symlink() or card_file.is_symlink():
        raise ModelFileError(f"{directory}: the model directory or its card is a symbolic link; refused (copy the model itself)")
    if not card_file.is_file():
        raise ModelFileError(f"{directory} is not a model directory: {card_file} is missing (train one with `wmr train`, "
                             f"or convert an SB3 model with `wmr import-model`)")  # fmt: skip
    card = _sealed_card(directory, require_digest=True)
    _check_files(directory, card)
    algorithm_class(card["algorithm"])
    check_card(card, str(directory))
    return StoredModel(directory, card)


def _sealed_card(directory: Path, require_digest: bool) -> dict[str, Any]:
    """The card of ``directory``, its digest checked against ``card.sha256`` (unless absent and not required), parsed strictly."""
    card_file, digest_file = directory / CARD, directory / CARD_DIGEST
    try:
        if digest_file.is_symlink():
            raise ModelFileError(f"{digest_file} is a symbolic link; refused")
        if digest_file.is_file():
            if digest_file.read_text(encoding="ascii", errors="replace") != digest_line(card_file):
                raise ModelFileError(f"{card_file} does not match the SHA-256 in {digest_file}: the card was changed or damaged; refused")
        elif require_digest:
            raise ModelFileError(f"{directory} has no {CARD_DIGEST} (the card's digest): a model written before digests existed; "
                                 f"seal it, after checking it is yours, with `wmr import-model {directory} NEW_DIR`")  # fmt: skip
        card = strict_json(card_file.read_text(encoding="utf-8"), f"model card {card_file}")
    except (OSError, UnicodeDecodeError, ValueError) as error:
        if isinstance(error, ModelFileError):
            raise
        raise ModelFileError(f"model card {card_file} is unreadable ({error})") from None
    if not isinstance(card, dict) or card.get("format") != FORMAT:
        raise ModelFileError(f"model card {card_file} is not of format {FORMAT!r}; convert the model with `wmr import-model`")
    for key in ("algorithm", "policy", "action_map", "files"):
        if key not in card:
            raise ModelFileError(f"model card {card_file} lacks {key!r}")
    return card


def _check_files(directory: Path, card: dict[str, Any]) -> None:
    """ModelFileError unless ``directory`` holds exactly the card, its digest and the card's listed files, each matching its SHA-256."""
    card_file = directory / CARD
    files = card["files"]
    if not isinstance(files, dict) or POLICY not in files or not all(isinstance(h, str) for h in files.values()):
        raise ModelFileError(f"model card {card_file} must list its files with their SHA-256, {POLICY} among them")
    unexpected = [name for name in files if name not in DATA_FILES]
    if unexpected:
        raise ModelFileError(f"model card {card_file} names an unexpected file {unexpected[0][:80]!r}")
    try:
        present = plain_files(directory, "model directory")
    except ValueError as error:
        raise ModelFileError(str(error)) from None
    unlisted = [name for name in present if name not in (CARD, CARD_DIGEST, *files)]
    if unlisted:
        raise ModelFileError(f"{directory / unlisted[0]} is not listed in the card's 'files'; refused (a model holds only the files "
                             f"its card lists and hashes)")  # fmt: skip
    for name, expected in files.items():
        path = directory / name
        if name not in present:
            raise ModelFileError(f"{path} is missing; the model is incomplete (its card's 'files' lists it)")
        if sha256(path) != expected:
            raise ModelFileError(f"{path} does not match the SHA-256 in {card_file}: the file was changed or damaged; refused")
    normalize = card.get("hyperparameters", {}).get("normalize") if isinstance(card.get("hyperparameters"), dict) else None
    if normalize not in (None, False) and NORMALIZATION not in files:
        raise ModelFileError(f"model card {card_file}: hyperparameter 'normalize' is {normalize!r} but the card's 'files' lacks "
                             f"{NORMALIZATION}: the policy would read unnormalized observations; refused")  # fmt: skip


def is_model_directory(path: str | Path) -> bool:
    """Whether ``path`` is a model directory of this format (card, digest if any, exactly its listed files, hashes
    matching), whichever environment it was made for: what ``wmr import-model`` may replace."""
    try:
        _check_files(Path(path), _sealed_card(Path(path), require_digest=False))
    except (ModelFileError, OSError):
        return False
    return True


def seal_model(source: str | Path, out: str | Path) -> Path:
    """Copy the model ``source`` written before card digests (every other check passing) to ``out`` byte for byte,
    with its card's digest ``card.sha256`` added; returns ``out``."""
    source = Path(source)
    card = _sealed_card(source, require_digest=False)
    _check_files(source, card)
    algorithm_class(card["algorithm"])
    check_card(card, str(source))
    stored = StoredModel(source, card)  # everything is loaded once (tensors, statistics) before the card is vouched for
    policy = stored.policy()
    stored.normalization(int(policy.observation_space.shape[0]))
    if OPTIMIZER in card["files"]:
        stored.optimizer_state()

    def write(temporary: Path) -> None:
        for name in (CARD, *card["files"]):
            shutil.copyfile(source / name, temporary / name)
        (temporary / CARD_DIGEST).write_text(digest_line(temporary / CARD), encoding="ascii")

    replace_directory_atomically(out, write)
    read_model(out)
    return Path(out)


def write_model(directory: str | Path, card: dict[str, Any], policy: Any, optimizer: dict[str, Any] | None = None,
                normalization: Normalization | None = None, algorithm: str = "PPO",
                replay_buffer: dict[str, np.ndarray] | None = None, sbx_state: dict[str, np.ndarray] | None = None) -> Path:  # fmt: skip
    """Store a policy (an SB3 BasePolicy), optionally its optimizer state (:func:`optimizer_state`), statistics,
    replay buffer's arrays and SBX training state, with ``card`` completed by the format, algorithm, policy description
    and file hashes; the directory is replaced whole. Returns the directory."""
    import torch

    algorithm_class(algorithm)

    def write(temporary: Path) -> None:
        torch.save(policy.state_dict(), temporary / POLICY)
        if optimizer is not None:
            torch.save(optimizer, temporary / OPTIMIZER)
        if normalization is not None:
            (temporary / NORMALIZATION).write_text(normalization.to_json())
        for name, arrays in ((REPLAY_BUFFER, replay_buffer), (SBX_STATE, sbx_state)):
            if arrays is not None:
                with open(temporary / name, "wb") as file:
                    np.savez(file, **arrays)
        files = {path.name: sha256(path) for path in sorted(temporary.iterdir())}
        document = {**card, "format": FORMAT, "algorithm": algorithm, "policy": policy_description(policy), "files": files}
        (temporary / CARD).write_text(json.dumps(document, indent=2, allow_nan=False, default=str) + "\n")
        (temporary / CARD_DIGEST).write_text(digest_line(temporary / CARD), encoding="ascii")

    return replace_directory_atomically(directory, write)


def optimizer_state(model: Any) -> dict[str, Any] | None:
    """An SB3 algorithm's optimizer state as tensors and containers: the policy's one optimizer's ``state_dict`` (PPO,
    A2C: the format of every model stored before off-policy training), or for an actor-critic with separate optimizers
    (SAC, TD3, TQC, CrossQ) the dict ``actor``, ``critic`` and, where the entropy coefficient is learned, ``ent_coef``
    (its optimizer) and ``log_ent_coef`` (its tensor); None for a policy without an optimizer."""
    policy = model.policy
    if getattr(policy, "optimizer", None) is not None:
        return policy.optimizer.state_dict()
    actor, critic = getattr(policy, "actor", None), getattr(policy, "critic", None)
    if actor is None or critic is None:
        return None
    state = {"actor": actor.optimizer.state_dict(), "critic": critic.optimizer.state_dict()}
    if getattr(model, "ent_coef_optimizer", None) is not None:
        state.update(ent_coef=model.ent_coef_optimizer.state_dict(), log_ent_coef=model.log_ent_coef.detach().clone())
    return state


def load_optimizer_state(model: Any, state: dict[str, Any]) -> None:
    """Put :func:`optimizer_state`'s ``state`` back into ``model`` (built with the same algorithm and network)."""
    policy = model.policy
    if getattr(policy, "optimizer", None) is not None:
        policy.optimizer.load_state_dict(state)
        return
    policy.actor.optimizer.load_state_dict(state["actor"])
    policy.critic.optimizer.load_state_dict(state["critic"])
    if getattr(model, "ent_coef_optimizer", None) is not None:
        import torch

        with torch.no_grad():
            model.log_ent_coef.copy_(state["log_ent_coef"])
        model.ent_coef_optimizer.load_state_dict(state["ent_coef"])


REPLAY_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
"""The arrays of SB3's ``ReplayBuffer`` a stored buffer holds, with ``position`` and ``full``."""


def replay_arrays(model: Any) -> dict[str, np.ndarray] | None:
    """An off-policy algorithm's replay buffer as arrays (the part filled so far), None for an on-policy one."""
    buffer = getattr(model, "replay_buffer", None)
    if buffer is None:
        return None
    size = buffer.buffer_size if buffer.full else buffer.pos
    arrays = {name: getattr(buffer, name)[:size] for name in REPLAY_FIELDS}
    return {**arrays, "position": np.array(buffer.pos), "full": np.array(buffer.full)}


def load_replay_arrays(model: Any, arrays: dict[str, np.ndarray]) -> None:
    """Fill ``model``'s replay buffer (the same size and number of envs) from :func:`replay_arrays`' ``arrays``."""
    buffer = model.replay_buffer
    try:
        for name in REPLAY_FIELDS:
            stored = arrays[name]
            target = getattr(buffer, name)
            if stored.shape[1:] != target.shape[1:] or len(stored) > len(target):
                raise ValueError(f"{name} of shape {stored.shape} does not fit the buffer's {target.shape}")
            target[: len(stored)] = stored
        buffer.pos, buffer.full = int(arrays["position"]), bool(arrays["full"])
    except (KeyError, ValueError, TypeError) as error:
        raise ModelFileError(f"the stored replay buffer does not fit this run's ({error}); resume with the same buffer_size and "
                             f"n_envs") from None


def save_model(model: Any, directory: str | Path, card: dict[str, Any], with_buffer: bool = False) -> Path:
    """Store an SB3 algorithm's policy, optimizer state, VecNormalize statistics (if it trains on one) and, when
    ``with_buffer``, an off-policy algorithm's replay buffer (what a resumed run continues with). An SBX algorithm's
    policy is stored as SB3's torch policy, its optimizer state as its whole training state (:mod:`wmr_train.sbx_backend`)."""
    statistics = model.get_vec_normalize_env()
    steps = {"num_timesteps": int(model.num_timesteps), "n_updates": int(getattr(model, "_n_updates", 0))}
    if sbx_backend.is_sbx(model):
        policy, optimizer, sbx_state = sbx_backend.torch_policy(model), None, sbx_backend.state_arrays(model)
    else:
        policy, optimizer, sbx_state = model.policy, optimizer_state(model), None
    return write_model(directory, {**card, **steps}, policy, optimizer, None if statistics is None else Normalization.of(statistics),
                       type(model).__name__, replay_arrays(model) if with_buffer else None, sbx_state)  # fmt: skip


def rewrite_card(model: StoredModel, into: str | Path | None = None, **fields: Any) -> None:
    """Update fields of a stored model's card (the files and their hashes stay as they are), in its own directory or
    in a copy of it at ``into``; the directory is replaced whole, so the card and its digest change together."""
    text = json.dumps({**model.card, **fields}, indent=2, allow_nan=False, default=str) + "\n"

    def write(temporary: Path) -> None:
        for name in model.card["files"]:
            shutil.copyfile(model.directory / name, temporary / name)
        (temporary / CARD).write_text(text)
        (temporary / CARD_DIGEST).write_text(digest_line(temporary / CARD), encoding="ascii")

    replace_directory_atomically(model.directory if into is None else into, write)
