"""Classical tracking controllers as policy-like agents (stable-baselines3's predictor protocol).

``make_agent(name, **gains)`` builds one by name from :data:`AGENTS`:

============== ========================================================= =================================
name           law                                                       module
============== ========================================================= =================================
fbtc           flatness-based tracking control, eq. 17-22                :mod:`wmr_baselines.fbtc`
fsmc           flatness sliding mode, boundary layer, eq. 26-38          :mod:`wmr_baselines.fsmc`
fsmc-sign      flatness sliding mode with sgn, eq. 26-37                 :mod:`wmr_baselines.fsmc`
bsmc           backstepping sliding mode on the flat outputs (J. Liu)    :mod:`wmr_baselines.bsmc`
bsmc-kinematic backstepping sliding mode in robot-frame errors (J. Liu)  :mod:`wmr_baselines.bsmc_kinematic`
kanayama       Kanayama et al. 1990                                      :mod:`wmr_baselines.kanayama`
stsmc          flatness super-twisting sliding mode (Levant)             :mod:`wmr_baselines.stsmc`
mpc            nonlinear MPC of eq. 23 from the observation (opt-in)     :mod:`wmr_baselines.mpc` (CasADi, imported when solving)
mpc-oracle     the same MPC given the true disturbance (privileged)      :mod:`wmr_baselines.mpc`
ppo            the shipped PPO model (``wmr_train.agent.LearnedAgent``, imported only when built)
residual-stsmc learned residual over STSMC, effort-aware (``train/residual_stsmc.yml``, the same)
distilled      PPO started from an expert's clone (``wmr distill``, ``train/models/distilled/``, the same)
============== ========================================================= =================================

Every classical agent also has tuned gains, found by ``wmr tune NAME`` (:mod:`wmr_baselines.tuning`)
and shipped in ``baselines/tuned/`` with their card (:mod:`wmr_baselines.tuned`): ``make_agent("fsmc-tuned")``
is FSMC with the gains tuned for mean IAE, ``make_agent("fsmc-tuned-lam0.001")`` a point of its
tuned IAE-effort front (objective IAE + 0.001 P_avg).

Importing this package imports neither torch nor ``wmr_train``.
"""

from __future__ import annotations

if __name__ != "wmr_baselines":  # this folder found under its own name, e.g. from a checkout's root (README, "Import names")
    raise ImportError(f"wmr-gym's controllers are imported as wmr_baselines since 0.2 (the folder keeps its name): "
                      f"replace 'import {__name__}' by 'import wmr_baselines'")

import inspect
from collections.abc import Callable
from typing import Any

from wmr_baselines.base import Agent
from wmr_baselines.bsmc import BSMC
from wmr_baselines.bsmc_kinematic import KinematicBSMC
from wmr_baselines.fbtc import FBTC
from wmr_baselines.fsmc import FSMC
from wmr_baselines.kanayama import Kanayama
from wmr_baselines.mpc import MPC, MPCOracle
from wmr_baselines.stsmc import STSMC


def fsmc_sign(**gains: Any) -> FSMC:
    """``fsmc-sign``: FSMC with the pure sgn of eq. 37 (boundary layer a_s = 0)."""
    if "a_s" in gains:
        raise ValueError("a_s: fsmc-sign is eq. 37 with sgn, its boundary layer is fixed at 0; use 'fsmc' to set a_s")
    return FSMC(a_s=0.0, **gains)


fsmc_sign.__signature__ = inspect.signature(FSMC).replace(  # type: ignore[attr-defined]
    parameters=[p for p in inspect.signature(FSMC).parameters.values() if p.name != "a_s"])


def ppo(**kwargs: Any) -> Any:
    """``ppo``: the shipped PPO model, or any stored model by ``model_path=`` (``wmr_train.agent.LearnedAgent``; imports torch)."""
    from wmr_train.agent import LearnedAgent

    return LearnedAgent(**kwargs)


def residual_stsmc(model_path: Any = None, **kwargs: Any) -> Any:
    """``residual-stsmc``: a stored model acting through a residual over STSMC (default the shipped
    ``train/models/residual-stsmc/``); a model with another action map is refused."""
    from wmr_train.agent import RESIDUAL_STSMC_MODEL, LearnedAgent

    model = RESIDUAL_STSMC_MODEL if model_path is None else model_path
    return LearnedAgent(model, name="residual-stsmc", expected_action_map={"kind": "residual", "base": "stsmc"}, **kwargs)


def distilled(model_path: Any = None, **kwargs: Any) -> Any:
    """``distilled``: a stored model distilled from an expert and fine-tuned by PPO (default the shipped
    ``train/models/distilled/``; its card names the expert, ``wmr_train.distill``)."""
    from wmr_train.agent import DISTILLED_MODEL, LearnedAgent

    return LearnedAgent(DISTILLED_MODEL if model_path is None else model_path, name="distilled", **kwargs)


AGENTS: dict[str, Callable[..., Any]] = {
    "fbtc": FBTC,
    "fsmc": FSMC,
    "fsmc-sign": fsmc_sign,
    "bsmc": BSMC,
    "bsmc-kinematic": KinematicBSMC,
    "kanayama": Kanayama,
    "stsmc": STSMC,
    "ppo": ppo,
    "residual-stsmc": residual_stsmc,
    "distilled": distilled,
    "mpc": MPC,
    "mpc-oracle": MPCOracle,
}
"""Agent name -> factory taking the gains as keyword arguments."""

LEARNED = ("ppo", "residual-stsmc", "distilled")
"""Agents whose behaviour comes from a trained model, not from gains."""
PRIVILEGED = ("mpc-oracle",)
"""Agents given information no other agent sees (the env's ``privileged_preview``): bounds, never ranked."""
OPT_IN = ("mpc", "mpc-oracle")
"""Agents a run without ``--agents`` leaves out (an optimization per robot and period is slow)."""
CLASSICAL = tuple(name for name in AGENTS if name not in LEARNED and name not in PRIVILEGED)
"""The control laws: every one has gains that ``wmr tune`` can search."""
SETTINGS = ("dt", "v_min", "intervals", "max_iterations", "compiled")
"""Keyword arguments of the classical agents that are settings of the loop, not gains."""


def parameters(name: str) -> dict[str, inspect.Parameter]:
    """The keyword parameters of agent ``name``'s factory (gains and settings), by name."""
    return dict(inspect.signature(AGENTS[name]).parameters)


def gain_defaults(name: str) -> dict[str, float | None]:
    """A classical agent's gains and their defaults (None: derived from the others unless given)."""
    return {key: p.default for key, p in parameters(name).items() if key not in SETTINGS}


def check_agent_period(name: str, agent: Any, dt: float) -> None:
    """ValueError if ``agent`` (any agent with a ``dt``: classical or learned) assumes a control period other
    than the env's ``dt``: its law would integrate and differentiate with the wrong period, silently."""
    assumed = getattr(agent, "dt", None)
    if assumed is not None and assumed != dt:
        raise ValueError(f"agent {name!r} assumes a control period of {assumed} s but the env's is {dt} s; "
                         f"build it for the env: make_agent({name!r}, env=env)")  # fmt: skip


def make_agent(name: str, env: Any = None, **gains: Any) -> Any:
    """The agent ``name`` (a key of :data:`AGENTS`, or a tuned name of :func:`wmr_baselines.tuned.tuned_agents`)
    with ``gains`` overriding its defaults.

    :param env: the WMRSlip env (single or vector, wrapped or not) the agent will act in: the agent
        takes its control period ``dt`` from the env's configuration, and a ``dt`` given beside it
        that differs is refused. Without ``env`` the agent assumes dt = 0.01 s, the env's default.

    ValueError for an unknown name or a gain the agent does not have; a tuned agent's gains are
    those of its file and only its settings (``dt``, ``v_min``) may be passed.
    """
    if env is not None:
        config = getattr(getattr(env, "unwrapped", env), "config", None)
        if config is None or not hasattr(config, "dt"):
            raise ValueError(f"env must be a WMRSlip-v0 environment (one with a config.dt), got {type(env).__name__}")
        if "dt" in gains and gains["dt"] != config.dt:
            raise ValueError(f"dt {gains['dt']!r} differs from the env's control period {config.dt} s; give one of them")
        gains["dt"] = config.dt
    if name not in AGENTS:
        from wmr_baselines.tuned import shipped_names, tuned_gains

        tuned = shipped_names()
        if name not in tuned:
            raise ValueError(f"unknown agent {name!r}; accepted: {', '.join([*AGENTS, *tuned])}")
        file = tuned_gains(name)
        fixed = sorted(set(gains) - set(SETTINGS))
        if fixed:
            raise ValueError(f"gain(s) {fixed} of agent {name!r} are fixed by its tuned-gains file {file.path}; build "
                             f"{file.agent!r} to set them")  # fmt: skip
        return make_agent(file.agent, **file.gains, **gains)
    accepted = parameters(name)
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in accepted.values()):
        unknown = sorted(set(gains) - set(accepted))
        if unknown:
            raise ValueError(f"unknown gain(s) {unknown} for agent {name!r}; accepted: {sorted(accepted)}")
    return AGENTS[name](**gains)


__all__ = ["AGENTS", "CLASSICAL", "LEARNED", "OPT_IN", "PRIVILEGED", "Agent", "BSMC", "FBTC", "FSMC", "Kanayama", "KinematicBSMC", "MPC",
           "MPCOracle", "STSMC", "make_agent"]
