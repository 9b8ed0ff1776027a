"""The hyperparameter file, read with rl-baselines3-zoo's conventions (one source of truth).

``train/ppo.yml`` maps the env id to rl-zoo3's keys, so ``python -m rl_zoo3.train --algo ppo
--env WMRSlip-v0 --gym-packages wmr_gym --conf-file train/ppo.yml`` and ``wmr train`` read the same
entry. The keys, as rl-zoo3 2.x interprets them (``ExperimentManager._preprocess_hyperparams``):

- ``n_envs`` (default 1), ``n_timesteps``: environments and training steps.
- ``normalize``: ``true``, a dict, or a string of Python such as ``"dict(norm_obs=True,
  norm_reward=True)"``: ``VecNormalize`` keyword arguments, with ``gamma`` taken from the PPO
  ``gamma``; the evaluation env never normalizes rewards nor updates the statistics.
- ``env_wrapper``: a dotted class name, or a list of names or one-key dicts ``{name: kwargs}``; only the
  wrappers of :data:`wmr_train.card.ENV_WRAPPERS` (this project's), by exact name: no module a YAML names
  is imported.
- ``env_kwargs``: keyword arguments of ``gymnasium.make``.
- ``policy_kwargs``: a dict or a string of Python (``dict(...)``, ``nn.Tanh`` available).

The strings of ``normalize`` and ``policy_kwargs`` are Python for rl-zoo3, which ``eval``s them; here
they are parsed, never evaluated (:func:`literal`): literals, lists, tuples, ``{...}``, ``dict(key=value,
...)`` and the activations ``nn.<Name>`` of :data:`wmr_train.card.ACTIVATIONS`; any other name, call,
attribute or operator is refused naming the key, so a YAML file cannot run code.
- ``learning_rate``, ``clip_range``: a number (constant) or ``"lin_<x>"`` (linear decay from x to 0).
- ``noise_type`` (``normal`` or ``ornstein-uhlenbeck``) and ``noise_std``: the off-policy algorithms' exploration
  noise on each of the two actions, as rl-zoo3 builds it (``action_noise``).
- ``train_freq``: an integer or a list ``[n, "step" | "episode"]`` (passed on as a tuple).
- everything else: keyword arguments of the algorithm (``stable_baselines3.PPO``, ``SAC``, ``TD3``;
  ``sb3_contrib.TQC``, ``CrossQ``), which refuses any it does not take.

Keys rl-zoo3 knows but this project does not use (frame stacking, callbacks, vec-env wrappers,
noise) are refused with a ValueError, so a YAML that trains differently under the two commands
cannot exist unnoticed.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from stable_baselines3.common.utils import LinearSchedule

from wmr_train.card import ACTIVATIONS, ENV_WRAPPERS, known_class

DEFAULT_FILE = Path(__file__).with_name("ppo.yml")
UNSUPPORTED = ("frame_stack", "callback", "vec_env_wrapper", "monitor_kwargs", "replay_buffer_class")
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")
SCHEDULED = ("learning_rate", "clip_range")
POLICIES = ("MlpPolicy",)
"""Policies a YAML may name: an MLP on the observation vector."""
MAX_N_ENVS, MAX_TIMESTEPS = 1024, 10**10


@dataclass
class Hyperparameters:
    """One YAML entry, interpreted: what to build besides the algorithm's ``(**algorithm_kwargs)`` arguments."""

    n_envs: int
    n_timesteps: int
    normalize_kwargs: dict[str, Any] | None
    wrappers: list[tuple[type, dict[str, Any]]]
    env_kwargs: dict[str, Any]
    algorithm_kwargs: dict[str, Any] = field(default_factory=dict)
    raw: dict[str, Any] = field(default_factory=dict)


def conf_file(algo: str) -> Path:
    """The shipped hyperparameter file of ``wmr train --algo algo``: ``train/<algo>.yml``, PPO's for its variants."""
    return DEFAULT_FILE if algo in ("ppo", "caps-ppo", "bc-ppo") else DEFAULT_FILE.with_name(f"{algo}.yml")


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
    for name, value, most in (("n_envs", n_envs, MAX_N_ENVS), ("n_timesteps", n_timesteps, MAX_TIMESTEPS)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 1 <= value <= most or int(value) != value:
            raise ValueError(f"hyperparameter {name} must be an integer in [1, {most}], got {value!r}")
    normalize_kwargs = _normalize_kwargs(entry.pop("normalize", False), entry.get("gamma"))
    wrappers = _wrappers(entry.pop("env_wrapper", None))
    env_kwargs = entry.pop("env_kwargs", None) or {}
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"hyperparameter env_kwargs must be a mapping, got {env_kwargs!r}")
    if isinstance(entry.get("policy_kwargs"), str):
        entry["policy_kwargs"] = literal("policy_kwargs", entry["policy_kwargs"])
    if "policy_kwargs" in entry and not isinstance(entry["policy_kwargs"], dict):
        raise ValueError(f"hyperparameter policy_kwargs must be a mapping or a dict(...) string, got {entry['policy_kwargs']!r}")
    if entry.setdefault("policy", "MlpPolicy") not in POLICIES:
        raise ValueError(f"hyperparameter policy must be one of {', '.join(POLICIES)}, got {entry['policy']!r}")
    for name in SCHEDULED:
        if name in entry:
            entry[name] = _schedule(name, entry[name])
    if "noise_type" in entry or "noise_std" in entry:
        entry["action_noise"] = _noise(entry.pop("noise_type", None), entry.pop("noise_std", None))
    if isinstance(entry.get("train_freq"), list):
        entry["train_freq"] = tuple(entry["train_freq"])
    return Hyperparameters(int(n_envs), int(n_timesteps), normalize_kwargs, wrappers, env_kwargs, entry, raw)


def _noise(kind: Any, std: Any) -> Any:
    """rl-zoo3's exploration noise on the two actions: ``noise_type`` with its ``noise_std``."""
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    if kind not in NOISE_TYPES:
        raise ValueError(f"hyperparameter noise_type must be one of {', '.join(NOISE_TYPES)} (with noise_std), got {kind!r}")
    if isinstance(std, bool) or not isinstance(std, (int, float)) or not 0 < std < float("inf"):
        raise ValueError(f"hyperparameter noise_std must be a positive number (with noise_type), got {std!r}")
    import numpy as np

    noise = NormalActionNoise if kind == "normal" else OrnsteinUhlenbeckActionNoise
    return noise(mean=np.zeros(2), sigma=float(std) * np.ones(2))


def _normalize_kwargs(value: Any, gamma: float | None) -> dict[str, Any] | None:
    if value is False or value is None:
        return None
    if value is True:
        kwargs: dict[str, Any] = {}
    elif isinstance(value, str):
        kwargs = literal("normalize", value)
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
        wrapper = known_class(name, ENV_WRAPPERS, "hyperparameter env_wrapper", ValueError)
        if kwargs is not None and not isinstance(kwargs, dict):
            raise ValueError(f"hyperparameter env_wrapper {name}: its arguments must be a mapping, got {kwargs!r}")
        wrappers.append((wrapper, dict(kwargs or {})))
    return wrappers


MAX_EXPRESSION = 2000
"""Longest ``normalize`` / ``policy_kwargs`` string parsed."""


def literal(name: str, text: str) -> Any:
    """The value of the Python expression ``text`` of hyperparameter ``name``, parsed without evaluation:
    numbers, strings, True/False/None, lists, tuples, ``{...}``, ``dict(key=value, ...)`` and ``nn.<activation>``
    (:data:`wmr_train.card.ACTIVATIONS`). Anything else raises ValueError naming ``name``."""
    if len(text) > MAX_EXPRESSION:
        raise ValueError(f"hyperparameter {name}: longer than {MAX_EXPRESSION} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise ValueError(f"hyperparameter {name}: {text[:80]!r} is not a Python expression") from None

    def value(node: ast.AST, depth: int = 0) -> Any:
        if depth > 16:
            raise ValueError("nested too deeply")
        if isinstance(node, ast.Constant) and (node.value is None or isinstance(node.value, (bool, int, float, str))):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)) and isinstance(node.operand, ast.Constant) \
                and type(node.operand.value) in (int, float):  # fmt: skip
            return -node.operand.value if isinstance(node.op, ast.USub) else node.operand.value
        if isinstance(node, (ast.List, ast.Tuple)):
            items = [value(item, depth + 1) for item in node.elts]
            return items if isinstance(node, ast.List) else tuple(items)
        if isinstance(node, ast.Dict) and all(key is not None for key in node.keys):
            return {value(key, depth + 1): value(item, depth + 1) for key, item in zip(node.keys, node.values, strict=True)}
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args \
                and all(keyword.arg is not None for keyword in node.keywords):  # fmt: skip
            return {keyword.arg: value(keyword.value, depth + 1) for keyword in node.keywords}
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "nn":
            qualified = f"torch.nn.modules.activation.{node.attr}"
            return known_class(qualified, ACTIVATIONS, f"hyperparameter {name}: nn.{node.attr}", ValueError)
        raise ValueError(f"{ast.unparse(node)[:60]!r} is not a literal, dict(...) or nn.<activation>")

    try:
        return value(tree.body)
    except ValueError as error:
        if str(error).startswith(f"hyperparameter {name}"):
            raise
        raise ValueError(f"hyperparameter {name}: {error}; refused (the value is parsed, never run)") from None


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
