"""The user's choices of agents and scenarios, checked against what exists.

Every bad choice raises :class:`~wmr_bench.usage.UsageError` with a one-line message that lists the valid choices;
the command line prints it and exits with status 2.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wmr_baselines import LEARNED
from wmr_bench.usage import UsageError, did_you_mean, one_line
from wmr_files.atomic import temporary_prefix
from wmr_gym import SCENARIOS

DEFAULT_SCENARIOS = ("paper", "nominal", "random")
PPO = "ppo"
"""Registered agents that need a shipped model (``wmr_train.agent.shipped_model_available``)."""


def split_names(text: str, option: str) -> list[str]:
    """The names of a comma-separated option value, in order, without repeats."""
    names = list(dict.fromkeys(name.strip() for name in text.split(",") if name.strip()))
    if not names:
        raise UsageError(f"{option} needs at least one name")
    return names


def registered_agents() -> tuple[str, ...]:
    """Every agent name of ``wmr_baselines.AGENTS``, in registry order, then the shipped tuned names (``wmr_baselines.tuned``),
    then the installed plug-ins' (:func:`wmr_bench.agent_spec.entry_points`) that no name before them shadows."""
    from wmr_bench.agent_spec import entry_points

    own = own_agents()
    return (*own, *(name for name in entry_points() if name not in own))


def own_agents() -> tuple[str, ...]:
    """The names this package ships: ``wmr_baselines.AGENTS`` and the shipped tuned gains."""
    import wmr_baselines
    from wmr_baselines.tuned import shipped_names

    return (*wmr_baselines.AGENTS, *shipped_names())


def agent_sources() -> dict[str, str]:
    """Every registered agent's name -> where it comes from (``wmr bench --list-agents``): built in, a tuned-gains file,
    or an entry point (its distribution and target); a plug-in named like one before it is listed as shadowed."""
    import wmr_baselines
    from wmr_baselines.tuned import TUNED_DIR, shipped_names
    from wmr_bench.agent_spec import ENTRY_POINT_GROUP, entry_points

    sources = {name: "built in" + (" (learned)" if name in LEARNED else "") for name in wmr_baselines.AGENTS}
    sources.update({name: f"tuned-gains file {TUNED_DIR / name}.json" for name in shipped_names()})
    for name, point in entry_points().items():
        where = f"entry point {ENTRY_POINT_GROUP} of {point.dist.name if point.dist else '?'} ({point.value})"
        sources[name if name not in sources else f"{name} [shadowed]"] = where
    return sources


def tuned_companions(names: Sequence[str]) -> list[str]:
    """The shipped ``<agent>-tuned`` name (gains tuned for mean IAE) of each classical agent in ``names``, in order."""
    from wmr_baselines import CLASSICAL
    from wmr_baselines.tuned import shipped_names, tuned_name

    shipped = set(shipped_names())
    return [tuned_name(name) for name in names if name in CLASSICAL and tuned_name(name) in shipped and tuned_name(name) not in names]


def training_seed(agent: Any) -> int | None:
    """A learned agent's training seed, from its model card (None for a classical agent or a card without one)."""
    seed = getattr(agent, "card", {}).get("seed")
    return seed if isinstance(seed, int) and not isinstance(seed, bool) else None


@dataclass
class Runs:
    """Several training runs of one learned agent (one stored model each, e.g. one per training seed, or your own
    agent's runs given as ``--agent NAME#SEED=...``), ranked as one agent. ``seeds``: the runs' training seeds, by
    default those of their model cards."""

    agents: list[Any]
    seeds: list[int] | None = None

    def members(self, name: str) -> list[tuple[str, int, Any]]:
        """(``name#<training seed>``, the seed, the agent) of each run; UsageError if two runs share a training seed
        (or have none)."""
        seeds = [training_seed(agent) for agent in self.agents] if self.seeds is None else list(self.seeds)
        if None in seeds or len(set(seeds)) != len(seeds):
            option = "--model" if self.seeds is None else "--agent"
            raise UsageError(f"{option} {name}=...: its runs must have distinct training seeds, got {seeds}")
        return [(f"{name}#{seed}", seed, agent) for seed, agent in zip(seeds, self.agents, strict=True)]

    def labelled(self, name: str) -> dict[str, Any]:
        """``name#<training seed>`` -> agent (:meth:`members`)."""
        return {label: agent for label, _, agent in self.members(name)}


def seeded_user_agents(user: dict[str, Any]) -> dict[str, dict[int, Any]]:
    """Your own agents given as runs, ``NAME#SEED`` -> spec: NAME -> {seed: spec} (the others are left out); UsageError
    when a NAME is given both with and without a seed."""
    runs: dict[str, dict[int, Any]] = {}
    for label, spec in user.items():
        name, mark, seed = label.partition("#")
        if mark:
            runs.setdefault(name, {})[int(seed)] = spec
    mixed = [name for name in runs if name in user]
    if mixed:
        raise UsageError(f"--agent {mixed[0]}=... and --agent {mixed[0]}#SEED=...: give every run of {mixed[0]!r} a seed, or one "
                         f"agent without")  # fmt: skip
    return runs


def model_directories(path: Path) -> list[Path]:
    """The stored models a ``--model`` path names: a model directory (``card.json`` inside), a ``wmr train`` run
    directory (its selected ``ppo/``), or a folder of run or model directories (``wmr train --seeds``: each seed's)."""
    own = _model_in(path)
    if own is not None:
        return [own]
    if path.is_dir():
        found = [model for child in sorted(path.iterdir()) if child.is_dir() and (model := _model_in(child)) is not None]
        if found:
            return found
    return [path]  # not a model: LearnedAgent says why


def _model_in(path: Path) -> Path | None:
    """``path`` if it is a model directory, else its run's selected model (``ppo/``, ``sac/``, ...: ``wmr train``'s
    ``selected_name``) if that is one, else None."""
    from wmr_train.model_store import CARD, SELECTED_FOLDERS

    return next((candidate for candidate in (path, *(path / name for name in SELECTED_FOLDERS)) if (candidate / CARD).is_file()), None)


def check_scenarios(names: Sequence[str]) -> list[str]:
    unknown = [name for name in names if name not in SCENARIOS]
    if unknown:
        raise UsageError(f"unknown scenario {unknown[0]!r}{did_you_mean(unknown[0], SCENARIOS)}; valid choices: {', '.join(SCENARIOS)}")
    return list(names)


def model_option(text: str) -> tuple[str, tuple[Path, ...]]:
    """``NAME=DIR[,DIR...]`` of ``--model``: an agent name of letters, digits, ``-``, ``_``, ``.``, and one or more
    paths (several runs of one learned agent, e.g. its training seeds; a folder of runs counts as its runs)."""
    name, separator, paths = text.partition("=")
    name = name.strip()
    directories = tuple(Path(part) for part in paths.split(",") if part.strip())
    if not separator or not name or not directories or not all(c.isalnum() or c in "-_." for c in name):
        raise argparse.ArgumentTypeError(f"expected NAME=DIR[,DIR...] (NAME of letters, digits, '-', '_', '.'), got {text!r}")
    return name, directories


def check_output_folder(path: Path, option: str = "--out") -> Path:
    """``path`` if a run can write its results there: not a file, not under a file, and writable
    (a folder can be created beside it), outside the installed packages and with names the file system takes
    (:func:`wmr_files.output_manifest.check_outside_packages`); UsageError naming ``option`` otherwise. Creates nothing."""
    from wmr_files.output_manifest import OutputFolderError, check_outside_packages

    try:
        check_outside_packages(path, option)
    except OutputFolderError as error:
        raise UsageError(str(error)) from None
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {path} is a file, not a folder")
    existing = path
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if existing != path and not existing.is_dir():
        raise UsageError(f"{option} {path} is under {existing}, which is a file")
    folder = path.parent if path.exists() else existing
    try:
        # named as the atomic writer's temporaries, so that one a kill leaves is a stale temporary the next run removes
        shutil.rmtree(tempfile.mkdtemp(prefix=temporary_prefix(path), suffix=".tmp", dir=folder))
    except OSError as error:
        raise UsageError(f"{option} {path} is not writable: cannot create a folder in {folder} ({error.strerror})") from None
    if path.exists() and not os.access(path, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {path} is not writable")
    return path


def check_result_set_folder(path: Path, option: str = "--out") -> Path:
    """``path`` if the run may replace it whole by its new result set: absent, empty, or exactly a previous
    set, as its manifest lists it (:func:`wmr_files.output_manifest.check_replaceable`; never the user's files)."""
    from wmr_files.output_manifest import OutputFolderError, check_replaceable

    check_output_folder(path, option)
    if Path.cwd().is_relative_to(path.resolve()):
        raise UsageError(f"{option} {path} holds the current folder; the set replaces its folder whole, so choose a folder of its own")
    try:
        return check_replaceable(path, option)
    except OutputFolderError as error:
        raise UsageError(str(error)) from None


def build_agents(names: Sequence[str] | None, dt: float, models: dict[str, Any] | None = None, user: dict[str, Any] | None = None,
                 env_id: str = "WMRSlip-v0") -> tuple[dict[str, Any], list[str]]:  # fmt: skip
    """Agents by name, built by ``wmr_baselines.make_agent(name, dt=dt)``, plus the learned ``models``
    (name -> stored model directory, or several: :func:`model_directories` of each; ``wmr_train.agent.LearnedAgent``,
    a :class:`Runs` of them for several), plus the ``user`` agents (name -> ``module:attr`` or ``file.py:attr`` spec, or an
    object: :func:`wmr_bench.agent_spec.user_agent`, checked on ``env_id``) and the installed plug-ins named in ``names``,
    and the notes of those skipped.

    ``names=None`` means every agent of ``wmr_baselines.AGENTS`` but the opt-in ones (``wmr_baselines.OPT_IN``); ``ppo``
    is then included only when its shipped model is present, else skipped with a note. Naming ``ppo`` explicitly without a usable model,
    a model that is missing or not a stored model directory, or a model named like a classical
    agent is a UsageError, raised before any episode runs.
    """
    import wmr_baselines
    from wmr_bench import agent_spec
    from wmr_train.card import ModelFileError  # no torch

    models = {name: [model for path in ([paths] if isinstance(paths, (str, Path)) else paths) for model in model_directories(Path(path))]
              for name, paths in (models or {}).items()}  # fmt: skip
    user = dict(user or {})
    user_runs = seeded_user_agents(user)
    user = {label: spec for label, spec in user.items() if "#" not in label} | dict.fromkeys(user_runs)  # a runs' name: built below
    valid = registered_agents()
    unknown = [name for name in (names or ()) if name not in valid and name not in models and name not in user]
    if unknown:
        hint = did_you_mean(unknown[0], [*valid, *models, *user])
        raise UsageError(f"unknown agent {unknown[0]!r}{hint}; valid choices: {', '.join([*valid, *models, *user])} "
                         f"(your own: --agent NAME=module:attr)")  # fmt: skip
    clashing = [name for name in models if name in valid and name not in LEARNED]
    if clashing:
        raise UsageError(f"--model {clashing[0]}=...: {clashing[0]!r} is a classical agent's name; choose another")
    clashing = [name for name in user if name in valid or name in models]
    if clashing:
        raise UsageError(f"--agent {clashing[0]}=...: {clashing[0]!r} is already an agent's name; choose another")
    plugins = {name: point for name, point in agent_spec.entry_points().items() if name not in own_agents()}
    chosen = list(names) if names is not None else [name for name in wmr_baselines.AGENTS if name not in wmr_baselines.OPT_IN]
    chosen += [name for name in [*models, *user] if name not in chosen]
    skipped = []
    for name in LEARNED:
        if names is None and name in chosen and name not in models and not _shipped_model_present(name):
            chosen.remove(name)
            skipped.append(f"agent {name!r}: no shipped model (train one with `wmr train`)")
    agents = {}
    for name in chosen:
        if name in user_runs:
            seeds = sorted(user_runs[name])
            agents[name] = Runs([agent_spec.user_agent(f"{name}#{seed}", user_runs[name][seed], dt, env_id) for seed in seeds], seeds)
            continue
        if name in user or name in plugins:
            target = user[name] if name in user else agent_spec.load_entry_point(name)
            source = None if name in user else f"entry point {plugins[name].value}"
            agents[name] = agent_spec.user_agent(name, target, dt, env_id, source=source)
            continue
        try:
            if name in models:
                from wmr_train.agent import LearnedAgent

                runs = [LearnedAgent(path, dt=dt, name=name) for path in models[name]]
                agents[name] = runs[0] if len(runs) == 1 else Runs(runs)
                if len(runs) > 1:
                    agents[name].labelled(name)  # distinct training seeds, checked before any episode
            else:
                agents[name] = wmr_baselines.make_agent(name, dt=dt)
        except ValueError as error:
            if not isinstance(error, ModelFileError) and name not in models:
                raise UsageError(f"agent {name!r}: {one_line(error)}") from None
            if name in models:
                where = ",".join(map(str, models[name]))
                raise UsageError(f"--model {name}={where} is not available: {one_line(error)}") from None
            others = [other for other in valid if other not in LEARNED]
            raise UsageError(f"agent {name!r} is not available ({one_line(error)}); valid choices: {', '.join(others)}") from None
    return agents, skipped


def _shipped_model_present(name: str) -> bool:
    from wmr_train.agent import shipped_model_available  # looks for files only; imports no torch

    return shipped_model_available(name)
