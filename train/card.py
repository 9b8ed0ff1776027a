"""A trained model's card: what made it, and what it expects of the environment.

The card (``card.json`` of a model directory, :mod:`wmr_train.model_store`) records the exact command,
seed, total steps, wall time, library versions and git commit, and the environment's fingerprint
(:func:`wmr_gym.fingerprint.fingerprint`, here as :func:`fingerprint`): a SHA-256 of the environment configuration the
model was trained on and of the observation layout. The stressors enter it only when on, so models trained before them
keep their fingerprint (``tests/test_default_reference.py``). A policy reads its observation by position,
so a model whose fingerprint differs from the current code's must be retrained, not run.
"""

from __future__ import annotations

import platform
from typing import Any

from wmr_gym.fingerprint import fingerprint, layout  # noqa: F401  (layout: a card records it; kept importable from here)

CARD_VERSION = 2
LIBRARIES = ("numpy", "torch", "stable_baselines3", "gymnasium", "yaml")


class ModelFileError(ValueError):
    """A model, its statistics or its card is missing, unreadable, unsafe, or made for another environment."""


def library_versions(extra: tuple[str, ...] = ()) -> dict[str, str]:
    """Python's version and those of :data:`LIBRARIES`, then of the ``extra`` libraries (an SBX run's)."""
    versions = {"python": platform.python_version()}
    for name in (*LIBRARIES, *extra):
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


POLICIES = (
    "stable_baselines3.common.policies.ActorCriticPolicy",
    "stable_baselines3.sac.policies.SACPolicy",
    "stable_baselines3.td3.policies.TD3Policy",
    "sb3_contrib.common.recurrent.policies.RecurrentActorCriticPolicy",
    "sb3_contrib.tqc.policies.TQCPolicy",
    "sb3_contrib.crossq.policies.CrossQPolicy",
)
"""Policy classes a card may name: those of :data:`wmr_train.model_store.ALGORITHMS` on a Box observation."""
ACTIVATIONS = tuple(f"torch.nn.modules.activation.{name}" for name in (
    "Tanh", "ReLU", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus", "Mish", "SELU", "CELU", "ReLU6", "Hardtanh"))
OPTIMIZERS = ("torch.optim.adam.Adam", "torch.optim.adamw.AdamW", "torch.optim.sgd.SGD", "torch.optim.rmsprop.RMSprop",
              "stable_baselines3.common.sb2_compat.rmsprop_tf_like.RMSpropTFLike")  # fmt: skip
FEATURES_EXTRACTORS = ("stable_baselines3.common.torch_layers.FlattenExtractor",)
ENV_WRAPPERS = ("wmr_train.action_scaling.RescaledAction", "wmr_train.shaping.SurvivalBonus",
                "wmr_train.action_map.ResidualAction", "wmr_train.action_map.AccelerationAction",
                "wmr_train.action_map.VelocityAction")  # fmt: skip
"""The env wrappers a YAML's ``env_wrapper`` may name (:mod:`wmr_train.hyperparams`)."""
ARGUMENT_CLASSES = (*ACTIVATIONS, *OPTIMIZERS, *FEATURES_EXTRACTORS)
"""Classes a card's policy arguments may name (``activation_fn``, ``optimizer_class``, ``features_extractor_class``)."""


def known_class(name: Any, table: tuple[str, ...], what: str, error: type[ValueError] = ModelFileError) -> type:
    """The class of the exact qualified ``name`` (pre-0.2 names too, :func:`current_name`) if it is one of ``table``;
    ``error`` naming ``what`` otherwise. No module named by ``name`` is imported: the table's entry is, and only
    once ``name`` has matched it."""
    if not isinstance(name, str) or current_name(name) not in table:
        shown = name if isinstance(name, str) and len(name) < 120 else f"{str(name)[:120]}..."
        known = ", ".join(entry.rpartition(".")[2] for entry in table)
        raise error(f"{what} {shown!r} is not one of the classes wmr-gym writes ({known}); refused")
    import importlib

    entry = table[table.index(current_name(name))]
    module, _, attribute = entry.rpartition(".")
    try:
        found = getattr(importlib.import_module(module), attribute)
    except ImportError:
        raise error(f"{what} {name!r} needs {module.partition('.')[0]}, which is not installed") from None
    except AttributeError:
        raise error(f"{what} {name!r} does not exist in the installed version of {module.partition('.')[0]}") from None
    return found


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
