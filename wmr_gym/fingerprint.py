"""What identifies an environment: a SHA-256 of its full configuration and of the observation layout.

A trained model's card (:mod:`wmr_train.card`) and a tuned-gains file (:mod:`wmr_baselines.tuned`) record it; a policy
or gains made for a configuration whose fingerprint differs from the current code's are refused, not run. The
fingerprint hashes every ``WMRConfig`` field, recomputed by the current code from the recorded env kwargs (a changed
default or a new field changes it), and the ``Obs`` names in index order. The stressors (:mod:`wmr_gym.stressors`)
enter it only when on: off, the environment is bit for bit the one before they existed, so models trained before
them keep their fingerprint.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any

from wmr_gym.observation import Obs
from wmr_gym.scenarios import WMRConfig
from wmr_gym.stressors import StressorLevels


def layout() -> list[str]:
    """The observation layout: ``Obs`` names in index order."""
    return [entry.name for entry in sorted(Obs, key=int)]


NEUTRAL_DEFAULTS = {
    ("reward", "effort_shape"): "tanh",
    ("reward", "objective_lambda"): None,
    ("reward", "objective_horizon"): 1000,
    ("reward", "objective_error_scale"): None,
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
