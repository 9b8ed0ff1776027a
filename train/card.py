"""A trained model's card: what made it, and what it expects of the environment.

The card (``card.json`` of a model directory, :mod:`wmr_train.model_store`) records the exact command,
seed, total steps, wall time, library versions and git commit, and a fingerprint: a SHA-256 of the
environment configuration the model was trained on (every ``WMRConfig`` field, recomputed by the
current code from the card's env kwargs, so a changed default or a new field changes it) and of the
observation layout (the ``Obs`` names in index order). The stressors (:mod:`wmr_gym.stressors`) enter
it only when on: off, the environment is bit for bit the one before they existed
(``tests/test_default_reference.py``), so models trained before them keep their fingerprint. A policy reads its observation by position,
so a model whose fingerprint differs from the current code's must be retrained, not run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import platform
from typing import Any

from wmr_gym.observation import Obs
from wmr_gym.scenarios import WMRConfig
from wmr_gym.stressors import StressorLevels

CARD_VERSION = 2
LIBRARIES = ("numpy", "torch", "stable_baselines3", "gymnasium", "yaml")


class ModelFileError(ValueError):
    """A model, its statistics or its card is missing, unreadable, unsafe, or made for another environment."""


def layout() -> list[str]:
    """The observation layout: ``Obs`` names in index order."""
    return [entry.name for entry in sorted(Obs, key=int)]


NEUTRAL_DEFAULTS = {
    ("reward", "effort_shape"): "tanh",
    ("action_scale",): "physical",
    ("stressors",): dataclasses.asdict(StressorLevels()),  # all off
}
"""Config fields (their path in the config) added after models were shipped, at the default that
reproduces the behaviour before them: hashed only when they differ from it, so an older model keeps
its fingerprint."""
HASHED_ACTION_MAPS = ("residual", "acceleration")
"""Action map kinds (:mod:`wmr_train.action_map`) the fingerprint covers: what the policy's action and
input mean (the base agent and its gains, the bound, the command's units)."""


def fingerprint(env_kwargs: dict[str, Any], action_map: dict[str, Any] | None = None) -> str:
    """SHA-256 of the full env configuration that ``env_kwargs`` gives, of the observation layout,
    and of the action map when it is one of :data:`HASHED_ACTION_MAPS` (a residual over a base
    agent, the acceleration command)."""
    config = dataclasses.asdict(WMRConfig.from_kwargs(**dict(env_kwargs)))
    for (*groups, name), neutral in NEUTRAL_DEFAULTS.items():
        parent = config
        for group in groups:
            parent = parent[group]
        if parent[name] == neutral:
            del parent[name]
    hashed: dict[str, Any] = {"config": config, "observation": layout()}
    if isinstance(action_map, dict) and action_map.get("kind") in HASHED_ACTION_MAPS:
        hashed["action_map"] = action_map
    text = json.dumps(hashed, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def library_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in LIBRARIES:
        module = __import__(name)
        versions[name] = getattr(module, "__version__", "unknown")
    return versions


RENAMED_PACKAGES = {"train.": "wmr_train.", "baselines.": "wmr_baselines."}
"""Import names before 0.2 (the folder's name) and the installed names since (README, "Import names")."""


def current_name(qualified_name: str) -> str:
    """``qualified_name`` with a pre-0.2 package prefix (``train.shaping.X``) replaced by its installed name
    (``wmr_train.shaping.X``), so cards and YAML files written before the rename keep working."""
    for old, new in RENAMED_PACKAGES.items():
        if qualified_name.startswith(old):
            return new + qualified_name[len(old):]
    return qualified_name


def check_card(card: dict[str, Any], model: str) -> None:
    """ModelFileError unless ``card`` has env kwargs and a fingerprint that the current code recomputes."""
    if not {"fingerprint", "env_kwargs"} <= set(card) or not isinstance(card["env_kwargs"], dict):
        raise ModelFileError(f"model card of {model} lacks fingerprint/env_kwargs")
    try:
        current = fingerprint(card["env_kwargs"], card.get("action_map"))
    except (ValueError, TypeError) as error:
        raise ModelFileError(f"model {model} was trained with env kwargs the current env refuses ({error}); retrain it") from None
    if card["fingerprint"] != current:
        raise ModelFileError(
            f"model {model} was trained for another environment configuration or observation layout "
            f"(fingerprint {str(card['fingerprint'])[:12]}, current code {current[:12]}): its policy would read the wrong inputs. "
            f"Retrain it: {card.get('command', 'wmr train')}"
        )
