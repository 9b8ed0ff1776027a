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
ppo            the shipped PPO model (``wmr_train.agent.ppo``: registered, loaded only when built)
residual-stsmc learned residual over STSMC, effort-aware (``train/residual_stsmc.yml``, the same)
distilled      PPO started from an expert's clone (``wmr distill``, ``train/models/distilled/``, the same)
distilled-     the real loop's: a residual over stsmc-predicted distilled on WMRSlipRealistic-v0 (opt-in;
realistic      ``train/models/distilled-realistic/``, the same)
LAW-predicted  LAW fed the observation predicted over the loop's delay   :mod:`wmr_baselines.prediction`
               and actuator lag (Smith predictor; opt-in), for each law
               above from fbtc to stsmc, and mpc
mpc-real-loop  mpc with delay compensation, the actuator lag in its      :mod:`wmr_baselines.real_loop`
               model and an EKF of pose and disturbance (opt-in)
============== ========================================================= =================================

Every classical agent also has tuned gains, found by ``wmr tune NAME`` (:mod:`wmr_bench.tuning`)
and shipped in ``baselines/tuned/`` with their card (:mod:`wmr_baselines.tuned`): ``make_agent("fsmc-tuned")``
is FSMC with the gains tuned for mean IAE, ``make_agent("fsmc-tuned-lam0.001")`` a point of its
tuned IAE-effort front (objective IAE + 0.001 P_avg), ``make_agent("fsmc-realistic-tuned")`` FSMC with
gains tuned on ``WMRSlipRealistic-v0`` (``wmr tune fsmc --env WMRSlipRealistic-v0``; a ``-predicted`` law's too).

The learned agents are registered, not imported: their factories live in :mod:`wmr_train.agent` and reach
:data:`AGENTS` through the entry-point group ``wmr_gym.agents`` of the installed distribution (:func:`registered`), the
way a plug-in's agents do. Importing this package imports neither torch nor ``wmr_train``, and no module of it imports
``wmr_train``.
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
from wmr_baselines.prediction import Loop, Predicted, loop_of
from wmr_baselines.real_loop import RealLoopMPC, noise_of
from wmr_baselines.stsmc import STSMC


def fsmc_sign(**gains: Any) -> FSMC:
    """``fsmc-sign``: FSMC with the pure sgn of eq. 37 (boundary layer a_s = 0)."""
    if "a_s" in gains:
        raise ValueError("a_s: fsmc-sign is eq. 37 with sgn, its boundary layer is fixed at 0; use 'fsmc' to set a_s")
    return FSMC(a_s=0.0, **gains)


fsmc_sign.__signature__ = inspect.signature(FSMC).replace(  # type: ignore[attr-defined]
    parameters=[p for p in inspect.signature(FSMC).parameters.values() if p.name != "a_s"])


ENTRY_POINT_GROUP = "wmr_gym.agents"
"""The entry-point group through which installed packages register agents; the learned agents below are wmr-gym's own
entries (pyproject ``[project.entry-points."wmr_gym.agents"]``, factories of :mod:`wmr_train.agent`)."""
DISTRIBUTION = "wmr-gym"


def registered(name: str) -> Callable[..., Any]:
    """The factory of learned agent ``name`` that this distribution registers in :data:`ENTRY_POINT_GROUP` (loaded,
    so torch is imported only when a learned agent is built); ValueError if the installed metadata lacks it."""
    from importlib import metadata

    points = [p for dist in metadata.distributions(name=DISTRIBUTION) for p in dist.entry_points]  # a checkout's stale metadata too
    point = next((p for p in points if p.group == ENTRY_POINT_GROUP and p.name == name), None)
    if point is None:
        raise ValueError(f"agent {name!r} is registered by the {DISTRIBUTION} distribution's entry point {ENTRY_POINT_GROUP}, "
                         f"which is not installed here; install the project (pip install -e .)")  # fmt: skip
    return point.load()


def _learned(name: str, doc: str) -> Callable[..., Any]:
    def factory(**kwargs: Any) -> Any:
        return registered(name)(**kwargs)

    factory.__name__ = factory.__qualname__ = name.replace("-", "_")
    factory.__doc__ = doc
    return factory


ppo = _learned("ppo", "``ppo``: the shipped PPO model, or any stored model by ``model_path=`` (``wmr_train.agent.ppo``; imports torch).")
residual_stsmc = _learned("residual-stsmc", "``residual-stsmc``: a stored model acting through a residual over STSMC "
                          "(``wmr_train.agent.residual_stsmc``).")  # fmt: skip
distilled = _learned("distilled", "``distilled``: a stored model distilled from an expert and fine-tuned by PPO "
                     "(``wmr_train.agent.distilled``).")  # fmt: skip
distilled_realistic = _learned("distilled-realistic", "``distilled-realistic``: the real loop's learned agent, a residual over "
                               "the delay-compensated STSMC distilled on WMRSlipRealistic-v0 "
                               "(``wmr_train.agent.distilled_realistic``).")  # fmt: skip
tqc = _learned("tqc", "``tqc``: TQC learned from scratch, the RL leaderboard's shipped seed (``wmr_train.agent.tqc``).")


LOOP_SETTINGS = ("latency", "actuator_lag", "r", "b", "wheel_speed_limit")
"""The nominal loop a ``-predicted`` agent predicts over (:class:`wmr_baselines.prediction.Loop`): ``make_agent(name, env=env)``
takes them from the env's configuration."""


def predicted(law: str) -> Callable[..., Predicted]:
    """The factory of ``<law>-predicted``: law ``law`` (its gains as keywords) wrapped in :class:`~wmr_baselines.prediction.Predicted`
    for the nominal loop given by :data:`LOOP_SETTINGS` (default: no latency, no lag, the env's default geometry)."""

    def factory(latency: int = 0, actuator_lag: float = 0.0, r: float = 0.1, b: float = 0.15, wheel_speed_limit: float = 60.0,
                disturbance: bool = True, identify: bool = True, trend: bool = True, lag_periods: float = 1.0, dt: float = 0.01,
                **gains: Any) -> Predicted:  # fmt: skip
        wrapped = make_agent(law, dt=dt, **gains)
        return Predicted(wrapped, Loop(latency, actuator_lag, dt, r, b, wheel_speed_limit), disturbance=disturbance, identify=identify,
                         trend=trend, lag_periods=lag_periods)

    factory.__name__ = factory.__qualname__ = f"{law.replace('-', '_')}_predicted"
    factory.__doc__ = f"``{law}-predicted``: {law} fed the observation predicted over the loop's delay (:mod:`wmr_baselines.prediction`)."
    return factory


NOISE_SETTINGS = ("position_noise", "heading_noise", "velocity_noise")
"""The nominal measurement noise ``mpc-real-loop``'s estimator assumes: ``make_agent(name, env=env)`` takes it from the env's
configuration (:func:`wmr_baselines.real_loop.noise_of`), beside :data:`LOOP_SETTINGS`."""


def real_loop_mpc(latency: int = 0, actuator_lag: float = 0.0, r: float = 0.1, b: float = 0.15, wheel_speed_limit: float = 60.0,
                  position_noise: float = 0.0, heading_noise: float = 0.0, velocity_noise: float = 0.0, delay: bool = True,
                  lag: bool = True, estimator: bool = True, lag_share: float = 1.0, dt: float = 0.01,
                  **gains: Any) -> RealLoopMPC:  # fmt: skip
    """``mpc-real-loop``: the realistic MPC with delay compensation (``delay``), the actuator lag in its model (``lag``, the
    model's tau ``lag_share`` x the nominal) and an EKF (``estimator``) for the nominal loop of :data:`LOOP_SETTINGS` and
    noise of :data:`NOISE_SETTINGS` (:mod:`wmr_baselines.real_loop`); ``gains``: the MPC's."""
    from wmr_baselines.estimation import Noise

    return RealLoopMPC(Loop(latency, actuator_lag, dt, r, b, wheel_speed_limit), Noise(position_noise, heading_noise, velocity_noise),
                       delay=delay, lag=lag, estimator=estimator, lag_share=lag_share, dt=dt, **gains)  # fmt: skip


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
    "distilled-realistic": distilled_realistic,
    "tqc": tqc,
    "mpc": MPC,
    "mpc-oracle": MPCOracle,
}
"""Agent name -> factory taking the gains as keyword arguments."""
PREDICTED = tuple(f"{law}-predicted" for law in ("fbtc", "fsmc", "fsmc-sign", "bsmc", "bsmc-kinematic", "kanayama", "stsmc", "mpc"))
"""The laws fed the observation predicted over the loop's delay (:mod:`wmr_baselines.prediction`): opt-in. ``mpc-predicted``
is the realistic MPC so compensated (its delay compensation: eq. 23 forward over the commands in flight), needing CasADi
as the MPC does."""
AGENTS.update({name: predicted(name.removesuffix("-predicted")) for name in PREDICTED})
REAL_LOOP = ("mpc-real-loop",)
"""The MPC on a real loop (:mod:`wmr_baselines.real_loop`): opt-in, needing CasADi as the MPC does."""
AGENTS["mpc-real-loop"] = real_loop_mpc

LEARNED = ("ppo", "residual-stsmc", "distilled", "distilled-realistic", "tqc")
"""Agents whose behaviour comes from a trained model, not from gains."""
PRIVILEGED = ("mpc-oracle",)
"""Agents given information no other agent sees (the env's ``privileged_preview``): bounds, never ranked."""
OPT_IN = ("mpc", "mpc-oracle", *PREDICTED, *REAL_LOOP, "distilled-realistic", "tqc")
"""Agents a run without ``--agents`` leaves out (an optimization per robot and period is slow; the predicted laws,
the real-loop MPC and ``distilled-realistic`` serve loops with delay; ``tqc`` is ranked on the RL leaderboard's runs; all
leave the default run's set of agents as it was)."""
CLASSICAL = tuple(name for name in AGENTS if name not in LEARNED and name not in PRIVILEGED and name not in PREDICTED
                  and name not in REAL_LOOP)
"""The control laws: every one has gains that ``wmr tune`` can search (the predicted ones wrap them)."""
SETTINGS = ("dt", "v_min", "intervals", "max_iterations", "compiled")
"""Keyword arguments of the classical agents that are settings of the loop, not gains."""


def parameters(name: str) -> dict[str, inspect.Parameter]:
    """The keyword parameters of agent ``name``'s factory (gains and settings), by name."""
    return dict(inspect.signature(AGENTS[name]).parameters)


def wrapped_law(name: str) -> str:
    """The classical law a ``-predicted`` agent wraps (``stsmc`` for ``stsmc-predicted``); any other name itself."""
    return name.removesuffix("-predicted") if name in PREDICTED else name


def gain_defaults(name: str) -> dict[str, float | None]:
    """A classical agent's gains and their defaults (None: derived from the others unless given); for a ``-predicted``
    agent, its law's (the predictor's arguments are the loop's and its switches, not gains)."""
    return {key: p.default for key, p in parameters(wrapped_law(name)).items() if key not in SETTINGS}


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
        A ``-predicted`` agent takes the loop's nominal latency, actuator lag, r, b and wheel limit from it too
        (:data:`LOOP_SETTINGS`, the env's arguments, never an episode's draws), refusing ones given that differ;
        ``mpc-real-loop`` those and the nominal noise levels (:data:`NOISE_SETTINGS`).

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
        if name in PREDICTED or name in REAL_LOOP:
            noise = dict(zip(NOISE_SETTINGS, vars(noise_of(env)).values(), strict=True)) if name in REAL_LOOP else {}
            nominal = vars(loop_of(env)) | noise
            for key, value in nominal.items():
                if key in gains and gains[key] != value:
                    raise ValueError(f"{key} {gains[key]!r} differs from the env's {value!r}; give one of them")
                gains[key] = value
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
        return make_agent(file.agent, env=env, **file.gains, **gains)  # a -predicted law takes its loop from env
    accepted = parameters(name)
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in accepted.values()):
        unknown = sorted(set(gains) - set(accepted))
        if unknown:
            raise ValueError(f"unknown gain(s) {unknown} for agent {name!r}; accepted: {sorted(accepted)}")
    return AGENTS[name](**gains)


__all__ = ["AGENTS", "CLASSICAL", "LEARNED", "OPT_IN", "PREDICTED", "PRIVILEGED", "Agent", "BSMC", "FBTC", "FSMC", "Kanayama",
           "KinematicBSMC", "Loop", "MPC", "MPCOracle", "Predicted", "REAL_LOOP", "RealLoopMPC", "STSMC", "make_agent", "wrapped_law"]
