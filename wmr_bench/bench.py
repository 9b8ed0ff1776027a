"""``wmr bench``: every agent on the same episodes, ranked, written to results/ and printed.

Conditions: ``paper`` and ``nominal`` are deterministic (one episode each); ``random`` runs the held-out
seeds seed, seed + 1, ..., and the difficulty sweep reruns those seeds at each level of the env's
``difficulty`` knob (level 1 is ``random`` itself). With ``--stressors`` each chosen stressor of
``wmr_gym.stressors`` is swept alone over :data:`STRESSOR_LEVELS` on the same seeds of ``random``
(level 0 is ``random`` itself; each episode draws its stressor in [0, level]). Without ``--agents``, beside each classical agent
runs its shipped tuned gains (``<agent>-tuned``, :mod:`wmr_baselines.tuned`) on the scenarios themselves
(not the sweep's other levels), so paper and tuned gains are ranked side by side at little cost;
with ``--agents`` exactly the named agents run (``fsmc-tuned`` is a name like any other). On the ``random``
scenario the rliable statistics across training seeds (:mod:`wmr_bench.statistics`) are added.
Outputs, written as one set: the plots (each as PNG and PDF),
results.csv, report.md and results.json go into a new folder beside the output folder, which then
replaces it whole (``wmr_files.atomic.replace_directory_atomically``), so the output folder holds the
complete previous set or the complete new one, whenever the run is stopped.

results.json schema 4 (:data:`SCHEMA`; :mod:`wmr_bench.results` reads 1 to 4): schema 3 plus, on the ``random``
condition's ranking entries, ``regret_bound`` and ``regret_realistic`` (mean IAE over the clairvoyant bound's and the
realistic MPC's IAE at the entry's P_avg, :mod:`wmr_bench.regret`, from the env's shipped front file
(:func:`wmr_bench.front.shipped_front`: ``front.json`` for WMRSlip-v0, ``front_realistic.json`` for WMRSlipRealistic-v0, its
bound on the real loop and its ``mpc-predicted`` front) unless ``BenchSettings.front`` names another; ``front`` says
which; files written before the bound have ``regret_oracle`` in its place), ``privileged`` on every entry and row (``mpc-oracle``:
never ranked, rank null), and on every episode row ``fallbacks``, ``solve_time_median_us``, ``solve_time_p99_us``
(an optimizing agent's, else null); ``settings.solvers``: how IPOPT evaluates each MPC agent's problem (compiled C
and the compiler, or CasADi's SX virtual machine and why), also printed once as a note; ``failures``: each agent that
failed on a condition (:mod:`wmr_bench.guard`: agent, run, condition, step, seeds, reason), left out of that condition's
ranking. Schema 3 is schema 2 plus the ``protocol`` block
(:mod:`wmr_bench.protocol`: what two result files must share to be merged by ``wmr compare``) and
``settings.user_agents`` (your own agents' specs). Schema 2 was schema 1 plus each
episode row's ``training_seed`` (a learned agent's, else null), ``per_seed`` (per condition, each
learned agent's ranking entry per training seed), ``statistics`` (rliable, per random condition) and
``settings.tuned`` (the tuned agents run beside).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import multiprocessing
import os
import signal
import sys
import textwrap
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

from tqdm import tqdm

from wmr_baselines import LEARNED
from wmr_bench import report
from wmr_bench.choices import DEFAULT_SCENARIOS, Runs, UsageError, build_agents, check_result_set_folder, training_seed, tuned_companions
from wmr_bench.engine import MAX_WORKERS, end_with_parent
from wmr_bench.episodes import Condition, Episode, run_condition
from wmr_bench.guard import DEFAULT_TIMEOUT_S, Failure
from wmr_bench.ranking import episode_row, rank, rank_per_seed
from wmr_bench.styles import MAX_SMALL_MULTIPLES
from wmr_files import provenance
from wmr_files.atomic import FIGURE_FORMATS, replace_directory_atomically, write_text
from wmr_files.output_manifest import RESULT_SET, exclusive, write_manifest
from wmr_gym import ENV_ID, REALISTIC_ENV_ID, WMRConfig
from wmr_gym.disturbances import MAX_DIFFICULTY
from wmr_gym.metrics import RESAMPLES

SCHEMA = 4
DEFAULT_EPISODES = 100
MAX_EPISODES = 10_000
"""Most held-out episodes per condition. The run streams (memory flat in the episodes), but results.json
and results.csv hold a row per agent, condition and episode (about 1 kB each, also held in memory until
written): 10,000 episodes of the default 8 agents over its 7 conditions are about 0.6 GB of rows and
files, and the run time grows with them (about 20 s per 100 episodes of the default run here)."""
DEFAULT_SEED = 100_000
"""First held-out seed; training draws its episodes from other seeds (see the README)."""
DEFAULT_DIFFICULTIES = (0.0, 0.5, 1.0, 1.5, 2.0)
DETERMINISTIC = ("paper", "nominal")
ENV_IDS = (ENV_ID, REALISTIC_ENV_ID)
STRESSOR_LEVELS: dict[str, tuple[float, ...]] = {
    "position_noise": (0.005, 0.01, 0.02, 0.05),
    "heading_noise": (0.01, 0.02, 0.05, 0.1),
    "velocity_noise": (0.05, 0.1, 0.2, 0.5),
    "latency": (1, 2, 3, 5),
    "actuator_lag": (0.01, 0.02, 0.05, 0.1),
    "model_mismatch": (0.05, 0.1, 0.2, 0.3),
}
"""The levels each stressor sweep runs besides 0 (units: m, rad, m/s, control periods, s, fraction)."""
FIGURE_WORKERS = 2
"""Most processes drawing figures (:func:`figure_engine`): the figures are few, and a CPU stays for the statistics."""
STRESSOR_UNITS = {"position_noise": "m", "heading_noise": "rad", "velocity_noise": "m/s", "latency": "periods",
                  "actuator_lag": "s", "model_mismatch": "fraction"}  # fmt: skip


@dataclass
class BenchSettings:
    """What ``wmr bench`` runs and writes; ``agents=None`` is every registered agent."""

    agents: list[str] | dict[str, Any] | None = None
    """Agent names; or a dict name -> agent object or spec, exactly those run (as ``user_agents``)."""
    models: dict[str, Any] = field(default_factory=dict)
    """Learned agents by name: stored model directories, one or several runs each (``ppo`` replaces the shipped one)."""
    user_agents: dict[str, Any] = field(default_factory=dict)
    """Your own agents by name, run beside ``agents``: objects (a controller, a policy, a function, a torch module) or
    ``module:attr`` / ``path/to/file.py:attr`` specs (:mod:`wmr_bench.agent_spec`)."""
    scenarios: Sequence[str] = DEFAULT_SCENARIOS
    episodes: int = DEFAULT_EPISODES
    seed: int = DEFAULT_SEED
    difficulties: Sequence[float] = DEFAULT_DIFFICULTIES
    stressors: Sequence[str] = ()
    """Stressors to sweep alone (names of ``STRESSOR_LEVELS``); none by default."""
    env_id: str = ENV_ID
    """The env every condition runs on: WMRSlip-v0, or WMRSlipRealistic-v0 (every stressor on)."""
    out: Path | None = Path("results")
    """The output folder, replaced whole by the new result set; None writes nothing (:func:`wmr_bench.evaluation.evaluate`)."""
    plots: bool = True
    plot_agents: Sequence[str] | None = None
    """The agents of the control-signal figures (at most ``MAX_SMALL_MULTIPLES``); None: the laws without their twins."""
    json_only: bool = False
    command: str = "wmr bench"
    progress: bool = True
    tuned: bool = True
    engine: Any = None
    """None: local (``workers``); else a :mod:`wmr_bench.engine` engine, each condition a task."""
    workers: int = 1
    """Without ``engine``: processes forked from this one that run the conditions, each a task
    (:func:`run_episodes`); 1: this process. ``wmr bench`` gives one per CPU (``--num-cpus``, ``--serial``)."""
    front: Path | None = None
    """The ``wmr front`` file of the regret columns (None: the env's shipped one, :func:`wmr_bench.front.shipped_front`)."""
    agent_timeout: float | None = DEFAULT_TIMEOUT_S
    """Longest ``predict`` call [s] before the agent is failed (None or 0: no limit; :mod:`wmr_bench.guard`)."""

    def __post_init__(self) -> None:
        """Every setting checked before anything runs (UsageError naming the option)."""
        if self.agent_timeout is not None and not (isinstance(self.agent_timeout, (int, float)) and 0 <= self.agent_timeout < 1e6):
            raise UsageError(f"--agent-timeout must be a number of seconds in [0, 1e6) (0: no limit), got {self.agent_timeout!r}")
        if isinstance(self.agents, dict):
            self.user_agents, self.agents = {**self.agents, **self.user_agents}, list(self.agents)
        objects = [agent for agent in self.agents or () if not isinstance(agent, str)]
        if objects:
            raise UsageError(f"agents holds names; give agent objects by name: user_agents={{'mine': {type(objects[0]).__name__}(...)}}")
        for name, paths in self.models.items():
            if not all(isinstance(path, (str, Path)) for path in ([paths] if isinstance(paths, (str, Path)) else paths
                                                                  if isinstance(paths, (list, tuple)) else [paths])):  # fmt: skip
                raise UsageError(f"models[{name!r}] must be stored model directories; give agent objects by name: "
                                 f"user_agents={{{name!r}: {type(paths).__name__}(...)}}")  # fmt: skip
        if not isinstance(self.episodes, int) or not 1 <= self.episodes <= MAX_EPISODES:
            raise UsageError(f"--episodes must be an integer in [1, {MAX_EPISODES}], got {self.episodes!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise UsageError(f"--seed must be a non-negative integer, got {self.seed!r}")
        if any(not 0.0 <= level <= MAX_DIFFICULTY for level in self.difficulties):
            raise UsageError(f"--difficulties must be numbers in [0, {MAX_DIFFICULTY:g}], got {list(self.difficulties)}")
        unknown = [name for name in self.stressors if name not in STRESSOR_LEVELS]
        if unknown:
            raise UsageError(f"unknown stressor {unknown[0]!r}; valid choices: all, {', '.join(STRESSOR_LEVELS)}")
        if self.env_id not in ENV_IDS:
            raise UsageError(f"unknown --env {self.env_id!r}; valid choices: {', '.join(ENV_IDS)}")
        if self.stressors and self.env_id != ENV_ID:
            raise UsageError(f"--stressors sweeps each stressor alone on {ENV_ID}; it cannot be combined with --env {self.env_id}")
        if self.stressors and "random" not in self.scenarios:
            raise UsageError("--stressors sweeps the random scenario's episodes; add random to --scenarios")
        if self.plot_agents is not None and not 1 <= len(self.plot_agents) <= MAX_SMALL_MULTIPLES:
            raise UsageError(f"--plot-agents takes 1 to {MAX_SMALL_MULTIPLES} agents, got {len(self.plot_agents)}")
        if not isinstance(self.workers, int) or not 1 <= self.workers <= MAX_WORKERS:
            raise UsageError(f"--num-cpus must be an integer in [1, {MAX_WORKERS}], got {self.workers!r}")
        if self.out is not None:
            check_result_set_folder(Path(self.out))

    @property
    def seeds(self) -> list[int]:
        return list(range(self.seed, self.seed + self.episodes))


def plan(settings: BenchSettings) -> list[tuple[Condition, list[int | None]]]:
    """The conditions to run and their episodes' seeds (None: deterministic scenario)."""
    conditions: list[tuple[Condition, list[int | None]]] = []
    for scenario in settings.scenarios:
        if scenario in DETERMINISTIC:
            conditions.append((Condition(scenario, env_id=settings.env_id), [None]))
        else:
            levels = sorted({1.0, *map(float, settings.difficulties)})
            conditions += [(Condition(scenario, level, env_id=settings.env_id), list(settings.seeds)) for level in levels]
            conditions += [(Condition(scenario, 1.0, name, level), list(settings.seeds))
                           for name in settings.stressors for level in STRESSOR_LEVELS[name]]  # fmt: skip
    return conditions


def sweep_of(conditions: Sequence[Condition]) -> dict[float, str]:
    """difficulty -> condition name of the random scenario's levels (empty without ``random``)."""
    return {c.difficulty: c.name for c in conditions if c.scenario not in DETERMINISTIC and c.stressor is None}


def stressor_sweeps_of(conditions: Sequence[Condition]) -> dict[str, dict[float, str]]:
    """stressor -> (level -> condition name), level 0 being the random scenario without stressors."""
    sweeps: dict[str, dict[float, str]] = {}
    for c in conditions:
        if c.stressor is not None:
            sweeps.setdefault(c.stressor, {0.0: Condition(c.scenario, c.difficulty).name})[c.level] = c.name
    return sweeps


def run_episodes(agents: dict[str, Any], conditions: Sequence[tuple[Condition, list[int | None]]], progress: bool,
                 beside: Sequence[str] = (), main: Sequence[str] = (), engine: Any = None, workers: int = 1,
                 timeout_s: float | None = DEFAULT_TIMEOUT_S) -> list[Episode]:  # fmt: skip
    """Every agent on every condition's episodes, except the ``beside`` agents, which run on the ``main`` conditions only;
    on ``engine`` (one task per condition) when given, else on ``workers`` forked processes (:func:`forked_workers`),
    else here. The episodes come back in the order of the conditions, wherever they ran: each condition is computed
    by the same code on the same agents, so the results are the same bit for bit (compute times aside). An agent that
    fails (:mod:`wmr_bench.guard`, ``timeout_s`` per call) gives an episode with ``failure`` set; the others go on. A
    forked worker that ends in the middle of a condition (an agent's ``os._exit``, a signal, the out-of-memory killer)
    has that condition rerun agent by agent, each in a worker of its own (:func:`rerun_alone`)."""
    options = {"timeout_s": timeout_s, "tolerate_failures": True}
    work = [({name: agent for name, agent in agents.items() if name not in beside or condition.name in main}, condition, seeds, options)
            for condition, seeds in conditions]  # fmt: skip
    episodes: list[Episode] = []
    with tqdm(total=sum(len(a) * len(seeds) for a, _, seeds, _ in work), unit="episode", desc="wmr bench", disable=not progress,
              file=sys.stderr) as bar:  # fmt: skip
        if engine is None and min(workers, len(work)) < 2:
            for chosen, condition, seeds, _ in work:
                bar.set_postfix_str(condition.name)
                episodes += run_condition(chosen, condition, seeds, on_done=bar.update, **options)
            return episodes
        with forked_workers(work, min(workers, len(work))) if engine is None else nullcontext(engine) as runner:
            longest_first = sorted(range(len(work)), key=lambda i: -len(work[i][0]) * len(work[i][2]))
            futures = {i: runner.submit(run_work, i) if engine is None else runner.submit(run_condition, *work[i][:3], **options)
                       for i in longest_first}  # fmt: skip
            ran: dict[int, list[Episode]] = {}
            for i in range(len(work)):
                try:
                    ran[i] = futures[i].result()
                except BrokenProcessPool:  # a worker ended: every condition not yet back is rerun below
                    if engine is not None:
                        raise
                bar.update(len(work[i][0]) * len(work[i][2]))
        for i in range(len(work)):
            episodes += ran[i] if i in ran else rerun_alone(work[i])
    return episodes


def rerun_alone(item: Work) -> list[Episode]:
    """The condition of ``item`` run agent by agent, each in a forked worker of its own: an agent whose worker ends gives
    an episode with ``failure`` set (its process ended), the others their episodes, as one run gives them."""
    chosen, condition, seeds, options = item
    episodes: list[Episode] = []
    for name, agent in chosen.items():
        with forked_workers([({name: agent}, condition, seeds, options)], 1) as pool:
            try:
                episodes += pool.submit(run_work, 0).result()
            except BrokenProcessPool:
                reason = "its process ended during the condition (os._exit, a signal or the out-of-memory killer)"
                failure = Failure(name, condition.name, 0, tuple(seeds), reason)
                episodes.append(Episode(name, condition, seeds[0], {}, 0.0, None, failure=failure))
    return episodes


Work = tuple[dict[str, Any], Condition, list[int | None], dict[str, Any]]
"""A condition's agents, the condition, its seeds and :func:`~wmr_bench.episodes.run_condition`'s options."""
_WORK: list[Work] = []
"""In a worker of :func:`forked_workers`: the run's conditions with their agents, inherited at the fork."""


def _inherit(work: list[Work], parent: int) -> None:
    """A worker's start: keep the run's work, leave Ctrl-C to the parent, which stops the workers, and end with the
    parent if it is killed (:func:`wmr_bench.engine.end_with_parent`)."""
    global _WORK
    _WORK = work
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    end_with_parent(parent)


def run_work(index: int) -> list[Episode]:
    """A task of :func:`forked_workers`: the episodes of the ``index``-th condition."""
    chosen, condition, seeds, options = _WORK[index]
    return run_condition(chosen, condition, seeds, **options)


@contextmanager
def forked_workers(work: list[Work], workers: int) -> Iterator[ProcessPoolExecutor]:
    """``workers`` processes forked from this one, each holding ``work`` (the agents as built here, never pickled: an
    agent defined in a script or a test runs there as here); a task names a condition by its index
    (:func:`run_work`), and only its episodes are sent back. Torch runs one thread in them, as here. If the run
    stops (Ctrl-C, an agent's error), the workers are ended at once, their pending conditions dropped."""
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"), initializer=_inherit, initargs=(work, os.getpid()))
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        for process in set(multiprocessing.active_children()) - before:
            process.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def local_workers(requested: int) -> int:
    """The processes a local bench can fork: ``requested``, or 1 where forking is unsafe or unavailable (no ``fork``
    start method, or CUDA initialized in this process: a forked child cannot use it)."""
    if "fork" not in multiprocessing.get_all_start_methods():
        return 1
    torch = sys.modules.get("torch")
    if torch is not None and torch.cuda.is_initialized():
        return 1
    return requested


def results_document(settings: BenchSettings, agents: Sequence[str], skipped: Sequence[str], rows: list[dict[str, Any]],
                     elapsed: float, tuned: Sequence[str] = (), learned: Sequence[str] = ()) -> dict[str, Any]:  # fmt: skip
    from wmr_bench.agent_spec import describe
    from wmr_bench.protocol import protocol
    from wmr_bench.statistics import across_runs

    config = WMRConfig()
    random_conditions = [c for c in dict.fromkeys(row["condition"] for row in rows) if c in settings.scenarios and c not in DETERMINISTIC]
    document = {
        "schema": SCHEMA,
        "env_id": settings.env_id,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "elapsed_s": elapsed,
        "versions": provenance.versions(),
        "machine": provenance.machine(),
        "settings": {
            "command": settings.command,
            "agents": list(agents),
            "models": {name: [str(path) for path in ([paths] if isinstance(paths, (str, Path)) else paths)]
                       for name, paths in settings.models.items()},  # ppo absent: the shipped model
            "user_agents": {name: describe(spec) for name, spec in settings.user_agents.items()},
            "scenarios": list(settings.scenarios),
            "episodes": settings.episodes,
            "seeds": settings.seeds,
            "difficulties": sorted({1.0, *map(float, settings.difficulties)}),
            "stressor_levels": {name: [0, *STRESSOR_LEVELS[name]] for name in settings.stressors},
            "dt": config.dt,
            "horizon_steps": config.max_episode_steps,
            "confidence": 0.95,
            "ci_method": f"BCa bootstrap of the mean (scipy.stats.bootstrap), {RESAMPLES} resamples from numpy.random.default_rng(0) "
                         "(wmr_gym.metrics.mean_ci); a single episode or equal values: the point (mean, mean)",
            "compute_time_us": "agent predict wall time per robot and period, amortised over the batch of the condition's episodes",
            "solve_time_us": "an optimizing agent's wall time per robot-step solve: median and 99th percentile per episode "
                             "(rows), their medians over the episodes (ranking)",
            "tuned": list(tuned),
            "learned": list(learned),
            "engine": settings.engine.describe() if settings.engine is not None else {"engine": "this process"}
                      if local_workers(settings.workers) < 2 else {"engine": "forked processes", "cpus": local_workers(settings.workers)},
        },
        "skipped": list(skipped),
        "episodes": rows,
        "ranking": rank(rows),
        "per_seed": rank_per_seed(rows, learned),
        "statistics": {condition: across_runs(rows, condition, learned) for condition in random_conditions},
    }
    randomized = any(scenario not in DETERMINISTIC for scenario in settings.scenarios)
    block = {**document["settings"], "seeds": settings.seeds if randomized else []}
    document = {**document, "protocol": protocol(block, settings.env_id, [condition.name for condition, _ in plan(settings)])}
    add_front(document, settings)
    return document


def add_front(document: dict[str, Any], settings: BenchSettings) -> None:
    """The regret columns of the run's front file (``settings.front``, else the env's shipped one): :func:`apply_front`."""
    from wmr_bench.front import shipped_front

    path = Path(settings.front) if settings.front is not None else shipped_front(settings.env_id)
    if path is None:
        document["front"] = None
        return
    apply_front(document, path, settings.env_id)


def apply_front(document: dict[str, Any], path: Path, env_id: str, display: str | None = None) -> None:
    """The regret columns (:mod:`wmr_bench.regret`) on the ranking of the condition the front was measured on (the
    random scenario at difficulty 1 of ``env_id``, an env with a shipped front file), and ``front``: which file
    (``display``: how to name it, default its path), its command and episodes (None: no front)."""
    from wmr_bench.front import SHIPPED_ENVS, read_front
    from wmr_bench.regret import add_regrets

    front = read_front(path)
    document["front"] = None
    if front is None or env_id not in SHIPPED_ENVS or "random" not in document["ranking"]:
        return
    add_regrets(document["ranking"]["random"], front["fronts"])
    document["front"] = {"file": display or str(path), "command": front["command"], "episodes": front["episodes"],
                         "seeds": front["seeds"], "fronts": front["fronts"], "privileged": front["privileged"],
                         "protocol": front.get("protocol")}  # fmt: skip


FigureJob = tuple[str, str, Callable[..., Any], tuple[Any, ...]]
"""A figure to write: (PNG file name, caption, the plotting function, its arguments, the output path last)."""


def series_figures(out: Path, episodes: Sequence[Episode], main: Sequence[str],
                   plot_agents: Sequence[str] | None = None) -> list[FigureJob]:  # fmt: skip
    """The figures drawn from the kept time series, per main condition: the XY paths and the control signals
    (``plot_agents``: the latter's agents, ``wmr_bench.plots.plotted_agents``)."""
    from wmr_bench import plots

    jobs: list[FigureJob] = []
    for condition in main:
        series = {e.agent: e.series for e in episodes if e.condition.name == condition and e.series is not None}
        seed = next(e.seed for e in episodes if e.condition.name == condition and e.series is not None)
        label = condition if seed is None else f"{condition}, seed {seed}"
        xy, signals = f"xy_paths_{condition}.png", f"control_signals_{condition}.png"
        caption = f"XY paths against the reference ({label}; the paper's Fig. 2)"
        jobs.append((xy, caption, plots.xy_paths, (series, caption, out / xy)))
        caption = f"Applied v and ω ({label}; the paper's Fig. 3)"
        jobs.append((signals, caption, functools.partial(plots.control_signals, chosen=plot_agents), (series, caption, out / signals)))
    return jobs


def summary_figures(out: Path, ranking: dict[str, Any], main: Sequence[str], sweep: dict[float, str], statistics: dict[str, Any],
                    stressor_sweeps: dict[str, dict[float, str]], fronts: dict[str, Any] | None = None) -> list[FigureJob]:  # fmt: skip
    """The figures drawn from the ranking and the statistics: per-agent dots, performance profiles, the sweeps, and
    IAE against P_avg with the achievable ``fronts`` (:mod:`wmr_bench.front`) where there are some."""
    from wmr_bench import plots

    jobs: list[FigureJob] = []
    if "random" in ranking and fronts:
        caption = "IAE against P_avg (random scenario), mean and 95% BCa CI, with the achievable fronts of `wmr front`"
        jobs.append(("iae_vs_p_avg_random.png", caption, plots.iae_against_effort,
                     (ranking["random"], fronts, caption, out / "iae_vs_p_avg_random.png")))  # fmt: skip
    for metric, label in (("iae", "IAE [m s]"), ("p_avg", "P_avg")):
        name = f"{metric}_per_agent.png"
        caption = f"{label} per agent and scenario: mean (dot) and 95% BCa CI (whiskers) where there are several episodes"
        jobs.append((name, caption, plots.metric_dots, (ranking, main, metric, label, out / name)))
    for condition, entry in statistics.items():
        name = f"performance_profile_{condition}.png"
        caption = f"Performance profiles ({condition}): fraction of episodes (x training seeds) with IAE below tau; learned agents' band"
        jobs.append((name, caption, plots.performance_profiles, (entry, caption, out / name)))
    if len(sweep) > 1:
        caption = "IAE against the difficulty knob (random scenario), mean and 95% BCa CI"
        jobs.append(("iae_vs_difficulty.png", caption, plots.iae_vs_difficulty, (ranking, sweep, out / "iae_vs_difficulty.png")))
    for stressor, levels in stressor_sweeps.items():
        for metric, label in (("iae", "IAE [m s]"), ("p_avg", "P_avg")):
            name = f"{metric}_vs_{stressor}.png"
            title = f"{label.split()[0]} against {stressor}, random scenario"
            level_label = f"{stressor} [{STRESSOR_UNITS[stressor]}] (each episode draws it in [0, level])"
            caption = f"{label} against {stressor} alone (random scenario), mean and 95% BCa CI"
            jobs.append((name, caption, plots.metric_against_level, (ranking, levels, metric, label, level_label, title, out / name)))
    return jobs


def draw(function: Callable[..., Any], args: tuple[Any, ...]) -> float:
    """Write one figure; returns the seconds it took (a task of :func:`figure_engine`)."""
    started = time.perf_counter()
    function(*args)
    return time.perf_counter() - started


def figure_workers() -> int:
    """The processes :func:`figure_engine` draws in: one per CPU, at most :data:`FIGURE_WORKERS`."""
    return min(FIGURE_WORKERS, os.cpu_count() or 1)


@contextmanager
def figure_engine() -> Iterator[Any]:
    """Where the figures are written: forked worker processes (:func:`figure_workers`), which draw while
    this process ranks the episodes and computes the statistics; with one CPU, this process
    (``wmr_bench.engine.SerialEngine``). The workers only draw (matplotlib), from arguments sent to them."""
    from wmr_bench import plots  # noqa: F401  (imported once, before the fork: the workers inherit it)
    from wmr_bench.engine import SerialEngine

    count = figure_workers()
    if count < 2:
        yield SerialEngine()
        return
    with ProcessPoolExecutor(count, mp_context=multiprocessing.get_context("fork"), initializer=end_with_parent,
                             initargs=(os.getpid(),)) as pool:  # fmt: skip
        yield pool


def flatten_runs(agents: dict[str, Any], learned: Sequence[str]) -> tuple[dict[str, Any], dict[str, tuple[str, int | None]]]:
    """Each agent, a learned agent's runs (:class:`wmr_bench.choices.Runs`) one by one (``NAME#SEED``), and each
    label's (agent name, training seed): the training seed of a learned agent's card, None for a classical agent."""
    runs: dict[str, Any] = {}
    identity: dict[str, tuple[str, int | None]] = {}
    for name, agent in agents.items():
        members = agent.members(name) if isinstance(agent, Runs) else [(name, training_seed(agent), agent)]
        for label, seed, member in members:
            runs[label] = member
            identity[label] = (name, seed if name in learned else None)
    return runs, identity


def run_bench(settings: BenchSettings, stream: TextIO | None = None) -> dict[str, Any]:
    """Run, rank, write the outputs under ``settings.out`` and print the ranking; returns results.json's content.
    The output folder is locked for the whole run (:func:`wmr_files.output_manifest.exclusive`): a second bench on
    the same folder is refused, and the folder is checked again just before the new set replaces it."""
    if settings.out is None:  # nothing written (wmr_bench.evaluate): nothing to lock
        return _run_bench(settings, stream)
    with exclusive(Path(settings.out)):
        return _run_bench(settings, stream)


def _run_bench(settings: BenchSettings, stream: TextIO | None = None) -> dict[str, Any]:
    stream = stream or sys.stdout
    started = time.perf_counter()
    agents, skipped = build_agents(settings.agents, dt=WMRConfig().dt, models=settings.models, user=settings.user_agents,
                                   env_id=settings.env_id)  # fmt: skip
    tuned = []
    for name in tuned_companions(list(agents)) if settings.tuned and settings.agents is None else []:
        try:  # a broken tuned-gains file drops its own companion, said in a note, and no other agent
            agents.update(build_agents([name], dt=WMRConfig().dt)[0])
            tuned.append(name)
        except UsageError as error:
            skipped.append(str(error))
    unknown = [name for name in settings.plot_agents or () if name not in agents]
    if unknown:
        raise UsageError(f"--plot-agents names {unknown[0]!r}, which does not run; running: {', '.join(agents)}")
    from wmr_bench.front import check_front, shipped_front

    shipped = shipped_front(settings.env_id)
    if shipped is not None:  # a bad, foreign or changed front file (the shipped one's seal too): refused before any episode
        check_front(settings.front if settings.front is not None else shipped, settings.env_id)
    learned = [name for name in agents if name in LEARNED or name in settings.models or isinstance(agents[name], Runs)]
    solvers = {name: agent.solver_mode for name, agent in agents.items() if hasattr(type(agent), "solver_mode")}  # compiled here, once
    for mode in dict.fromkeys(solvers.values()):
        print(f"note: {', '.join(name for name, each in solvers.items() if each == mode)}: IPOPT evaluates the problem by {mode}",
              file=stream)
    runs, identity = flatten_runs(agents, learned)
    if "torch" in sys.modules:  # the ppo agent: its small MLP is ~50x faster single-threaded on a shared 2-core machine
        sys.modules["torch"].set_num_threads(1)
    conditions = plan(settings)
    names = [c.name for c, _ in conditions]
    main = [name for name in names if name in settings.scenarios]
    ran = run_episodes(runs, conditions, settings.progress, beside=tuned, main=main, engine=settings.engine,
                       workers=local_workers(settings.workers), timeout_s=settings.agent_timeout or None)  # fmt: skip
    failures = [e.failure for e in ran if e.failure is not None]
    failed = {(identity[f.agent][0], f.condition) for f in failures}  # a run of a learned agent fails its agent
    ran = [e for e in ran if e.failure is None and (identity[e.agent][0], e.condition.name) not in failed]
    labels: dict[str, list[str]] = {}  # each agent's run labels, in order
    for label, (name, _) in identity.items():
        labels.setdefault(name, []).append(label)
    episodes, rows = [], []
    for e in ran:
        name, seed = identity[e.agent]
        episode = dataclasses.replace(e, agent=name, series=e.series if e.agent == labels[name][0] else None)  # the first run's plotted
        episodes.append(episode)
        rows.append({**episode_row(episode), "training_seed": seed})
    sweep = sweep_of([c for c, _ in conditions])
    stressor_sweeps = stressor_sweeps_of([c for c, _ in conditions])
    out = None if settings.out is None else Path(settings.out)
    results: dict[str, Any] = {}
    written = []
    drawing = [0.0, 0.0]  # the figures' drawing seconds (summed over the workers), and the seconds the run waited for them
    draws = out is not None and settings.plots and not settings.json_only

    def rank_all() -> None:
        results.update(results_document(settings, list(agents), skipped, rows, elapsed=time.perf_counter() - started, tuned=tuned,
                                        learned=learned))  # fmt: skip
        results["settings"]["runs"] = {name: labels[name] for name in learned}
        results["settings"]["solvers"] = solvers
        results["failures"] = [{**f.row(), "agent": identity[f.agent][0], "run": f.agent} for f in failures]

    def write_set(folder: Path) -> None:
        with figure_engine() as engine:
            jobs = series_figures(folder, episodes, main, settings.plot_agents) if draws else []
            futures = [engine.submit(draw, function, args) for _, _, function, args in jobs]  # drawn while the statistics run
            rank_all()
            if draws:
                more = summary_figures(folder, results["ranking"], main, sweep, results["statistics"], stressor_sweeps,
                                       (results["front"] or {}).get("fronts"))
                futures += [engine.submit(draw, function, args) for _, _, function, args in more]
                jobs += more
            waited = time.perf_counter()
            drawing[0] = sum(future.result() for future in futures)
            drawing[1] = time.perf_counter() - waited
        figures = [(name, caption) for name, caption, _, _ in jobs]
        if not settings.json_only:
            written.extend(str(Path(name).with_suffix(f".{kind}")) for name, _ in figures for kind in FIGURE_FORMATS)
            results["elapsed_s"] = time.perf_counter() - started
            written.append(write_text(folder / "results.csv", report.episodes_csv(rows)).name)
            written.append(write_text(folder / "report.md", report.markdown_report(results, main, sweep, figures, stressor_sweeps)).name)
        results["elapsed_s"] = time.perf_counter() - started
        written.append(write_text(folder / "results.json", json.dumps(results, indent=1, allow_nan=False) + "\n").name)
        write_manifest(folder, RESULT_SET, settings.command)

    if out is not None:
        check_result_set_folder(out)  # the user may have added a file while the episodes ran: refused before the figures
        replace_directory_atomically(out, write_set, check=lambda: check_result_set_folder(out))  # and while they were drawn
    else:
        rank_all()
    for note in skipped:
        print(f"note: {note}; skipped", file=stream)
    for failure in results["failures"]:
        seeds = failure["seeds"]
        where = f"seeds {seeds[0]}..{seeds[-1]}" if seeds[0] is not None else "its episode"
        print(report.printable(f"note: agent {failure['agent']!r} failed on {failure['condition']} at step {failure['step']} ({where}): "
                               f"{failure['reason']}; left out of that condition's ranking"), file=stream)  # fmt: skip
    print(report.terminal_ranking(results["ranking"], main), file=stream)
    for condition, header, table in report.tuned_tables(results, main):
        print(f"\n== Paper (default) gains beside tuned gains, {condition}\n{report.text_table(header, table)}", file=stream)
    for statistics in report.learned_statistics(results):
        header, table = report.statistics_cells(statistics)
        title = textwrap.fill(f"== {report.statistics_title(statistics)}", report.TERMINAL_WIDTH, subsequent_indent="   ")
        print(f"\n{title}\n{report.text_table(header, table)}", file=stream)
    if len(sweep) > 1:
        print("\n" + report.terminal_sweep(results["ranking"], sweep, "d", "IAE against difficulty (random scenario)"), file=stream)
    for stressor, levels in stressor_sweeps.items():
        title = f"IAE against {stressor} [{STRESSOR_UNITS[stressor]}] (random scenario)"
        print("\n" + report.terminal_sweep(results["ranking"], levels, stressor, title), file=stream)
    elapsed = time.perf_counter() - started
    if out is not None:
        print(f"\nwrote {len(written)} files to {out}/ in {elapsed:.1f} s", file=stream)
    if draws:
        print(f"figures: {drawing[1]:.1f} s of the wall time ({100 * drawing[1] / elapsed:.0f} %) waited for, "
              f"{drawing[0]:.1f} s of drawing in {figure_workers()} process(es)", file=stream)  # fmt: skip
    return results
