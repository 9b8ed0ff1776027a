"""``wmr tune``: one tuner for every classical agent's gains (Optuna), and the closed-loop rollouts it scores.

A study searches one agent's gains (:func:`search_space`) for one objective on the randomized
scenario's *training* robots, seeded ``TUNING_SEED`` .. ``TUNING_SEED + episodes - 1`` (far from
the benchmark's held-out seeds 100000..; the same robots for every trial: common random numbers), of
``WMRSlip-v0`` or, with ``env_id``, ``WMRSlipRealistic-v0`` (the same seeds; its gains named ``<agent>-realistic-tuned``).
A ``-predicted`` agent (:mod:`wmr_baselines.prediction`) is tuned the same way: its law's gains, the predictor
built for the env's nominal loop as ``wmr bench`` builds it.
The objective of a trial is

- ``iae`` (default): mean over the robots of IAE + lambda P_avg (eq. 42; :mod:`wmr_gym.metrics`),
  minimised; lambda = 0 is mean IAE, and a list of lambdas gives one study per lambda: the tuned
  IAE-effort front;
- ``return``: the environment's mean return (rewards summed over the episode), maximised; a gain set
  with a terminated episode scores worst. The grids that chose the defaults of both BSMC laws, Kanayama
  and STSMC ranked by it: ``wmr tune bsmc --sampler grid --objective return --episodes 32`` reruns one.

Budget: ``trials`` completed trials of ``episodes`` robots each (``episodes x 1000`` env steps per
trial), optionally capped by ``env_steps``; equal budgets make equal tunings. The first trial of
every study is the agent's default (paper) gains, so a tuned agent is never worse than its defaults
on the tuning robots. Sampler: ``tpe`` (Optuna's TPESampler, seeded, multivariate, constant liar for
parallel trials) over each gain's log-uniform range [default / 10, default x 10] (gains whose default
is None, derived from others, are not searched), or ``grid`` (:data:`GRIDS`: every combination is
enqueued as a trial, so ``trials`` is the grid's size).

Trials run on an engine (:mod:`wmr_bench.engine`: local processes, local or remote Ray, or this process), as many at
a time as it has slots; the study lives in an Optuna journal file, so ``resume=True`` continues a
killed study: finished trials are kept, a trial that was running is marked failed and its gains are
asked again. The result is a tuned-gains file per lambda (:mod:`wmr_baselines.tuned`) with its card.

Your own law (``wmr tune NAME=module:Class``, ``TuneSettings(law=...)``) is tuned the same way: its keyword gains
with positive numeric defaults are searched (:func:`law_defaults`), on the same training robots and budget.
"""

from __future__ import annotations

import functools
import inspect
import itertools
import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Protocol

import gymnasium
import numpy as np

import wmr_gym
from wmr_baselines import CLASSICAL, PREDICTED, SETTINGS, check_agent_period, gain_defaults, make_agent, wrapped_law
from wmr_baselines.tuned import ENV_TAGS, FORMAT, VERSION, registered_kwargs, tuned_name
from wmr_bench.episodes import for_loop
from wmr_files.atomic import write_text
from wmr_gym.metrics import EpisodeTrace, episode_metrics
from wmr_gym.validation import check_choice, check_integer, check_number

TUNING_SEED = 1000
"""Tuning robots are seeded from here, apart from training (2,000,000), its evaluation (1,000,000) and the benchmark (100,000)."""
SPAN = 10.0
"""Each gain is searched log-uniformly over [default / SPAN, default x SPAN]."""
OBJECTIVES = ("iae", "return")
SAMPLERS = ("tpe", "grid")
INTERRUPTED = "interrupted"
"""Study user attribute: the trials that were running when the study was killed (marked failed on resume)."""

GRIDS: dict[str, dict[str, tuple[float, ...]]] = {
    "bsmc": {"c": (10.0, 20.0, 30.0, 50.0, 70.0, 100.0), "h": (5.0, 10.0, 20.0, 40.0), "beta": (0.25, 0.5, 1.0, 2.0),
             "phi": (0.1, 0.2, 0.4)},
    "bsmc-kinematic": {"k_1": (4.0, 8.0, 16.0, 32.0), "k_2": (4.0, 8.0, 16.0, 32.0), "delta_1": (0.05, 0.1, 0.2),
                       "delta_2": (0.05, 0.1, 0.2)},
    "kanayama": {"K_x": (10.0, 20.0, 40.0, 60.0, 100.0), "K_y": (64.0, 256.0, 900.0, 1600.0, 2500.0, 3600.0)},
    "stsmc": {"beta": (5.0, 12.0, 20.0, 30.0, 50.0), "disturbance_rate_bound": (10.0, 20.0, 40.0, 80.0, 160.0), "z_max": (5.0, 10.0, 20.0)},
}
"""The grids the defaults of both BSMC laws, Kanayama and STSMC were chosen from (``--sampler grid``: every combination)."""


@dataclass
class Rollout:
    """One episode per robot: errors (N, n, 2) [m] after each step (the reset's in initial_error
    (n, 2)), applied actions and wheel speeds (N + 1, n, 2) (reset's first, then each step's),
    rewards (N, n), counted (N, n) True until the episode's end, terminated (n,), horizon N."""

    dt: float
    initial_error: np.ndarray
    errors: np.ndarray
    rewards: np.ndarray
    actions: np.ndarray
    wheel_speeds: np.ndarray
    counted: np.ndarray
    terminated: np.ndarray

    def metrics(self) -> list[dict[str, Any]]:
        """Each robot's :func:`wmr_gym.metrics.episode_metrics`."""
        errors = np.concatenate((self.initial_error[None], self.errors))
        found = []
        for robot, steps in enumerate(self.counted.sum(axis=0)):
            trace = EpisodeTrace(errors[: steps + 1, robot], self.actions[: steps + 1, robot], self.wheel_speeds[: steps + 1, robot],
                                 self.dt, len(self.errors), bool(self.terminated[robot]))  # fmt: skip
            found.append(episode_metrics(trace))
        return found

    def figure(self, name: str) -> np.ndarray:
        """(n,) one metric of every robot, e.g. ``"iae"``, ``"p_avg"``, ``"chattering"``."""
        return np.array([m[name] for m in self.metrics()])

    def iae(self) -> np.ndarray:
        """(n,) IAE of e_x plus IAE of e_y (eq. 42) [m s]."""
        return self.figure("iae")

    def p_avg(self) -> np.ndarray:
        """(n,) P_avg (eq. 42, u = (v', omega))."""
        return self.figure("p_avg")

    def episode_return(self) -> np.ndarray:
        """(n,) the environment's rewards summed over the episode."""
        return (self.rewards * self.counted).sum(axis=0)

    @property
    def env_steps(self) -> int:
        """Env steps the episodes took (a terminated episode stops counting)."""
        return int(self.counted.sum())


def rollout(agent: Any, num_envs: int = 1, seed: int = 0, options: dict[str, Any] | None = None, env_id: str = wmr_gym.ENV_ID,
            **env_kwargs: Any) -> Rollout:  # fmt: skip
    """Run ``agent`` for one episode on each of ``num_envs`` robots (robot i seeded seed + i) of ``env_id``'s native
    vector env; a ``-predicted`` agent is rebuilt for its nominal loop (:func:`wmr_bench.episodes.for_loop`)."""
    env = gymnasium.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **env_kwargs)
    agent = for_loop(agent, env)
    steps = env.unwrapped.config.max_episode_steps
    check_agent_period(getattr(agent, "name", type(agent).__name__), agent, env.unwrapped.config.dt)
    obs, info = env.reset(seed=seed, options=options)
    initial_error = info["position_error"]
    errors, rewards, actions = np.zeros((steps, num_envs, 2)), np.zeros((steps, num_envs)), [info["applied_action"]]
    wheel_speeds = [info["wheel_speeds"]]
    counted = np.zeros((steps, num_envs), dtype=bool)
    running = np.ones(num_envs, dtype=bool)
    terminated_any = np.zeros(num_envs, dtype=bool)
    state, episode_start = None, np.ones(num_envs, dtype=bool)
    for k in range(steps):
        action, state = agent.predict(obs, state=state, episode_start=episode_start)
        obs, rewards[k], terminated, truncated, info = env.step(action)
        errors[k], counted[k] = info["position_error"], running
        actions.append(info["applied_action"])
        wheel_speeds.append(info["wheel_speeds"])
        terminated_any |= terminated & running
        running &= ~(terminated | truncated)
        episode_start = terminated | truncated
    env.close()
    dt = env.unwrapped.config.dt
    return Rollout(dt, initial_error, errors, rewards, np.stack(actions), np.stack(wheel_speeds), counted, terminated_any)


def law_defaults(law: Callable[..., Any]) -> dict[str, Any]:
    """The keyword gains of your own law (a class or factory) and their defaults: its parameters with a default,
    less the loop's settings (``dt``, ``v_min``) and ``env``."""
    return {key: p.default for key, p in inspect.signature(law).parameters.items()
            if p.default is not inspect.Parameter.empty and key not in (*SETTINGS, "env")}  # fmt: skip


def build_law(law: Callable[..., Any], dt: float, **gains: Any) -> Any:
    """Your own law built with ``gains``, and ``dt`` when its signature takes it."""
    return law(**gains, **({"dt": dt} if "dt" in inspect.signature(law).parameters else {}))


def search_space(agent: str, law: Callable[..., Any] | None = None) -> dict[str, Any]:
    """Optuna distributions of ``agent``'s gains (or of your own ``law``'s, :func:`law_defaults`): log-uniform
    [default / SPAN, default x SPAN] for every gain with a positive default (see the module docstring), but over
    the agent class's ``TUNING_RANGES`` (gain -> (low, high)) where it narrows a gain to where the law is defined."""
    from optuna.distributions import FloatDistribution

    from wmr_baselines import AGENTS

    ranges = getattr(AGENTS.get(wrapped_law(agent)), "TUNING_RANGES", {}) if law is None else getattr(law, "TUNING_RANGES", {})
    space = {}
    for gain, default in (gain_defaults(agent) if law is None else law_defaults(law)).items():
        if isinstance(default, (int, float)) and not isinstance(default, bool) and default > 0:
            low, high = ranges.get(gain, (default / SPAN, default * SPAN))
            space[gain] = FloatDistribution(low, high, log=True)
    if not space:
        raise ValueError(f"agent {agent!r} has no gain with a positive default to search")
    return space


@dataclass(frozen=True)
class Objective:
    """What a trial scores: ``kind`` in :data:`OBJECTIVES` and, for ``iae``, lambda (mean(IAE + lambda P_avg))."""

    kind: str = "iae"
    lam: float = 0.0

    def __post_init__(self) -> None:
        check_choice("objective", self.kind, OBJECTIVES)
        check_number("lambda", self.lam, positive=False)
        if self.kind == "return" and self.lam != 0.0:
            raise ValueError("lambda applies to the iae objective only")

    @property
    def direction(self) -> str:
        return "maximize" if self.kind == "return" else "minimize"

    @property
    def study_name(self) -> str:
        if self.kind == "return":
            return "return"
        return "iae" if self.lam == 0.0 else f"iae+{self.lam:g}*p_avg"

    def value(self, metrics: Sequence[dict[str, Any]]) -> float:
        """The ``iae`` objective of episodes' metrics (:func:`wmr_gym.metrics.episode_metrics`): mean(IAE + lambda P_avg)."""
        return float(np.mean([m["iae"] + self.lam * m["p_avg"] for m in metrics]))

    def describe(self) -> dict[str, Any]:
        formula = {"return": "mean episode return (rewards summed), maximised", "iae": "mean IAE (eq. 42), minimised"}[self.kind]
        if self.lam:
            formula = f"mean of IAE + {self.lam:g} P_avg (eq. 42), minimised"
        return {"kind": self.kind, "lambda": self.lam, "formula": formula}


def evaluate_gains(gains: dict[str, float], *, agent: str, episodes: int, objective: Objective, first_seed: int = TUNING_SEED,
                   env_kwargs: dict[str, Any] | None = None, law: Callable[..., Any] | None = None,
                   env_id: str = wmr_gym.ENV_ID) -> dict[str, Any]:  # fmt: skip
    """One trial: ``agent`` (or your own ``law``, built by :func:`build_law`) with ``gains`` on robots ``first_seed ..``
    of the randomized scenario of ``env_id`` (``env_kwargs`` beside its registered ones).

    Returns the objective's ``value`` and the figures (mean IAE, mean P_avg, mean return, divergences,
    env steps). Gains the env refuses to run (a non-finite action) score the objective's worst.
    """
    worst = -math.inf if objective.kind == "return" else math.inf
    try:
        env_kwargs = env_kwargs or {}
        dt = wmr_gym.WMRConfig.from_kwargs(**{**registered_kwargs(env_id), **env_kwargs}).dt
        run = rollout(make_agent(agent, dt=dt, **gains) if law is None else build_law(law, dt, **gains), num_envs=episodes,
                      seed=first_seed, env_id=env_id, **env_kwargs)  # fmt: skip
    except ValueError as error:
        return {"value": worst, "error": str(error), "env_steps": 0}
    metrics = run.metrics()
    iae = np.array([m["iae"] for m in metrics])
    p_avg = np.array([m["p_avg"] for m in metrics])
    returns = run.episode_return()
    if objective.kind == "return":
        value = worst if run.terminated.any() else float(returns.mean())
    else:
        value = objective.value(metrics)
    return {"value": value, "iae": float(iae.mean()), "p_avg": float(p_avg.mean()), "return": float(returns.mean()),
            "diverged": int(run.terminated.sum()), "env_steps": run.env_steps}  # fmt: skip


MAX_TRIALS, MAX_EPISODES = 100_000, 4096
"""Caps on ``--trials`` and ``--episodes`` (robots per trial)."""


class Engine(Protocol):
    """What the tuner needs of an engine (:mod:`wmr_bench.engine`): ``slots`` trials at a time, and
    ``submit(function, *args)`` returning a :class:`concurrent.futures.Future`."""

    slots: int

    def submit(self, function: Callable[..., Any], *args: Any, **kwargs: Any) -> Future: ...

    def describe(self) -> dict[str, Any]: ...


@dataclass
class StudyRun:
    """What :func:`run_study` did: trials evaluated in this call, and the interrupted trials it resumed."""

    evaluated: int = 0
    resumed: list[int] = field(default_factory=list)


def sampler_seed(seed: int, trials: int) -> int:
    """The seed of a study's sampler once the study holds ``trials`` trials: ``seed`` for a new study, else one drawn from
    (``seed``, ``trials``). A resumed study's sampler seeded as at the start would draw its first trials' points again
    (TPE's random start): a resumed CrossQ study asked its trials 1, 2 and 3 again so."""
    import numpy as np

    return seed if trials == 0 else int(np.random.SeedSequence([seed, trials]).generate_state(1)[0])


def tpe_sampler(seed: int, trials: int) -> Any:
    """The tuners' TPE sampler (multivariate, constant liar) of a study holding ``trials`` trials (:func:`sampler_seed`)."""
    import optuna

    return optuna.samplers.TPESampler(seed=sampler_seed(seed, trials), multivariate=True, constant_liar=True)


def open_study(storage_path: Path, name: str, direction: str, sampler_for: Callable[[int], Any], attributes: dict[str, Any],
               resume: bool) -> Any:  # fmt: skip
    """The Optuna study ``name`` in the journal file ``storage_path``: new (ValueError if it exists and
    not ``resume``) or resumed (ValueError if its recorded ``attributes`` differ from these). Its sampler is
    ``sampler_for(n)``, n the trials the journal holds (0 for a new study; seed it by :func:`sampler_seed`)."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage_path.parent.mkdir(parents=True, exist_ok=True)
    storage = JournalStorage(JournalFileBackend(str(storage_path)))
    held = {summary.study_name: summary.n_trials for summary in optuna.get_all_study_summaries(storage)}
    exists = name in held
    if exists and not resume:
        raise ValueError(f"study {name!r} already exists in {storage_path}; pass --resume to continue it or choose another --out")
    study = optuna.create_study(storage=storage, study_name=name, direction=direction, sampler=sampler_for(held.get(name, 0)),
                                load_if_exists=True)  # fmt: skip
    if exists:
        for key, value in attributes.items():
            if study.user_attrs.get(key) != value:
                raise ValueError(f"cannot resume study {name!r} in {storage_path}: its {key} was {study.user_attrs.get(key)!r}, "
                                 f"now {value!r}")  # fmt: skip
    else:
        for key, value in attributes.items():
            study.set_user_attr(key, value)
    return study


def run_study(study: Any, space: dict[str, Any], evaluate: Callable[[dict[str, float]], dict[str, Any]], trials: int, engine: Engine,
              env_steps: int | None = None, steps_per_trial: int = 0, first: dict[str, float] | None = None,
              on_trial: Callable[[Any], None] | None = None) -> StudyRun:  # fmt: skip
    """Ask, evaluate on ``engine`` and tell until ``trials`` trials of ``study`` are complete.

    :param evaluate: gains -> dict with the objective's ``value`` (and figures kept as user attributes); picklable for the engine's workers.
    :param env_steps: stop asking once the next trial (``steps_per_trial``) would pass this many env steps in all.
    :param first: gains to evaluate first in a new study (the defaults).
    A trial left running by a killed run is marked failed (listed in the study's user attribute ``interrupted``) and its
    gains enqueued again.
    """
    from optuna.trial import TrialState

    done = StudyRun()
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study.tell(trial.number, state=TrialState.FAIL)
        study.enqueue_trial(trial.params, skip_if_exists=False)
        done.resumed.append(trial.number)
    if done.resumed:
        study.set_user_attr(INTERRUPTED, sorted({*study.user_attrs.get(INTERRUPTED, []), *done.resumed}))
    if first is not None and not study.get_trials(deepcopy=False):
        study.enqueue_trial(first)
    used = sum(t.user_attrs.get("env_steps", 0) for t in study.get_trials(deepcopy=False))
    pending: dict[Future, Any] = {}
    finished = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))
    while True:
        while len(pending) < engine.slots and finished + len(pending) < trials and \
                (env_steps is None or used + (len(pending) + 1) * steps_per_trial <= env_steps):  # fmt: skip
            trial = study.ask(space)
            trial.set_user_attr("started_utc", datetime.now(UTC).isoformat(timespec="seconds"))
            pending[engine.submit(evaluate, dict(trial.params))] = trial
        if not pending:
            return done
        ready, _ = wait(pending, return_when=FIRST_COMPLETED)
        for future in ready:
            trial = pending.pop(future)
            result = future.result()
            for key, value in result.items():
                if key != "value":
                    trial.set_user_attr(key, value)
            study.tell(trial, result["value"])
            used += result.get("env_steps", 0)
            done.evaluated += 1
            finished += 1
            if on_trial is not None:
                on_trial(trial)


@dataclass
class TuneSettings:
    """One ``wmr tune`` run: which agent, objective(s), budget, sampler and where the studies and gains go."""

    agent: str
    trials: int = 200
    episodes: int = 32
    env_steps: int | None = None
    lambdas: Sequence[float] = (0.0,)
    objective: str = "iae"
    sampler: str = "tpe"
    seed: int = 0
    out: Path = Path("runs/tune")
    resume: bool = False
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Arguments of the env beside the ones ``env_id`` is registered with."""
    env_id: str = wmr_gym.ENV_ID
    """The env tuned on: WMRSlip-v0, or WMRSlipRealistic-v0 (gains named ``<agent>-realistic-tuned``)."""
    command: str = "wmr tune"
    law: Callable[..., Any] | None = None
    """Your own law, tuned as agent ``agent``: a class or factory taking its gains as keyword arguments with numeric
    defaults (and ``dt`` if it wants the control period), building an object with SB3's ``predict``; None: the
    classical agent ``agent``. Its gains file names it (``law``) and is built by hand: ``Law(**document["gains"])``."""

    def __post_init__(self) -> None:
        if self.law is not None:
            if not callable(self.law):
                raise ValueError(f"law must be a class or factory, got {type(self.law).__name__}")
            if self.sampler == "grid":
                raise ValueError("sampler 'grid': your own law has no grid; use tpe")
        elif self.agent not in CLASSICAL and self.agent not in PREDICTED:
            raise ValueError(f"agent must be a classical agent ({', '.join(CLASSICAL)}) or a predicted one, got {self.agent!r}")
        check_choice("env", self.env_id, tuple(ENV_TAGS))
        self.trials = check_integer("trials", self.trials, 1, MAX_TRIALS)
        self.episodes = check_integer("episodes", self.episodes, 1, MAX_EPISODES)
        if self.objective == "return" and any(float(lam) != 0.0 for lam in self.lambdas):
            raise ValueError("--lambdas weighs P_avg in the iae objective; the return objective has no lambda (drop --lambdas)")
        if self.env_steps is not None:
            self.env_steps = check_integer("env_steps", self.env_steps, 1)
        check_choice("sampler", self.sampler, SAMPLERS)
        if self.sampler == "grid":
            if self.agent not in GRIDS:
                raise ValueError(f"sampler 'grid': agent {self.agent!r} has no grid (grids: {', '.join(GRIDS)})")
            self.trials = len(self.grid_points())
        self.objectives = [Objective(self.objective, float(lam)) for lam in (self.lambdas if self.objective == "iae" else (0.0,))]
        if not self.objectives or len({o.lam for o in self.objectives}) != len(self.objectives):
            raise ValueError(f"lambdas must be distinct, got {list(self.lambdas)}")

    @property
    def directory(self) -> Path:
        return Path(self.out) / f"{self.agent}{ENV_TAGS[self.env_id]}"

    @property
    def full_env_kwargs(self) -> dict[str, Any]:
        """Every argument of the env tuned on: ``env_id``'s registered ones and ``env_kwargs``."""
        return {**registered_kwargs(self.env_id), **self.env_kwargs}

    @property
    def horizon(self) -> int:
        return wmr_gym.WMRConfig.from_kwargs(**self.full_env_kwargs).max_episode_steps

    def grid_points(self) -> list[dict[str, float]]:
        grid = GRIDS[self.agent]
        return [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]

    def sampler_object(self, trials: int) -> Any:
        """The study's sampler once it holds ``trials`` trials (:func:`tpe_sampler`)."""
        import optuna

        if self.sampler == "grid":  # every point is enqueued; the sampler never draws
            return optuna.samplers.RandomSampler(seed=self.seed)
        return tpe_sampler(self.seed, trials)

    def gain_defaults(self) -> dict[str, Any]:
        """The gains and their defaults: the classical agent's, or your own law's (:func:`law_defaults`)."""
        return gain_defaults(self.agent) if self.law is None else law_defaults(self.law)

    def law_spec(self) -> str:
        """Your own law as file-or-module:qualname."""
        return f"{inspect.getsourcefile(self.law) or self.law.__module__}:{self.law.__qualname__}"

    def space(self) -> dict[str, Any]:
        if self.sampler == "grid":
            from optuna.distributions import CategoricalDistribution

            return {gain: CategoricalDistribution(values) for gain, values in GRIDS[self.agent].items()}
        return search_space(self.agent, self.law)

    def budget(self) -> dict[str, Any]:
        return {"trials": self.trials, "episodes_per_trial": self.episodes, "horizon_steps": self.horizon,
                "env_steps_per_trial": self.episodes * self.horizon, "env_steps_limit": self.env_steps}  # fmt: skip


def tune(settings: TuneSettings, engine: Engine, progress: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Run every objective's study of ``settings`` on ``engine``; write, for the ``iae`` objective, each lambda's
    tuned-gains file ``<out>/<agent>/<name>.json``. Returns the documents (with ``path``)."""
    from optuna.trial import TrialState

    from wmr_files import provenance
    from wmr_gym.fingerprint import fingerprint

    directory = settings.directory
    storage = directory / "study.journal"
    space = settings.space()
    defaults = {gain: value for gain, value in settings.gain_defaults().items() if gain in space}
    documents = []
    for objective in settings.objectives:
        attributes = {"agent": settings.agent, "objective": objective.describe(), "episodes": settings.episodes,
                      "first_seed": TUNING_SEED, "env_kwargs": settings.full_env_kwargs, "sampler": settings.sampler,
                      "sampler_seed": settings.seed, "space": {k: repr(v) for k, v in space.items()}}  # fmt: skip
        study = open_study(storage, objective.study_name, objective.direction, settings.sampler_object, attributes, settings.resume)
        if settings.sampler == "grid" and not study.trials:
            for point in settings.grid_points():
                study.enqueue_trial(point)
        evaluate = functools.partial(evaluate_gains, agent=settings.agent, episodes=settings.episodes, objective=objective,
                                     env_kwargs=settings.env_kwargs, law=settings.law, env_id=settings.env_id)  # fmt: skip
        started = time.perf_counter()

        def report(trial: Any, objective: Objective = objective) -> None:
            if progress is not None:
                progress(f"{settings.agent} [{objective.study_name}] trial {trial.number}: {trial.user_attrs.get('iae', math.nan):.4g} "
                         f"IAE, {trial.user_attrs.get('p_avg', math.nan):.4g} P_avg")  # fmt: skip

        run = run_study(study, space, evaluate, settings.trials, engine, env_steps=settings.env_steps,
                        steps_per_trial=settings.episodes * settings.horizon, first=defaults if settings.sampler == "tpe" else None,
                        on_trial=report)  # fmt: skip
        elapsed = time.perf_counter() - started
        completed = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
        best = study.best_trial
        reference = next((t for t in completed if t.params == defaults), None)
        document = {
            "format": FORMAT,
            "version": VERSION,
            "name": tuned_name(settings.agent, objective.lam, settings.env_id) if objective.kind == "iae" else
                    f"{settings.agent}{ENV_TAGS[settings.env_id]} ({objective.study_name})",
            "agent": settings.agent,
            **({} if settings.law is None else {"law": settings.law_spec()}),
            "gains": dict(best.params),
            "objective": objective.describe(),
            "result": {
                "best_trial": best.number,
                "value": best.value,
                **{f"tuning_{key}": best.user_attrs.get(key) for key in ("iae", "p_avg", "return", "diverged")},
                "defaults": defaults,
                "defaults_value": None if reference is None else reference.value,
                **{f"defaults_tuning_{key}": None if reference is None else reference.user_attrs.get(key) for key in ("iae", "p_avg")},
            },
            "card": {
                "budget": {**settings.budget(), "trials_completed": len(completed),
                           "env_steps_used": int(sum(t.user_attrs.get("env_steps", 0) for t in completed))},  # fmt: skip
                "seeds": {"first": TUNING_SEED, "count": settings.episodes, "scenario": "random",
                          "note": "training seeds of tuning; the benchmark's held-out seeds start at 100000"},  # fmt: skip
                "sampler": {"name": settings.sampler, "seed": settings.seed,
                            "optuna": "every grid point enqueued" if settings.sampler == "grid" else
                            "TPESampler(multivariate=True, constant_liar=True)",
                            "space": attributes["space"]},  # fmt: skip
                "command": settings.command,
                "engine": engine.describe(),
                "wall_time_s_this_run": round(elapsed, 1),
                "trials_this_run": run.evaluated,
                "resumed_trials": run.resumed,
                "study": {"journal": str(storage), "name": objective.study_name},
                "versions": {**provenance.versions(), "optuna": provenance.package_version("optuna")},
                "machine": provenance.machine(),
                "env": {"env_id": settings.env_id, "env_kwargs": settings.full_env_kwargs,
                        "fingerprint": fingerprint(settings.full_env_kwargs)},  # fmt: skip
                "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            },
        }
        if objective.kind == "iae":
            path = write_text(directory / f"{document['name']}.json", _json(document))
            document["path"] = str(path)
        document["trials"] = completed
        documents.append(document)
    return documents


def _json(document: dict[str, Any]) -> str:
    import json

    return json.dumps(document, indent=1, allow_nan=False) + "\n"
