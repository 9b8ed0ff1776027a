"""The user's choices of agents and scenarios, checked against what exists.

Every bad choice raises :class:`UsageError` with a one-line message that lists the valid choices;
the command line prints it and exits with status 2.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from wmr_gym import SCENARIOS

DEFAULT_SCENARIOS = ("paper", "nominal", "random")
PPO = "ppo"


class UsageError(ValueError):
    """A bad command-line choice; its message is one line naming the valid choices."""


def split_names(text: str, option: str) -> list[str]:
    """The names of a comma-separated option value, in order, without repeats."""
    names = list(dict.fromkeys(name.strip() for name in text.split(",") if name.strip()))
    if not names:
        raise UsageError(f"{option} needs at least one name")
    return names


def registered_agents() -> tuple[str, ...]:
    """Every agent name of ``baselines.AGENTS``, in registry order."""
    import baselines

    return tuple(baselines.AGENTS)


def check_scenarios(names: Sequence[str]) -> list[str]:
    unknown = [name for name in names if name not in SCENARIOS]
    if unknown:
        raise UsageError(f"unknown scenario {unknown[0]!r}; valid choices: {', '.join(SCENARIOS)}")
    return list(names)


def build_agents(names: Sequence[str] | None, dt: float, ppo_model: Path | None = None) -> tuple[dict[str, Any], list[str]]:
    """Agents by name, built by ``baselines.make_agent(name, dt=dt)``, and the notes of those skipped.

    ``names=None`` means every registered agent; ``ppo`` is then included only when its model is
    present (``ppo_model``, default the shipped one: ``train.agent.shipped_model_available``), else
    skipped with a note. Naming ``ppo`` explicitly without a usable model is a UsageError.
    """
    import baselines
    from train.card import ModelFileError  # no torch

    valid = registered_agents()
    unknown = [name for name in (names or ()) if name not in valid]
    if unknown:
        raise UsageError(f"unknown agent {unknown[0]!r}; valid choices: {', '.join(valid)}")
    chosen = list(names) if names is not None else list(valid)
    skipped = []
    if names is None and PPO in chosen and not (ppo_model.is_file() if ppo_model is not None else _ppo_model_present()):
        chosen.remove(PPO)
        skipped.append(f"agent {PPO!r}: no model {'at ' + str(ppo_model) if ppo_model else 'shipped'} (train one with `wmr train`)")
    agents = {}
    for name in chosen:
        extra = {"model_path": ppo_model} if name == PPO and ppo_model is not None else {}
        try:
            agents[name] = baselines.make_agent(name, dt=dt, **extra)
        except ModelFileError as error:
            others = [other for other in valid if other != PPO]
            raise UsageError(f"agent {PPO!r} is not available ({_one_line(error)}); valid choices: {', '.join(others)}") from None
    return agents, skipped


def _ppo_model_present() -> bool:
    from train.agent import shipped_model_available  # looks for files only; imports no torch

    return shipped_model_available()


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split())
