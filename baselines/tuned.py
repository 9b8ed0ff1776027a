"""Tuned gains: the files ``wmr tune`` writes, how they are named, and how they are checked on loading.

A tuned-gains file is plain JSON (data, never code)::

    {"format": "wmr-tuned-gains", "version": 1, "name": "fsmc-tuned", "agent": "fsmc",
     "gains": {"beta_1": ..., ...}, "objective": {"kind": "iae", "lambda": 0.0, ...},
     "result": {...}, "card": {"budget": ..., "seeds": ..., "command": ..., "versions": ...,
     "env": {"env_id": ..., "env_kwargs": {...}, "fingerprint": ...}, ...}}

Names: ``<agent>-tuned`` for the gains tuned for mean IAE, ``<agent>-tuned-lam<lambda>`` for the
point of the tuned front with objective mean(IAE + lambda P_avg) (:func:`tuned_name`); gains tuned on
``WMRSlipRealistic-v0`` (``card.env.env_id``) insert the env's tag, ``<agent>-realistic-tuned[-lam<lambda>]``
(:data:`ENV_TAGS`). The agent is a classical law or a ``-predicted`` one (its law's gains, tuned with the predictor).

Loading (:func:`read_tuned`) refuses, with a ValueError naming the field, a file of another format,
an agent that is not a classical agent of :data:`wmr_baselines.AGENTS` (or its ``-predicted`` form), a gain the agent
does not have or a value that is not a finite number, an env id without a tag (``card.env.env_id``), a name other than
its agent's, lambda's and env's, and an environment fingerprint (``card.env.fingerprint``)
other than the one the current code computes from the card's ``env_kwargs`` (over the env id's registered arguments)
(:func:`wmr_gym.fingerprint.fingerprint`: every ``WMRConfig`` field and the observation layout): gains tuned
on another environment are not the gains of this one. The shipped files live in ``baselines/tuned/``
(:data:`TUNED_DIR`), one per name.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wmr_files.data_files import read_strict_json
from wmr_gym import ENV_ID, REALISTIC_ENV_ID
from wmr_gym.validation import check_number, check_real

FORMAT, VERSION = "wmr-tuned-gains", 1
TUNED_DIR = Path(__file__).with_name("tuned")
"""The shipped tuned gains, ``<name>.json``."""
SUFFIX = "-tuned"
ENV_TAGS = {ENV_ID: "", REALISTIC_ENV_ID: "-realistic"}
"""The env ids gains are tuned on, and the tag each puts in a tuned name before :data:`SUFFIX`."""


def tuned_name(agent: str, lam: float = 0.0, env_id: str = ENV_ID) -> str:
    """``fsmc-tuned`` for lambda = 0 (mean IAE), ``fsmc-tuned-lam0.001`` for a front point; ``fsmc-realistic-tuned``
    (and ``-lam..``) for gains tuned on ``WMRSlipRealistic-v0``."""
    base = f"{agent}{ENV_TAGS[env_id]}{SUFFIX}"
    return base if lam == 0.0 else f"{base}-lam{lam:g}"


def registered_kwargs(env_id: str) -> dict[str, Any]:
    """The arguments ``env_id`` is registered with (the realistic env's stressor levels; none for WMRSlip-v0)."""
    from gymnasium.envs.registration import registry

    return dict(registry[env_id].kwargs)


@dataclass(frozen=True)
class TunedGains:
    """A checked tuned-gains file: its name, the agent it tunes, the gains, the objective's lambda,
    and the whole document (objective, result, card)."""

    name: str
    agent: str
    gains: dict[str, float]
    lam: float
    document: dict[str, Any]
    path: Path


def _field(document: dict[str, Any], dotted: str, path: Path) -> Any:
    value: Any = document
    for key in dotted.split("."):
        if not isinstance(value, dict) or key not in value:
            raise ValueError(f"tuned-gains file {path}: field {dotted!r} is missing")
        value = value[key]
    return value


def check_tuned(document: Any, path: Path) -> TunedGains:
    """The checks of :func:`read_tuned` on a parsed document."""
    from wmr_baselines import CLASSICAL, PREDICTED, gain_defaults
    from wmr_gym.fingerprint import fingerprint

    if not isinstance(document, dict):
        raise ValueError(f"tuned-gains file {path}: expected a JSON object, got {type(document).__name__}")
    if document.get("format") != FORMAT or document.get("version") != VERSION:
        raise ValueError(f"tuned-gains file {path}: field 'format'/'version' must be {FORMAT!r}/{VERSION}, "
                         f"got {document.get('format')!r}/{document.get('version')!r}")  # fmt: skip
    agent = _field(document, "agent", path)
    if agent not in CLASSICAL and agent not in PREDICTED:
        raise ValueError(f"tuned-gains file {path}: field 'agent' is {agent!r}, not a classical agent ({', '.join(CLASSICAL)}) "
                         f"nor a predicted one")  # fmt: skip
    gains = _field(document, "gains", path)
    if not isinstance(gains, dict) or not gains:
        raise ValueError(f"tuned-gains file {path}: field 'gains' must be a non-empty object")
    known = gain_defaults(agent)
    for key, value in gains.items():
        if key not in known:
            raise ValueError(f"tuned-gains file {path}: field 'gains.{key}' is not a gain of {agent!r} (its gains: {', '.join(known)})")
        check_real(f"tuned-gains file {path}: field 'gains.{key}'", value)
    lam = check_number(f"tuned-gains file {path}: field 'objective.lambda'", _field(document, "objective.lambda", path), positive=False)
    env_id = _field(document, "card.env.env_id", path)
    if env_id not in ENV_TAGS:
        raise ValueError(f"tuned-gains file {path}: field 'card.env.env_id' is {env_id!r}, not one of {', '.join(ENV_TAGS)}")
    name = _field(document, "name", path)
    if name != tuned_name(agent, float(lam), env_id):
        raise ValueError(f"tuned-gains file {path}: field 'name' is {name!r}; agent {agent!r} with lambda {lam:g} on {env_id} is "
                         f"{tuned_name(agent, float(lam), env_id)!r}")  # fmt: skip
    env_kwargs = _field(document, "card.env.env_kwargs", path)
    recorded = _field(document, "card.env.fingerprint", path)
    try:
        current = fingerprint({**registered_kwargs(env_id), **env_kwargs})
    except (TypeError, ValueError) as error:
        raise ValueError(f"tuned-gains file {path}: field 'card.env.env_kwargs' is refused by the current env ({error})") from None
    if recorded != current:
        raise ValueError(f"tuned-gains file {path}: field 'card.env.fingerprint' is {str(recorded)[:12]}..., the current env's is "
                         f"{current[:12]}...: these gains were tuned on another environment configuration; retune with "
                         f"{document.get('card', {}).get('command', 'wmr tune ' + agent)!r}")  # fmt: skip
    return TunedGains(name, agent, {key: float(value) for key, value in gains.items()}, float(lam), document, path)


def read_tuned(path: str | Path) -> TunedGains:
    """A tuned-gains file, checked (see the module docstring); ValueError naming the field otherwise."""
    path = Path(path)
    try:
        document = read_strict_json(path, "tuned-gains file")
    except FileNotFoundError:
        raise ValueError(f"tuned-gains file {path} is missing; write it with `wmr tune`") from None
    return check_tuned(document, path)


def shipped_names(directory: Path | None = None) -> list[str]:
    """The names of the tuned-gains files in ``directory`` (default :data:`TUNED_DIR`; not yet checked), sorted."""
    return sorted(path.stem for path in (TUNED_DIR if directory is None else directory).glob("*.json"))


def tuned_gains(name: str, directory: Path | None = None) -> TunedGains:
    """The tuned-gains file ``<name>.json`` of ``directory`` (default :data:`TUNED_DIR`), checked (a file whose stem is
    not its name is refused); only that file is read, so a broken file refuses its own agent and no other."""
    tuned = read_tuned((TUNED_DIR if directory is None else directory) / f"{name}.json")
    if tuned.name != name:
        raise ValueError(f"tuned-gains file {tuned.path}: field 'name' is {tuned.name!r} but the file is named {name!r}")
    return tuned


def tuned_agents(directory: Path | None = None) -> dict[str, TunedGains]:
    """Every tuned-gains file of ``directory``, checked, by name; ValueError naming the first broken file."""
    return {stem: tuned_gains(stem, directory) for stem in shipped_names(directory)}
