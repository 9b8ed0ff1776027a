"""The hyperparameter file, read with rl-baselines3-zoo's conventions (one source of truth).

``train/ppo.yml`` maps the env id to rl-zoo3's keys, so ``python -m rl_zoo3.train --algo ppo
--env WMRSlip-v0 --gym-packages wmr_gym --conf-file train/ppo.yml`` and ``wmr train`` read the same
entry. The keys, as rl-zoo3 2.x interprets them (``ExperimentManager._preprocess_hyperparams``):

- ``n_envs`` (default 1), ``n_timesteps``: environments and training steps.
- ``normalize``: ``true``, a dict, or a string of Python such as ``"dict(norm_obs=True,
  norm_reward=True)"``: ``VecNormalize`` keyword arguments, with ``gamma`` taken from the PPO
  ``gamma``; the evaluation env never normalizes rewards nor updates the statistics.
- ``env_wrapper``: a dotted class name, or a list of names or one-key dicts ``{name: kwargs}``.
- ``env_kwargs``: keyword arguments of ``gymnasium.make``.
- ``policy_kwargs``: a dict or a string of Python (``dict(...)``, ``nn.Tanh`` available).
- ``learning_rate``, ``clip_range``: a number (constant) or ``"lin_<x>"`` (linear decay from x to 0).
- everything else: keyword arguments of ``stable_baselines3.PPO``.

Keys rl-zoo3 knows but this project does not use (frame stacking, callbacks, vec-env wrappers,
noise) are refused with a ValueError, so a YAML that trains differently under the two commands
cannot exist unnoticed.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from stable_baselines3.common.utils import LinearSchedule
from torch import nn

from wmr_train.card import current_name

DEFAULT_FILE = Path(__file__).with_name("ppo.yml")
UNSUPPORTED = ("frame_stack", "callback", "vec_env_wrapper", "noise_type", "noise_std", "monitor_kwargs", "replay_buffer_class")
SCHEDULED = ("learning_rate", "clip_range")


@dataclass
class Hyperparameters:
    """One YAML entry, interpreted: what to build besides the ``PPO(**ppo_kwargs)`` arguments."""

    n_envs: int
    n_timesteps: int
    normalize_kwargs: dict[str, Any] | None
    wrappers: list[tuple[type, dict[str, Any]]]
    env_kwargs: dict[str, Any]
    ppo_kwargs: dict[str, Any] = field(default_factory=dict)
    raw: dict[str, Any] = field(default_factory=dict)


def load(path: str | Path = DEFAULT_FILE, env_id: str = "WMRSlip-v0") -> Hyperparameters:
    """The entry ``env_id`` of the YAML file ``path``; ValueError naming the bad key otherwise."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ValueError(f"conf file {path}: cannot read it as YAML ({error})") from None
    if not isinstance(document, dict) or env_id not in document:
        raise ValueError(f"conf file {path}: no entry {env_id!r} (rl-zoo3 format: a mapping env id -> hyperparameters)")
    return interpret(document[env_id])


def interpret(entry: dict[str, Any]) -> Hyperparameters:
    """rl-zoo3's preprocessing of one entry (see the module docstring)."""
    if not isinstance(entry, dict):
        raise ValueError(f"hyperparameters must be a mapping, got {entry!r}")
    raw = dict(entry)
    entry = dict(entry)
    refused = sorted(set(entry) & set(UNSUPPORTED))
    if refused:
        raise ValueError(f"hyperparameter(s) {refused} are not supported by wmr train")
    n_envs = entry.pop("n_envs", 1)
    if "n_timesteps" not in entry:
        raise ValueError("hyperparameter n_timesteps is required")
    n_timesteps = entry.pop("n_timesteps")
    for name, value in (("n_envs", n_envs), ("n_timesteps", n_timesteps)):
        if not isinstance(value, (int, float)) or value < 1 or int(value) != value:
            raise ValueError(f"hyperparameter {name} must be a positive integer, got {value!r}")
    normalize_kwargs = _normalize_kwargs(entry.pop("normalize", False), entry.get("gamma"))
    wrappers = _wrappers(entry.pop("env_wrapper", None))
    env_kwargs = entry.pop("env_kwargs", None) or {}
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"hyperparameter env_kwargs must be a mapping, got {env_kwargs!r}")
    if isinstance(entry.get("policy_kwargs"), str):
        entry["policy_kwargs"] = _evaluate("policy_kwargs", entry["policy_kwargs"])
    for name in SCHEDULED:
        if name in entry:
            entry[name] = _schedule(name, entry[name])
    entry.setdefault("policy", "MlpPolicy")
    return Hyperparameters(int(n_envs), int(n_timesteps), normalize_kwargs, wrappers, env_kwargs, entry, raw)


def _normalize_kwargs(value: Any, gamma: float | None) -> dict[str, Any] | None:
    if value is False or value is None:
        return None
    if value is True:
        kwargs: dict[str, Any] = {}
    elif isinstance(value, str):
        kwargs = _evaluate("normalize", value)
    else:
        kwargs = value
    if not isinstance(kwargs, dict):
        raise ValueError(f"hyperparameter normalize must be a bool, a dict or a dict(...) string, got {value!r}")
    kwargs = dict(kwargs)
    if gamma is not None:
        kwargs["gamma"] = gamma
    return kwargs


def _wrappers(value: Any) -> list[tuple[type, dict[str, Any]]]:
    if value is None:
        return []
    wrappers = []
    for item in value if isinstance(value, list) else [value]:
        if isinstance(item, dict):
            if len(item) != 1:
                raise ValueError(f"env_wrapper entry must be a name or a one-key mapping name -> kwargs, got {item!r}")
            name, kwargs = next(iter(item.items()))
        else:
            name, kwargs = item, {}
        module, _, attribute = current_name(str(name)).rpartition(".")
        try:
            wrapper = getattr(importlib.import_module(module), attribute)
        except (ImportError, AttributeError, ValueError):
            raise ValueError(f"env_wrapper {name!r}: no such class") from None
        wrappers.append((wrapper, dict(kwargs or {})))
    return wrappers


def _evaluate(name: str, text: str) -> Any:
    """rl-zoo3 evaluates these strings as Python; here with only ``dict`` and ``nn`` in scope."""
    try:
        return eval(text, {"__builtins__": {}}, {"dict": dict, "nn": nn})  # noqa: S307 - the zoo's format
    except Exception as error:
        raise ValueError(f"hyperparameter {name}: cannot evaluate {text!r} ({error})") from None


def _schedule(name: str, value: Any) -> Any:
    if isinstance(value, str):
        kind, _, start = value.partition("_")
        try:
            initial = float(start)
        except ValueError:
            initial = None
        if kind != "lin" or initial is None:
            raise ValueError(f"hyperparameter {name} must be a number or 'lin_<initial value>', got {value!r}")
        return LinearSchedule(initial, 0.0, 1.0)
    if not isinstance(value, (int, float)):
        raise ValueError(f"hyperparameter {name} must be a number or 'lin_<initial value>', got {value!r}")
    return float(value)
