"""``wmr tune-learner``: an RL algorithm's hyperparameters tuned with Optuna on one stated budget, as the laws' gains are.

A study searches one algorithm's hyperparameters (:data:`SPACES`, the parameters and ranges of rl-zoo3's samplers,
``rl_zoo3.hyperparams_opt``, with the network widths and batch sizes narrowed to what two CPU cores train) over its
shipped YAML (``train/<algo>.yml``; PPO's is ``train/ppo_objective.yml``, both on the objective reward). A trial

1. writes its YAML entry: the base entry with the sampled keys replaced (:func:`trial_entry`), a file of data;
2. trains from scratch for ``steps`` env steps with ``wmr train`` on it (seed ``seed``, no evaluation; with ``backend``
   ``"sbx"`` SBX's SAC, TD3, TQC or CrossQ, ``wmr train --backend sbx``, faster on a CPU: benchmarks/sbx_speed.py),
   storing :data:`TRIAL_CHECKPOINTS` checkpoints on the way, so that a trial a killed run left running continues from its
   newest one when the study is resumed (replay buffer included; its robots' episodes start anew there, so it is not bit
   for bit the uninterrupted trial, and its card lists both segments); a scored trial's checkpoints are deleted;
3. runs the last model on the tuning robots of the laws' tuner (:data:`wmr_bench.tuning.TUNING_SEED` ..
   ``TUNING_SEED + episodes - 1`` of the random scenario of WMRSlip-v0: never a training, evaluation or benchmark seed)
   and scores mean(IAE + lambda t_f P_avg) (eq. 42), lambda the YAML's ``objective_lambda`` (the reward's own, in the
   MPCs' units: the laws' tuner's objective at its lambda = lambda t_f, t_f = 10 s), minimised.

The budget is ``trials`` x ``steps`` training env steps (the evaluation episodes besides), the same for every algorithm
given the same arguments; the first trial of a new study is the base YAML itself when its values lie in the space (so
the tuned entry is never worse than the shipped one on the tuning robots), and TPE (:func:`wmr_bench.tuning.tpe_sampler`:
seeded, multivariate, constant liar) asks the rest. A trial that fails to train (a
hyperparameter combination the algorithm refuses, a NaN) scores infinity.
The study lives in an Optuna journal (``OUT/<algo>/study.journal``), so ``resume`` continues a killed study as
``wmr tune`` does (:func:`wmr_bench.tuning.run_study`). The result is ``OUT/<algo>/<algo>-tuned.yml``, the best trial's
entry in rl-zoo3's format (``wmr train --algo ALGO --conf-file`` it), and ``<algo>-tuned.json``, its card: budget, seeds,
space, every trial's hyperparameters and figures, command, versions, wall time.
"""

from __future__ import annotations

import functools
import math
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from wmr_bench.tuning import TUNING_SEED, Objective, open_study, rollout, run_study, tpe_sampler
from wmr_files.atomic import write_text
from wmr_gym.metrics import mean_metrics
from wmr_gym.validation import check_choice, check_integer

ALGORITHMS = ("ppo", "sac", "td3", "tqc", "crossq")
"""What ``wmr tune-learner`` tunes: PPO and the off-policy algorithms of ``wmr train``."""

TRIAL_CHECKPOINTS = 4
"""Checkpoints a trial stores, every ``steps // TRIAL_CHECKPOINTS`` env steps: what a killed trial continues from."""
MAX_TRIALS, MAX_STEPS, MAX_EPISODES = 10_000, 10**9, 4096


def _widths(*sizes: int, critic: str | None = None, critic_factor: int = 1) -> dict[str, Any]:
    """Named network layouts: two hidden layers of each width (``critic``: a dict layout whose critic is wider)."""
    if critic is None:
        return {str(w): [w, w] for w in sizes}
    return {f"{w}-{critic_factor * w}": {"pi": [w, w], critic: [critic_factor * w, critic_factor * w]} for w in sizes}


NETWORKS: dict[str, dict[str, Any]] = {
    "ppo": _widths(64, 128, 256, critic="vf"),
    "sac": _widths(64, 128, 256),
    "td3": _widths(64, 128, 256),
    "tqc": _widths(64, 128, 256),
    "crossq": _widths(64, 128, 256, critic="qf", critic_factor=2),
}
"""``net_arch`` choices per algorithm (rl-zoo3's small/medium, a width between; CrossQ's critic twice as wide, as its
shipped YAML has it)."""


def _off_policy(tau: bool = True) -> dict[str, tuple]:
    space: dict[str, tuple] = {"one_minus_gamma": ("log", 1e-4, 0.03), "learning_rate": ("log", 1e-5, 2e-3),
                               "batch_size_pow": ("int", 6, 9), "gradient_steps": ("int", 1, 8)}  # fmt: skip
    if tau:
        space["tau"] = ("log", 1e-3, 0.08)
    return space


SPACES: dict[str, dict[str, tuple]] = {
    "ppo": {"one_minus_gamma": ("log", 1e-4, 0.1), "learning_rate": ("log", 1e-5, 3e-3), "batch_size_pow": ("int", 8, 12),
            "n_steps_pow": ("int", 5, 9), "n_epochs": ("int", 1, 20), "gae_lambda": ("float", 0.8, 1.0),
            "clip_range": ("float", 0.05, 0.4), "log_std_init": ("float", -4.0, 0.0)},
    "sac": _off_policy(),
    "td3": {**_off_policy(), "noise_type": ("choice", "normal", "ornstein-uhlenbeck"), "noise_std": ("log", 0.01, 0.5)},
    "tqc": {**_off_policy(), "n_quantiles": ("int", 5, 50), "top_quantiles_to_drop_per_net": ("int", 0, 4)},
    "crossq": _off_policy(tau=False),
}  # fmt: skip
"""Per algorithm, each searched parameter: ("log" | "float", low, high), ("int", low, high) or ("choice", values...);
and ``net_arch`` over :data:`NETWORKS`. rl-zoo3's ranges (``sample_ppo_params``, ``sample_sac_params``, ``sample_td3_params``,
TQC's quantiles) but: batch sizes 64..512 off-policy and 256..4096 for PPO's 32 robots (rl-zoo3: 4..2048 and 8..512),
gradient steps per vector step of 8 robots 1..8 (an update-to-data ratio 1/8..1: rl-zoo3's train_freq = gradient_steps
for one env), PPO's log_std_init in [-4, 0] (rl-zoo3's [-4, 1]: above 0 the exploration noise's own effort dominates
the objective, docs/learning.md) and no entropy bonus (rl-zoo3 searches ent_coef; here the exploration is log_std_init's,
and ent_coef stays the base YAML's 0); CrossQ (not in rl-zoo3) takes SAC's space less tau (it has no target network)."""


def search_space(algo: str) -> dict[str, Any]:
    """The Optuna distributions of ``algo``'s search."""
    from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

    space: dict[str, Any] = {}
    for name, (kind, *values) in SPACES[algo].items():
        if kind == "choice":
            space[name] = CategoricalDistribution(values)
        elif kind == "int":
            space[name] = IntDistribution(*values)
        else:
            space[name] = FloatDistribution(*values, log=kind == "log")
    space["net_arch"] = CategoricalDistribution(list(NETWORKS[algo]))
    return space


def _policy_kwargs(entry: dict[str, Any]) -> dict[str, Any]:
    from wmr_train.hyperparams import literal

    value = entry.get("policy_kwargs", {})
    value = literal("policy_kwargs", value) if isinstance(value, str) else dict(value)
    if any(isinstance(item, type) for item in value.values()):
        raise ValueError("the base entry's policy_kwargs names a class (nn.<activation>); tune-learner writes data only: give it "
                         "without one")  # fmt: skip
    return value


def trial_entry(algo: str, base: dict[str, Any], params: dict[str, Any]) -> dict[str, Any]:
    """The YAML entry of a trial of ``algo``: ``base`` (an rl-zoo3 entry) with the sampled ``params`` written as its keys."""
    entry = dict(base)
    policy = _policy_kwargs(base)
    for name, value in params.items():
        if name == "one_minus_gamma":
            entry["gamma"] = 1.0 - float(value)
        elif name.endswith("_pow"):
            entry[name.removesuffix("_pow")] = 2 ** int(value)
        elif name == "net_arch":
            policy["net_arch"] = NETWORKS[algo][value]
        elif name == "log_std_init":
            policy["log_std_init"] = float(value)
        elif name == "n_quantiles":
            policy["n_quantiles"] = int(value)
        else:
            entry[name] = value.item() if isinstance(value, np.generic) else value
    entry["policy_kwargs"] = policy
    if algo == "ppo":  # as rl-zoo3's sampler: a minibatch no larger than the rollout (n_steps x n_envs)
        entry["batch_size"] = min(int(entry["batch_size"]), int(entry["n_steps"]) * int(entry.get("n_envs", 1)))
    return entry


def params_of(algo: str, base: dict[str, Any]) -> dict[str, Any] | None:
    """The searched parameters of the base entry itself (the study's first trial); None when a value lies outside the space."""
    policy = _policy_kwargs(base)
    params: dict[str, Any] = {}
    for name, (kind, *values) in SPACES[algo].items():
        if name == "one_minus_gamma":
            value: Any = round(1.0 - float(base.get("gamma", 0.99)), 12)
        elif name.endswith("_pow"):
            size = int(base.get(name.removesuffix("_pow"), 0))
            value = size.bit_length() - 1 if size > 0 and size & (size - 1) == 0 else None
        elif name in ("log_std_init", "n_quantiles"):
            value = policy.get(name, {"log_std_init": 0.0, "n_quantiles": 25}[name])
        else:
            value = base.get(name)
        inside = value in values if kind == "choice" else value is not None and values[0] <= value <= values[1]
        if not inside:
            return None
        params[name] = value
    network = next((key for key, layout in NETWORKS[algo].items() if layout == policy.get("net_arch")), None)
    if network is None:
        return None
    return {**params, "net_arch": network}


@dataclass(frozen=True)
class LearnerTuneSettings:
    """One ``wmr tune-learner`` run: the algorithm, its base YAML, the budget (``trials`` x ``steps``), the tuning robots
    (``episodes``), the seeds of training (``seed``) and of the sampler (``sampler_seed``), where it goes."""

    algo: str
    trials: int = 16
    steps: int = 200_000
    episodes: int = 16
    seed: int = 0
    sampler_seed: int = 0
    conf_file: Path | None = None
    out: Path = Path("runs/tune-learner")
    resume: bool = False
    command: str = "wmr tune-learner"
    backend: str = "torch"

    def __post_init__(self) -> None:
        check_choice("algo", self.algo, ALGORITHMS)
        check_integer("trials", self.trials, 1, MAX_TRIALS)
        check_integer("steps", self.steps, 1, MAX_STEPS)
        check_integer("episodes", self.episodes, 1, MAX_EPISODES)
        check_integer("seed", self.seed, 0, 2**31 - 1)
        from wmr_train import sbx_backend  # numpy only; SBX itself is imported by algorithm()

        check_choice("backend", self.backend, sbx_backend.BACKENDS)
        if self.backend == "sbx":  # refused before any trial: an algorithm SBX does not train here, SBX not installed
            sbx_backend.algorithm(self.algo, {})
        self.lam  # noqa: B018 (the base conf is checked before any trial: an objective reward)

    @property
    def base_file(self) -> Path:
        from wmr_train.hyperparams import DEFAULT_FILE, conf_file

        if self.conf_file is not None:
            return Path(self.conf_file)
        return DEFAULT_FILE.with_name("ppo_objective.yml") if self.algo == "ppo" else conf_file(self.algo)

    @property
    def base_entry(self) -> dict[str, Any]:
        import yaml

        from wmr_train.hyperparams import load

        load(self.base_file)  # refuses a malformed file, naming its key
        return dict(yaml.safe_load(self.base_file.read_text())["WMRSlip-v0"])

    @property
    def lam(self) -> float:
        """The base entry's objective reward lambda (the score weighs P_avg by it); ValueError without one."""
        reward = (self.base_entry.get("env_kwargs") or {}).get("reward") or {}
        lam = reward.get("objective_lambda") if isinstance(reward, dict) else None
        if not isinstance(lam, (int, float)) or isinstance(lam, bool) or not lam > 0:
            raise ValueError(f"--conf-file {self.base_file}: its env_kwargs reward has no objective_lambda > 0; the tuner scores "
                             "IAE + lambda t_f P_avg with the reward's own lambda")  # fmt: skip
        return float(lam)

    @property
    def directory(self) -> Path:
        return Path(self.out) / self.algo


def evaluate_trial(params: dict[str, Any], *, algo: str, base: dict[str, Any], steps: int, seed: int, episodes: int, lam: float,
                   directory: str, backend: str = "torch") -> dict[str, Any]:  # fmt: skip
    """One trial (module docstring): its YAML, ``wmr train`` from scratch (or on from the newest checkpoint a killed
    run left), the last model on the tuning robots."""
    import json

    import yaml

    from wmr_bench.seeds import seed_state
    from wmr_train.agent import LearnedAgent
    from wmr_train.cli import main as train_main
    from wmr_train.cli import selected_name
    from wmr_train.model_store import CARD

    folder = trial_folder(Path(directory), params)
    run_folder, name = folder / "run", selected_name(algo)
    state, newest = seed_state(run_folder, steps, name)  # as a killed seed of wmr train --seeds resumes
    if state != "done":  # a trial a killed run left trained and unscored needs no training
        entry = trial_entry(algo, base, params)
        conf = write_text(folder / "conf.yml", yaml.safe_dump({"WMRSlip-v0": entry}, sort_keys=False))
        argv = ["--algo", algo, "--backend", backend, "--conf-file", str(conf), "--total-steps", str(steps), "--seed", str(seed),
                "--eval-freq", "0", "--checkpoint-freq", str(max(steps // TRIAL_CHECKPOINTS, 1)), "--no-progress-bar",
                "--out", str(run_folder), *([] if newest is None else ["--resume", str(newest)])]  # fmt: skip
        try:
            status = train_main(argv)
        except (RuntimeError, ValueError) as error:  # a NaN in the networks, a combination torch refuses
            return {"value": math.inf, "error": " ".join(str(error).split())[:300], "env_steps": 0}
        if status != 0:
            return {"value": math.inf, "error": f"wmr train exited with status {status}", "env_steps": 0}
    for replay_buffers in (run_folder / "last_model", run_folder / "checkpoints"):  # the selected model is the same policy
        shutil.rmtree(replay_buffers, ignore_errors=True)
    train_s = json.loads((run_folder / name / CARD).read_text())["wall_time_s"]  # every segment's, a killed one's to its checkpoint
    run = rollout(LearnedAgent(run_folder / name, name=f"{algo}-trial"), num_envs=episodes, seed=TUNING_SEED)
    objective = Objective("iae", lam * len(run.errors) * run.dt)  # lambda t_f, t_f the tuning episodes' horizon
    metrics = run.metrics()
    return {"value": objective.value(metrics), **mean_metrics(metrics), "diverged": int(run.terminated.sum()), "env_steps": steps,
            "train_s": round(train_s, 1), "model": str(run_folder / name)}  # fmt: skip


def trial_folder(directory: Path, params: dict[str, Any]) -> Path:
    """A trial's folder, named by a digest of its hyperparameters: a trial asked again (a trial a killed run left
    running) continues in its own folder, from its newest checkpoint."""
    import hashlib
    import json

    digest = hashlib.sha256(json.dumps(params, sort_keys=True).encode()).hexdigest()[:12]
    return directory / "trials" / f"trial_{digest}"


def tune_learner(settings: LearnerTuneSettings, engine: Any, progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run the study of ``settings`` on ``engine``; write ``<algo>-tuned.yml`` and its card. Returns the card."""
    import json

    import yaml
    from optuna.trial import TrialState

    from wmr_files import provenance

    directory = settings.directory
    base = settings.base_entry
    space = search_space(settings.algo)
    attributes = {"algo": settings.algo, "base": base, "steps": settings.steps, "episodes": settings.episodes,
                  "first_seed": TUNING_SEED, "seed": settings.seed, "sampler_seed": settings.sampler_seed, "lambda": settings.lam,
                  "space": {k: repr(v) for k, v in space.items()}, "backend": settings.backend}  # fmt: skip
    attributes = json.loads(json.dumps(attributes))  # the journal's JSON form, so a resumed study compares equal
    sampler = functools.partial(tpe_sampler, settings.sampler_seed)
    study = open_study(directory / "study.journal", "iae+lam*tf*p_avg", "minimize", sampler, attributes, settings.resume)
    evaluate = functools.partial(evaluate_trial, algo=settings.algo, base=base, steps=settings.steps, seed=settings.seed,
                                 episodes=settings.episodes, lam=settings.lam, directory=str(directory),
                                 backend=settings.backend)  # fmt: skip
    started = time.perf_counter()

    def report(trial: Any) -> None:
        if progress is not None:
            attrs = trial.user_attrs
            progress(f"{settings.algo} trial {trial.number}: IAE {attrs.get('iae', math.nan):.4g}, "
                     f"P_avg {attrs.get('p_avg', math.nan):.4g}, {attrs.get('train_s', 0)} s {attrs.get('error', '')}")  # fmt: skip

    run = run_study(study, space, evaluate, settings.trials, engine, first=params_of(settings.algo, base),
                    on_trial=report)  # fmt: skip
    completed = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    best = min(completed, key=lambda t: t.value)
    if not math.isfinite(best.value):
        raise ValueError(f"every trial of {settings.algo} failed ({completed[0].user_attrs.get('error')})")
    entry = trial_entry(settings.algo, base, best.params)
    budget = {"trials": settings.trials, "steps_per_trial": settings.steps, "trials_completed": len(completed),
              "env_steps_used": int(sum(t.user_attrs.get("env_steps", 0) for t in completed)),
              "tuning_episodes_per_trial": settings.episodes}  # fmt: skip
    figures = ("iae", "p_avg", "diverged")
    card = {
        "format": "wmr-tuned-learner", "version": 1, "algo": settings.algo, "backend": settings.backend,
        "base_conf_file": str(settings.base_file),
        "objective": {"lambda": settings.lam,
                      "formula": f"mean of IAE + {settings.lam:g} t_f P_avg (eq. 42, t_f the episodes' horizon), minimised"},
        "result": {"best_trial": best.number, "value": best.value, **{f"tuning_{k}": best.user_attrs.get(k) for k in figures},
                   "base_value": _first_value(completed, params_of(settings.algo, base))},
        "hyperparameters": entry,
        "budget": budget,
        "seeds": {"training": settings.seed, "tuning_first": TUNING_SEED, "tuning_count": settings.episodes,
                  "sampler": settings.sampler_seed,
                  "note": "tuning robots of the laws' tuner; the benchmark's held-out seeds start at 100000"},
        "space": attributes["space"],
        "trials": [{"number": t.number, "params": t.params, "value": t.value,
                    **{k: t.user_attrs.get(k) for k in (*figures, "train_s", "error")}} for t in completed],
        "command": settings.command, "engine": engine.describe(), "wall_time_s_this_run": round(time.perf_counter() - started, 1),
        "trials_this_run": run.evaluated, "resumed_trials": run.resumed,
        "study": {"journal": str(directory / "study.journal")},
        "versions": {**provenance.versions(), "optuna": provenance.package_version("optuna")}, "machine": provenance.machine(),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }  # fmt: skip
    header = (f"# {settings.algo} tuned by `{settings.command}`: the best of {len(completed)} trials of {settings.steps} env steps, "
              f"value {best.value:.5g} (card: {settings.algo}-tuned.json)\n")  # fmt: skip
    write_text(directory / f"{settings.algo}-tuned.yml", header + yaml.safe_dump({"WMRSlip-v0": entry}, sort_keys=False))
    write_text(directory / f"{settings.algo}-tuned.json", json.dumps(card, indent=1, allow_nan=True) + "\n")
    return card


def _first_value(trials: list[Any], first: dict[str, Any] | None) -> float | None:
    """The base entry's own trial's value (None when it was not in the space)."""
    return next((t.value for t in trials if first is not None and t.params == first), None)
