"""A trained model's files and its card: what made it, and what it expects of the environment.

A model is three files side by side: ``<name>.zip`` (the SB3 PPO), ``<name>_vecnormalize.pkl``
(the observation statistics it was trained with) and ``<name>.json`` (the card). The card records
the exact command, seed, total steps, wall time, library versions and git commit, and a fingerprint:
a SHA-256 of the environment configuration the model was trained on (every ``WMRConfig`` field,
recomputed by the current code from the card's env kwargs, so a changed default or a new field
changes it) and of the observation layout (the ``Obs`` names in index order). A policy reads its
observation by position, so a model whose fingerprint differs from the current code's must be
retrained, not run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import platform
import re
from pathlib import Path
from typing import Any

from wmr_gym.atomic import replace_atomically
from wmr_gym.observation import Obs
from wmr_gym.scenarios import WMRConfig

CARD_VERSION = 1
LIBRARIES = ("numpy", "torch", "stable_baselines3", "gymnasium", "yaml")
_CHECKPOINT = re.compile(r"^(?P<prefix>.*)_(?P<steps>\d+)_steps$")


class ModelFileError(ValueError):
    """A model, its statistics or its card is missing, unreadable, or made for another environment."""


def statistics_path(model_path: str | Path) -> Path:
    """The VecNormalize file of a model: ``<name>_vecnormalize.pkl``, or SB3's CheckpointCallback
    name ``<prefix>_vecnormalize_<N>_steps.pkl`` for its checkpoint ``<prefix>_<N>_steps.zip``."""
    model_path = Path(model_path)
    stem = model_path.name.removesuffix(".zip")
    checkpoint = _CHECKPOINT.match(stem)
    if checkpoint:
        return model_path.with_name(f"{checkpoint['prefix']}_vecnormalize_{checkpoint['steps']}_steps.pkl")
    return model_path.with_name(f"{stem}_vecnormalize.pkl")


def card_path(model_path: str | Path) -> Path:
    model_path = Path(model_path)
    return model_path.with_name(model_path.name.removesuffix(".zip") + ".json")


def layout() -> list[str]:
    """The observation layout: ``Obs`` names in index order."""
    return [entry.name for entry in sorted(Obs, key=int)]


def fingerprint(env_kwargs: dict[str, Any]) -> str:
    """SHA-256 of the full env configuration that ``env_kwargs`` gives and of the observation layout."""
    config = dataclasses.asdict(WMRConfig.from_kwargs(**dict(env_kwargs)))
    text = json.dumps({"config": config, "observation": layout()}, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def library_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in LIBRARIES:
        module = __import__(name)
        versions[name] = getattr(module, "__version__", "unknown")
    return versions




def write_card(model_path: str | Path, card: dict[str, Any]) -> None:
    text = json.dumps({"card_version": CARD_VERSION, **card}, indent=2, sort_keys=False, default=repr) + "\n"
    replace_atomically(card_path(model_path), lambda temporary: temporary.write_text(text))


def read_card(model_path: str | Path) -> dict[str, Any]:
    """The card of a model, checked against the current code; ModelFileError otherwise."""
    path = card_path(model_path)
    try:
        card = json.loads(path.read_text())
    except FileNotFoundError:
        raise ModelFileError(f"model card {path} is missing: every model needs its card (train it with `wmr train`)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ModelFileError(f"model card {path} is unreadable ({error}); retrain with `wmr train`") from None
    if not isinstance(card, dict) or not {"fingerprint", "env_kwargs"} <= set(card):
        raise ModelFileError(f"model card {path} lacks fingerprint/env_kwargs; retrain with `wmr train`")
    try:
        current = fingerprint(card["env_kwargs"])
    except ValueError as error:
        raise ModelFileError(f"model {model_path} was trained with env kwargs the current env refuses ({error}); retrain it") from None
    if card["fingerprint"] != current:
        raise ModelFileError(
            f"model {model_path} was trained for another environment configuration or observation layout "
            f"(fingerprint {card['fingerprint'][:12]}, current code {current[:12]}): its policy would read the wrong inputs. "
            f"Retrain it: {card.get('command', 'wmr train')}"
        )
    return card
