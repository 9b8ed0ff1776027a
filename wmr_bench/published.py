"""The results published on the documentation site: result files committed under ``docs/results/`` and the
tables of the pages generated from them.

``make results`` runs the benchmark into ``results/published/`` (:data:`SETS`: the default run with every
stressor sweep, the realistic env, ``wmr paper``, and the model-predictive agents beside the tuned laws), then
``python -m wmr_bench.published``, which

1. publishes each set into ``docs/results/<set>/``: its result file with the aggregates whole (rankings,
   statistics, settings, machine and versions) and, of the per-episode rows, only the slice
   :func:`trimmed` keeps (the scenarios' first :data:`SLICE_EPISODES` held-out episodes, every agent: the
   rows a test reruns), and the figures of :data:`FIGURES` (PNG and PDF);
2. writes each table of :func:`tables` as a Markdown file under ``docs/results/tables/``, which the pages
   include (``--8<-- "docs/results/tables/NAME.md"``).

The tables are a pure function of the committed files (the result sets, the shipped tuned-gains cards of
``baselines/tuned/``, ``docs/pareto.json`` and the fronts ``wmr_bench/front.json``), so a test can regenerate
them and compare, and no benchmark number is typed into a page by hand. Machine timings (the ranking's compute
time per step) are left out: they belong on the performance page with their machine and date.
"""

from __future__ import annotations

import argparse
import functools
import json
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from wmr_bench import ranking, report
from wmr_bench.bench import STRESSOR_LEVELS, stressor_sweeps_of, sweep_of
from wmr_bench.episodes import Condition
from wmr_bench.results import read_results
from wmr_files.atomic import write_text

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
"""The committed result sets, one folder each, and ``tables/``, the generated tables."""
SCRATCH = ROOT / "results" / "published"
"""Where ``make results`` runs the benchmark, one folder per set, before publishing."""
SETS = {"bench": "results.json", "realistic": "results.json", "paper": "paper.json", "mpc": "results.json"}
"""Result set folder -> its result file (``make results`` writes them)."""
REALISTIC_TUNED = {"held-out": "results.json", "fresh": "results.json"}
"""The realistic env's gains compared, in ``docs/results/realistic-tuned/<set>/``: every classical law with its paper,
ideal-loop tuned and realistic tuned gains and every ``-predicted`` law, on ``WMRSlipRealistic-v0``'s 100 held-out
random episodes (``held-out``, seeds 100000..) and on 100 episodes no tuning, training or evaluation had used
(``fresh``, ``--seed 200000``); each file's ``settings.command`` is its run, its rows cut by :func:`trimmed`,
outside ``make results``."""
REAL_LOOP_LEARNED = "real-loop-learned"
"""The real loop's learned agent (``distilled-realistic``, its five training seeds as one ``--model``) beside every agent of
:data:`REALISTIC_TUNED`'s runs, on the same two episode sets, in ``docs/results/<REAL_LOOP_LEARNED>/<set>/results.json`` (each
file's ``settings.command`` is its run, its rows cut by :func:`trimmed`), outside ``make results``."""
REAL_LOOP_LEARNED_AGENT = "distilled-realistic"
LEADERBOARD = "leaderboard"
"""The RL leaderboard (docs/learning.md): the learners trained from scratch, each a ``--model ALGO-scratch=DIR`` of its
training seeds, beside the default run's agents on WMRSlip-v0's two episode sets of :data:`REALISTIC_TUNED` (held-out and
fresh), in ``docs/results/<LEADERBOARD>/<set>/results.json`` (``python -m wmr_bench.published --leaderboard SOURCE``
trims ``SOURCE/<set>/results.json`` into it; each file's ``settings.command`` is its run), outside ``make results``."""
REPRESENTATION = ROOT / "docs" / "results" / "off-policy-representation"
"""The search of ``train/sac.yml``'s representation (``benchmarks/off_policy_representation.py``): one ``.jsonl`` line per
evaluated chunk of a run."""
SCRATCH_SUFFIX = "-scratch"
"""The name ending of a leaderboard learner (``sac-scratch``): trained from scratch, no expert, no classical base."""
REAL_LOOP_MPC = {"held-out": ("ablation", "estimator"), "fresh": ("fresh",)}
"""The MPC on a real loop (``mpc-real-loop``, docs/mpc.md), in ``docs/results/real-loop-mpc/<run>/results.json``: per episode
set of :data:`REALISTIC_TUNED`, the ``wmr bench --env WMRSlipRealistic-v0`` runs of its parts on that set's episodes (each
file's ``settings.command``; rows cut by :func:`trimmed`), outside ``make results``; their agents are set against the
classical laws of the same set's realistic-tuned run."""
REAL_LOOP_PARTS = {"mpc": "none", "mpc-predicted": "delay (with the predictor's lag inversion)", "mpc-lag-model": "lag model",
                   "mpc-estimated": "estimator", "mpc-delay-lag": "delay + lag model", "mpc-real-loop": "delay + lag model + estimator",
                   "mpc-real-loop-share0.5": "delay + lag model (tau half the nominal) + estimator",
                   "mpc-real-loop-lam1e-04": "delay + lag model + estimator, lam = 1e-4"}
"""The parts each agent of the real-loop runs has (``benchmarks/real_loop_ablation.py``), in the table's order; the MPC's gains
are ``mpc``'s defaults (lam = 3e-6) unless said."""
DISTILLATION = ROOT / "docs" / "distillation_results.json"
"""The distilled agent's training seeds evaluated together: the ranking, per-seed figures and rliable statistics of a
``wmr bench --model NAME=DIR,DIR,DIR`` run (its ``command`` field), whose runs ``wmr distill`` makes, outside
``make results``."""
DISTILLATION_CURVES = ROOT / "docs" / "distillation_curves.json"
"""The learning curves of the distillation runs and of from-scratch PPO on the training-time evaluation range
(``python -m wmr_bench.curves``, its ``command`` field)."""
TQC_PROBES = ROOT / "docs" / "results" / "tqc-probes" / "curves.json"
SNAPSHOT_ENSEMBLES = ROOT / "docs" / "results" / "snapshot_ensembles.json"
"""The probes of TQC's steady state (docs/learning.md, "Where TQC loses its IAE"): ``python -m wmr_bench.curves
--from-logs`` over each probe run and the tuned runs of the same seeds it is set against (its ``command`` field)."""
SLICE_EPISODES = 3
"""Per-episode rows kept in a published benchmark file: each scenario's first held-out episodes (and the
deterministic ones), every agent."""
STRESSOR_FIGURES = tuple(f"{metric}_vs_{name}.png" for name in STRESSOR_LEVELS for metric in ("iae", "p_avg"))
FIGURES = {
    "bench": ("xy_paths_paper.png", "control_signals_paper.png", "iae_per_agent.png", "p_avg_per_agent.png",
              "iae_vs_difficulty.png", "performance_profile_random.png", "iae_vs_p_avg_random.png", *STRESSOR_FIGURES),
    "realistic": ("iae_per_agent.png",),
    "paper": ("fig2_xy_paths.png", "fig3_control_signals.png"),
    "mpc": ("iae_vs_p_avg_random.png", "xy_paths_paper.png"),
}  # fmt: skip
"""The figures published beside each set's result file (each with its PDF)."""
PARETO = ROOT / "docs" / "pareto.json"
FRONT = ROOT / "wmr_bench" / "front.json"
"""The shipped fronts (``wmr front``), which the benchmark's regret columns read."""
TUNED = ROOT / "baselines" / "tuned"
LEARNER_TUNING = ROOT / "data" / "tuning" / "learners"
"""The committed studies of ``wmr tune-learner`` (docs/learning.md): ``<algo>/<algo>-tuned.{yml,json}`` and the study's
Optuna journal ``<algo>/study.journal``, copied from the study's ``--out`` folder (its trials' models are not kept)."""
MACHINE_COLUMNS = ("µs/step", "µs/solve (p99)")
"""Ranking columns that are machine timings, left out of the published tables."""


def without_columns(header: Sequence[str], rows: Sequence[Sequence[str]], drop: Sequence[str] = MACHINE_COLUMNS) -> str:
    """A Markdown table of ``header`` and ``rows`` without the columns named in ``drop``."""
    keep = [i for i, name in enumerate(header) if name not in drop]
    return report.markdown_table([header[i] for i in keep], [[row[i] for i in keep] for row in rows])


def ranking_table(results: dict[str, Any], condition: str) -> str:
    return without_columns(*report.ranking_cells(results["ranking"][condition]))


def conditions_of(settings: dict[str, Any]) -> list[Condition]:
    """The random scenario's conditions of a run, rebuilt from its settings (difficulty levels, stressor levels)."""
    conditions = [Condition("random", float(level)) for level in settings["difficulties"]]
    return conditions + [Condition("random", 1.0, name, float(level)) for name, levels in settings.get("stressor_levels", {}).items()
                         for level in levels if level != 0]  # fmt: skip


def ratio(value: float) -> str:
    """'1.3x', '17x', '468x': two significant digits below 10, whole numbers above."""
    return f"{value:.2g}x" if value < 10 else f"{value:.0f}x"


def stressor_table(results: dict[str, Any]) -> str:
    """Mean IAE per agent with no stressor and at each stressor's highest level, with its ratio to no stressor and
    the diverged episodes there."""
    sweeps = stressor_sweeps_of(conditions_of(results["settings"]))
    by_condition = {condition: {e["agent"]: e for e in entries} for condition, entries in results["ranking"].items()}
    base = by_condition["random"]
    highest = {name: max(levels) for name, levels in sweeps.items()}
    header = ["agent", "none", *(f"{name.replace('_', ' ')} {level:g}" for name, level in highest.items())]
    rows = []
    for entry in results["ranking"]["random"]:
        agent = entry["agent"]
        if not all(agent in by_condition[sweeps[name][level]] for name, level in highest.items()):
            continue
        cells = [report.number(entry["iae_mean"])]
        for name, level in highest.items():
            at = by_condition[sweeps[name][level]][agent]
            diverged = f", {at['n_diverged']} diverged" if at["n_diverged"] else ""
            cells.append(f"{report.number(at['iae_mean'])} ({ratio(at['iae_mean'] / base[agent]['iae_mean'])}){diverged}")
        rows.append([agent, *cells])
    return report.markdown_table(header, rows)


def difficulty_table(results: dict[str, Any]) -> str:
    sweep = sweep_of(conditions_of({**results["settings"], "stressor_levels": {}}))
    return report.markdown_table(*report.sweep_cells(results["ranking"], sweep, cell=lambda e: report.with_interval(e, "iae")))


def tuning_table(results: dict[str, Any], tuned_folder: Path = TUNED) -> str:
    """Per classical agent: mean IAE on the tuning robots with its default and tuned gains (the cards), then on the
    held-out episodes (the default run's random ranking), and the front point's tuning IAE."""
    header, rows = report.tuned_cells(results["ranking"]["random"], results["settings"].get("tuned", []))
    cards = {path.stem: json.loads(path.read_text()) for path in sorted(tuned_folder.glob("*.json"))}
    out_header = ["agent", "tuning robots: IAE default -> tuned", *header[1:], "front point (lambda 0.01): tuning IAE, P_avg"]
    out_rows = []
    for row in rows:
        agent = row[0]
        card = cards.get(f"{agent}-tuned")
        front = cards.get(f"{agent}-tuned-lam0.01")
        tuning = "" if card is None else (f"{report.number(card['result']['defaults_tuning_iae'])} -> "
                                          f"{report.number(card['result']['tuning_iae'])}")  # fmt: skip
        front_cell = "" if front is None else ", ".join(report.number(front["result"][key]) for key in ("tuning_iae", "tuning_p_avg"))
        out_rows.append([agent, tuning, *row[1:], front_cell])
    return report.markdown_table(out_header, out_rows)


def gains_table(agent: str, tuned_folder: Path = TUNED) -> str:
    """``agent``'s gains: its defaults, its shipped tuned gains (mean IAE) and its front point (IAE + 0.01 P_avg, a
    column only where that file is shipped: an MPC's effort weight is one of its gains), from the tuned-gains files'
    cards."""
    cards = {path.stem: json.loads(path.read_text()) for path in sorted(tuned_folder.glob(f"{agent}-tuned*.json"))}
    tuned, front = cards.get(f"{agent}-tuned"), cards.get(f"{agent}-tuned-lam0.01")
    defaults = (tuned or front)["result"]["defaults"]
    columns = [("tuned (mean IAE)", tuned), *([("front point (IAE + 0.01 P_avg)", front)] if front else [])]
    rows = [[f"`{gain}`", f"{value:.4g}", *(f"{card['gains'][gain]:.4g}" if card else "" for _, card in columns)]
            for gain, value in defaults.items()]  # fmt: skip
    return report.markdown_table(["gain", "default", *(label for label, _ in columns)], rows)


def learner_tuning_table(folder: Path = LEARNER_TUNING) -> str:
    """Per committed study of ``wmr tune-learner`` (:data:`LEARNER_TUNING`, its card): the backend, the budget (trials x
    env steps, the trials' training time), the objective J (mean IAE + lambda t_f P_avg on the tuning robots) with
    its IAE and P_avg for the base YAML's own trial and for the best trial, and the best trial's sampled parameters
    (the names of ``wmr_bench.learner_tuning.SPACES``)."""
    header = ["algorithm", "backend", "budget: trials x env steps", "trials' training [min]", "base YAML: J (IAE, P_avg)",
              "tuned: J (IAE, P_avg)", "best trial: number, training [s]", "its parameters"]  # fmt: skip
    figures = lambda t: f"{report.number(t['value'])} ({report.number(t['iae'])}, {report.number(t['p_avg'])})"  # noqa: E731
    rows = []
    for path in sorted(folder.glob("*/*-tuned.json")):
        card = json.loads(path.read_text())
        trials, budget, result = card["trials"], card["budget"], card["result"]
        base = next(t for t in trials if t["value"] == result["base_value"])
        best = next(t for t in trials if t["number"] == result["best_trial"])
        params = ", ".join(f"{name} {value:.3g}" if isinstance(value, float) else f"{name} {value}"
                           for name, value in best["params"].items())  # fmt: skip
        rows.append([card["algo"], card["backend"], f"{budget['trials_completed']} x {budget['steps_per_trial']:,}",
                     f"{sum(t['train_s'] or 0 for t in trials) / 60:.0f}", figures(base), figures(best),
                     f"{best['number']}, {best['train_s']:.0f}", params])  # fmt: skip
    return report.markdown_table(header, rows)


def tuned_agents(tuned_folder: Path = TUNED) -> list[str]:
    """The classical agents with shipped tuned gains, in the one order of the figures (gains tuned on WMRSlip-v0: a
    ``-realistic-tuned`` file, or a ``-predicted`` law's, has no column in the default run's tables)."""
    from wmr_baselines import CLASSICAL
    from wmr_baselines.tuned import SUFFIX
    from wmr_bench.styles import agent_order

    return agent_order({path.stem.partition(SUFFIX)[0] for path in tuned_folder.glob("*.json")} & set(CLASSICAL))


def table_i(document: dict[str, Any]) -> str:
    from wmr_bench.paper import table_rows

    return report.markdown_table(*table_rows({row["agent"]: row for row in document["episodes"]}))


def claims_table(document: dict[str, Any]) -> str:
    rows = [[c["claim"], f"**{c['verdict']}**", c["evidence"]] for c in document["claims"]]
    return report.markdown_table(["claim", "verdict", "evidence"], rows)


def claims_tuned_table(document: dict[str, Any]) -> str:
    changes = document.get("claims_with_tuned_gains") or []
    return report.markdown_table(["claim", "paper gains", "tuned gains", "changes with tuning"],
                                 [[c["claim"], c["verdict_paper_gains"], f"**{c['verdict_tuned_gains']}**",
                                   "**yes**" if c["changes_with_tuning"] else "no"] for c in changes])  # fmt: skip


def pareto_table(document: dict[str, Any]) -> str:
    """``wmr pareto``'s entries: IAE and P_avg with their intervals, front membership."""
    header = ["agent", "IAE [m s]", "P_avg", "diverged", "front"]
    rows = [[e["agent"], report.with_interval(e, "iae"), report.with_interval(e, "p_avg"), report.diverged(e),
             "*" if e.get("pareto") else ""] for e in document["entries"]]  # fmt: skip
    return report.markdown_table(header, rows)


def front_table(document: dict[str, Any]) -> str:
    """``wmr front``'s MPC points: per lambda, each MPC front's IAE and P_avg with their intervals, fallbacks and
    divergences (a lambda a front did not run: blank)."""
    names = [name for name in document["fronts"] if name != "bound"]
    header = ["lambda"]
    for name in names:
        label = f"{name} (privileged)" if document["privileged"][name] else name
        header += [f"{label} IAE [m s]", f"{name} P_avg", f"{name} fallbacks"]
    lams = sorted({point["lam"] for name in names for point in document["fronts"][name]})
    rows = []
    for lam in lams:
        row = [f"{lam:g}"]
        for name in names:
            entry = next((point for point in document["fronts"][name] if point["lam"] == lam), None)
            row += ["", "", ""] if entry is None else [report.with_interval(entry, "iae"), report.with_interval(entry, "p_avg"),
                                                      f"{entry['fallbacks']} ({report.diverged(entry)} div.)"]  # fmt: skip
        rows.append(row)
    return report.markdown_table(header, rows)


def bound_table(document: dict[str, Any]) -> str:
    """The clairvoyant bound's points (:mod:`wmr_bench.bound_front`): per lambda, mean IAE and P_avg with intervals, mean
    J_lam, its solves and failed solves, the points a warm start kept, and whether the point is on the front."""
    header = ["lambda", "IAE [m s]", "P_avg", "mean J", "solves (failed)", "kept warm starts", "on the front"]
    rows = [[f"{e['lam']:g}", report.with_interval(e, "iae"), report.with_interval(e, "p_avg"), f"{e['j_mean']:.4g}",
             f"{e['solves']} ({e['failed_solves']})", str(e["kept_warm_starts"]), "no" if e.get("dominated") else "yes"]
            for e in sorted(document["fronts"]["bound"], key=lambda e: e["lam"])]  # fmt: skip
    return report.markdown_table(header, rows)


def price_table(document: dict[str, Any]) -> str:
    """The price of information: each realistic MPC point's mean IAE over the bound's envelope at its mean P_avg (its
    regret to the bound), and the oracle MPC's likewise."""
    from wmr_bench.bound_front import supporting_iae

    bound = document["fronts"]["bound"]
    header = ["front", "lambda", "IAE [m s]", "P_avg", "the bound's IAE at that P_avg", "price (IAE / bound)"]
    rows = []
    for name in (name for name in document["fronts"] if name != "bound"):
        for point in document["fronts"][name]:
            floor = supporting_iae(bound, point["p_avg_mean"])
            rows.append([name, f"{point['lam']:g}", f"{point['iae_mean']:.4g}", f"{point['p_avg_mean']:.4g}", f"{floor:.4g}",
                         f"{point['iae_mean'] / floor:.3g}" if floor > 0 else ""])  # fmt: skip
    return report.markdown_table(header, rows)


def regret_table(results: dict[str, Any], front: dict[str, Any]) -> str:
    """Per agent of the random ranking: IAE, P_avg, regret to each ranked front (the bound first), whether its IAE is within
    10 % of the realistic front's at its P_avg, and the realistic points that dominate it (lower IAE at no more P_avg)."""
    realistic = front["fronts"]["realistic"]
    names = [name for name in report.RANKED_FRONTS if name in front["fronts"]]
    header = ["agent", "IAE [m s]", "P_avg", *(f"regret ({name})" for name in names), "within 10 % of the realistic front",
              "dominated by realistic points (lambda)"]  # fmt: skip
    rows = []
    for entry in results["ranking"]["random"]:
        regrets = [entry.get(f"regret_{name}") for name in names]
        realistic_regret = entry.get("regret_realistic")
        within = "" if realistic_regret is None else ("yes" if realistic_regret <= 1.1 else "no")
        dominating = [f"{point['lam']:g}" for point in realistic
                      if point["iae_mean"] < entry["iae_mean"] and point["p_avg_mean"] <= entry["p_avg_mean"]]  # fmt: skip
        rows.append([report.agent_label(entry), report.with_interval(entry, "iae"), report.with_interval(entry, "p_avg"),
                     *("" if r is None else f"{r:.3g}" for r in regrets), within, ", ".join(dominating) or "none"])  # fmt: skip
    return report.markdown_table(header, rows)


REFRONTED = ("bench", "mpc", "realistic", "realistic-tuned/held-out")
"""The committed sets on the held-out episodes whose regret columns ``--refront`` recomputes (each against its env's
shipped front, :func:`wmr_bench.front.shipped_front`; the realistic-tuned ``fresh`` set is of other episodes)."""


def refront(names: Sequence[str] = REFRONTED, root: Path = RESULTS, front: Path | None = None) -> list[Path]:
    """The committed result sets ``names``: their regret columns and ``front`` block recomputed against the front file
    (None: the shipped one of each set's env) as ``wmr bench`` computes them at the end of a run
    (:func:`wmr_bench.bench.apply_front`; the regrets depend on each entry's mean IAE and P_avg and on the front alone),
    and their IAE-P_avg figure, where the set has one, redrawn with the new fronts, for a front regenerated after the sets
    ran."""
    from wmr_bench import plots
    from wmr_bench.bench import apply_front, summary_figures
    from wmr_bench.front import shipped_front

    written = []
    for name in names:
        path = root / name / SETS.get(name, "results.json")
        document = json.loads(path.read_text())
        for entry in document["ranking"].get("random", []):
            for key in [key for key in entry if key.startswith("regret_")]:
                del entry[key]
        file = front if front is not None else shipped_front(document["env_id"])
        apply_front(document, file, document["env_id"], display=str(file.relative_to(ROOT)))
        written.append(write_text(path, json.dumps(document, indent=1, allow_nan=False) + "\n"))
        for _, _, draw, arguments in summary_figures(path.parent, document["ranking"], ["random"], {}, {}, {},
                                                           (document["front"] or {}).get("fronts")):  # fmt: skip
            if draw is plots.iae_against_effort and arguments[-1].with_suffix(".png").exists():
                written.append(draw(*arguments))
    return written


def seeds_table(summary: dict[str, Any]) -> str:
    """Each learned agent's runs of a multi-seed evaluation (:data:`DISTILLATION`): per training seed, its IAE and
    P_avg with their intervals on the random scenario's held-out episodes."""
    cell = lambda run, metric: (f"{report.number(run[f'{metric}_mean'])} [{report.number(run[f'{metric}_ci_low'])}, "  # noqa: E731
                                f"{report.number(run[f'{metric}_ci_high'])}]")
    rows = [[agent, str(run["training_seed"]), cell(run, "iae"), cell(run, "p_avg"), str(run["n_diverged"])]
            for agent, runs in summary["per_seed"].items() if len(runs) > 1 for run in runs]  # fmt: skip
    return report.markdown_table(["agent", "training seed", "IAE [m s]", "P_avg", "diverged"], rows)


def statistics_table(summary: dict[str, Any]) -> str:
    """rliable's statistics of each learned agent of several training seeds over its seeds and the episodes: IQM and
    mean IAE with their stratified-bootstrap intervals, and the probability of improvement over each classical agent
    it is compared with."""
    interval = lambda entry: f"{report.number(entry['value'])} [{report.number(entry['ci_low'])}, {report.number(entry['ci_high'])}]"  # noqa: E731
    rows = [[agent, ", ".join(map(str, entry["training_seeds"])), interval(entry["iqm"]), interval(entry["mean"]), other,
             interval(p) if p["ci_low"] is not None else report.number(p["value"])]
            for agent, entry in summary["statistics"].items() if entry["learned"] and len(entry["training_seeds"]) > 1
            for other, p in entry["probability_of_improvement"].items()]  # fmt: skip
    return report.markdown_table(["agent", "training seeds", "IQM IAE [m s]", "mean IAE [m s]", "over", "P(improvement)"], rows)


def curves_table(document: dict[str, Any]) -> str:
    """Per run of a learning-curves file (:data:`DISTILLATION_CURVES`): its first and last evaluated models and the one
    of lowest mean IAE, each with its env steps, IAE and P_avg (intervals over the curve's episodes)."""
    header = ["run", "first: steps", "IAE [m s]", "P_avg", "last: steps", "IAE [m s]", "P_avg", "lowest IAE: steps", "IAE [m s]"]
    rows = []
    for run, curve in document["runs"].items():
        first, last = curve["points"][0], curve["points"][-1]
        best = min(curve["points"], key=lambda point: point["iae_mean"])
        rows.append([run, *(cell for point in (first, last) for cell in (f"{point['steps']:,}", report.with_interval(point, "iae"),
                                                                            report.with_interval(point, "p_avg"))),
                     f"{best['steps']:,}", report.number(best["iae_mean"])])  # fmt: skip
    return report.markdown_table(header, rows)


def logged_runs_table(document: dict[str, Any]) -> str:
    """Per run of a learning-curves file read from its logs (``logged``, J_lambda of each evaluation): the steps it
    evaluated from and to, its lowest J_lambda (the model ``wmr train`` selects) with its steps and 95 % interval, and its
    last evaluation's J_lambda."""
    header = ["run", "evaluated: steps", "lowest J_lambda [m s]", "at steps", "last J_lambda [m s]"]
    rows = []
    for run, curve in document["logged"].items():
        points = curve["points"]
        best = min(points, key=lambda point: point["j_mean"])
        interval = report.with_interval({**best, "n": best["episodes"]}, "j")
        rows.append([f"`{run}`", f"{points[0]['steps']:,} to {points[-1]['steps']:,}", interval,
                     f"{best['steps']:,}", report.number(points[-1]["j_mean"])])  # fmt: skip
    return report.markdown_table(header, rows)


def snapshot_ensembles_table(document: dict[str, Any]) -> str:
    """Per family of runs of ``benchmarks/snapshot_ensembles.py``'s file: the mean IAE over its runs of their selected
    models, newest checkpoints, and per K the mean of K checkpoints' actions (the snapshot ensemble) and of their
    weights, the chosen K in bold, and how many runs its ensemble improves."""
    header = ["runs", "selected", "newest", *(f"K = {k}: actions / weights" for k in document["members"]), "chosen K", "runs improved"]
    rows = []
    for family, entry in document["families"].items():
        means, chosen = entry["iae_mean_of_runs"], entry["chosen"]
        pairs = [(report.number(means[f"actions-{k}"]), report.number(means[f"weights-{k}"]), k) if f"actions-{k}" in means else None
                 for k in document["members"]]  # fmt: skip
        cells = ["-" if pair is None else f"{f'**{pair[0]}**' if pair[2] == chosen else pair[0]} / {pair[1]}" for pair in pairs]
        rows.append([f"`{family}` ({entry['runs']})", report.number(means["selected"]), report.number(means["newest"]), *cells,
                     str(chosen), f"{entry['improved_runs']} of {entry['runs']}"])  # fmt: skip
    return report.markdown_table(header, rows)


def trimmed(document: dict[str, Any], episodes: int = SLICE_EPISODES) -> dict[str, Any]:
    """A benchmark document with its per-episode rows cut to the scenarios' first ``episodes`` held-out seeds."""
    settings = document["settings"]
    seeds = set(settings["seeds"][:episodes])
    rows = [row for row in document["episodes"]
            if row["condition"] in settings["scenarios"] and (row["seed"] is None or row["seed"] in seeds)]  # fmt: skip
    return {**document, "episodes": rows, "episodes_kept": f"the first {episodes} held-out episodes of each scenario (wmr_bench.published)"}


def publish(source: Path = SCRATCH, target: Path = RESULTS, names: Sequence[str] = tuple(SETS)) -> list[Path]:
    """The sets ``names`` of ``source`` into ``target`` (module docstring); returns the files written."""
    written = []
    for name in names:
        file = SETS[name]
        folder = target / name
        folder.mkdir(parents=True, exist_ok=True)
        document = json.loads((source / name / file).read_text())
        if file == "results.json":
            document = trimmed(document)
        written.append(write_text(folder / file, json.dumps(document, indent=None, separators=(",", ":"), allow_nan=False) + "\n"))
        for figure in FIGURES[name]:
            for kind in (".png", ".pdf"):
                source_file = (source / name / figure).with_suffix(kind)
                written.append(Path(shutil.copyfile(source_file, folder / source_file.name)))
    return written


SUMMARY_RANKING = ("agent", "n", "n_diverged", "iae_mean", "iae_ci_low", "iae_ci_high", "p_avg_mean", "p_avg_ci_low", "p_avg_ci_high",
                   "compute_time_us_mean", "pareto")  # fmt: skip
SUMMARY_SEED = ("training_seed", "iae_mean", "iae_ci_low", "iae_ci_high", "p_avg_mean", "p_avg_ci_low", "p_avg_ci_high", "n_diverged")


def distillation_summary(document: dict[str, Any], condition: str = "random") -> dict[str, Any]:
    """:data:`DISTILLATION` from the results file of a multi-seed ``wmr bench --model NAME=DIR,DIR,DIR`` run: its
    command, machine, versions and held-out seeds, and of ``condition`` the ranking, each learned agent's figures per
    training seed and rliable's statistics (without the performance profiles)."""
    seeds = document["settings"]["seeds"]
    return {
        "command": document["settings"]["command"],
        "created": document["created"],
        "machine": document["machine"],
        "versions": document["versions"],
        "seeds": [seeds[0], seeds[-1]],
        "ranking": [{key: entry[key] for key in SUMMARY_RANKING} for entry in document["ranking"][condition]],
        "per_seed": {agent: [{key: run[key] for key in SUMMARY_SEED} for run in runs]
                     for agent, runs in document["per_seed"][condition].items()},
        "statistics": {agent: {key: value for key, value in entry.items() if key != "performance_profile"}
                       for agent, entry in document["statistics"][condition]["agents"].items()},
    }  # fmt: skip


def classical_law(agent: str) -> bool:
    """A classical law with its paper, ideal-loop tuned or realistic tuned gains (not an MPC, not a ``-predicted`` law)."""
    from wmr_baselines import CLASSICAL
    from wmr_baselines.tuned import ENV_TAGS, SUFFIX

    laws = [law for law in CLASSICAL if law != "mpc"]
    cuts = (agent.partition(f"{tag}{SUFFIX}") for tag in ENV_TAGS.values())
    return agent in laws or any(law in laws and suffix for law, suffix, _ in cuts)


def dominates(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Ranking entry ``a`` has a mean IAE and a mean P_avg at most ``b``'s, one of them lower (:func:`wmr_bench.ranking.dominates`)."""
    return ranking.dominates((a["iae_mean"], a["p_avg_mean"]), (b["iae_mean"], b["p_avg_mean"]))


def realistic_tuned_table(documents: dict[str, dict[str, Any]], condition: str = "random") -> str:
    """The agents dominated by no agent of their run on some episode set of :data:`REALISTIC_TUNED`, and the classical
    laws one of them does not dominate: per set, mean IAE and P_avg with their BCa 95 % intervals, and the classical
    laws the agent does not dominate there ("none": it dominates every one; more than three: how many of how many)."""
    by_set = {name: {e["agent"]: e for e in document["ranking"][condition]} for name, document in documents.items()}
    cells: dict[str, list[str]] = {}
    shown: set[str] = set()
    for entries in by_set.values():
        for agent, entry in entries.items():
            laws = [name for name in entries if classical_law(name) and name != agent]
            spared = [name for name in laws if not dominates(entry, entries[name])]
            named = ", ".join(spared) if len(spared) <= 3 else f"{len(spared)} of {len(laws)}"
            cells.setdefault(agent, []).extend([report.with_interval(entry, "iae"), report.with_interval(entry, "p_avg"), named or "none"])
            if not any(dominates(other, entry) for other in entries.values()):
                shown |= {agent, *(spared if len(spared) <= 3 else [])}
    header = ["agent", *(f"{name}: {column}" for name in by_set for column in ("IAE", "P_avg", "classical laws not dominated"))]
    first = next(iter(by_set.values()))
    return report.markdown_table(header, [[agent, *cells[agent]] for agent in sorted(shown, key=lambda agent: first[agent]["iae_mean"])])


def dominators_table(documents: dict[str, dict[str, Any]], agent: str, condition: str = "random") -> str:
    """Per episode set of ``documents``: ``agent``'s mean IAE and P_avg with their BCa 95 % intervals, and the agents of
    the run that dominate it (:func:`dominates`), the classical laws (:func:`classical_law`) apart from the others."""
    rows = []
    for name, document in documents.items():
        entries = {entry["agent"]: entry for entry in document["ranking"][condition]}
        entry = entries[agent]
        above = [other for other in entries if other != agent and dominates(entries[other], entry)]
        laws = [other for other in above if classical_law(other)]
        rest = [other for other in above if not classical_law(other)]
        rows.append([name, report.with_interval(entry, "iae"), report.with_interval(entry, "p_avg"), ", ".join(laws) or "none",
                     ", ".join(rest) or "none"])  # fmt: skip
    return report.markdown_table(["episodes", "IAE [m s]", "P_avg", "classical laws dominating it", "other agents dominating it"], rows)


def real_loop_table(runs: dict[str, list[dict[str, Any]]], realistic_tuned: dict[str, dict[str, Any]], condition: str = "random") -> str:
    """Each agent of the real-loop runs (:data:`REAL_LOOP_MPC`: episode set -> its runs' documents) with its parts
    (:data:`REAL_LOOP_PARTS`; another agent, an effort weight of ``mpc-real-loop``, by its name), and per set its mean
    IAE and P_avg with their BCa 95 % intervals and the classical laws of that set's realistic-tuned run it does not
    dominate ("none": it dominates every one; more than three: how many of how many); a set's runs and its
    realistic-tuned run must hold the same env and episodes (ValueError)."""
    by_set: dict[str, dict[str, dict[str, Any]]] = {}
    for name, documents in runs.items():
        reference = realistic_tuned[name]
        for document in documents:
            for key in ("env_id",):
                if document[key] != reference[key]:
                    raise ValueError(f"real-loop set {name!r}: {key} {document[key]!r} is not the realistic-tuned run's {reference[key]!r}")
            if document["settings"]["seeds"] != reference["settings"]["seeds"]:
                raise ValueError(f"real-loop set {name!r}: its episodes are not the realistic-tuned run's")
            by_set.setdefault(name, {}).update({entry["agent"]: entry for entry in document["ranking"][condition]})
    laws = {name: {e["agent"]: e for e in realistic_tuned[name]["ranking"][condition] if classical_law(e["agent"])} for name in by_set}
    agents = list(dict.fromkeys([*(agent for agent in REAL_LOOP_PARTS if agent in by_set.get("held-out", {})),
                                 *(agent for entries in by_set.values() for agent in entries)]))  # fmt: skip
    rows = []
    for agent in agents:
        row = [agent, REAL_LOOP_PARTS.get(agent, "delay + lag model + estimator")]
        for name, entries in by_set.items():
            if agent not in entries:
                row += ["", "", ""]
                continue
            entry = entries[agent]
            spared = [law for law, other in laws[name].items() if not dominates(entry, other)]
            row += [report.with_interval(entry, "iae"), report.with_interval(entry, "p_avg"),
                    (", ".join(spared) if len(spared) <= 3 else f"{len(spared)} of {len(laws[name])}") or "none"]  # fmt: skip
        rows.append(row)
    header = ["agent", "parts", *(f"{name}: {column}" for name in by_set for column in ("IAE", "P_avg", "classical laws not dominated"))]
    return report.markdown_table(header, rows)


def representation_table(folder: Path = REPRESENTATION) -> str:
    """The runs of ``folder``'s ``.jsonl`` files (:data:`REPRESENTATION`): J_lambda at each step count evaluated, and the last
    IAE / P_avg where the run recorded them."""
    runs: dict[str, dict[int, dict]] = {}
    for path in sorted(folder.glob("*.jsonl")):
        for line in path.read_text().splitlines():
            row = json.loads(line)
            runs.setdefault(row["run"], {})[row["steps"]] = row
    columns = sorted({steps for rows in runs.values() for steps in rows})
    rows = []
    for run, by_steps in sorted(runs.items()):
        last = by_steps[max(by_steps)]
        final = "" if last["IAE"] is None else f"{report.number(last['IAE'])} / {report.number(last['P_avg'])}"
        rows.append([f"`{run}`", *(report.number(by_steps[steps]["J"]) if steps in by_steps else "" for steps in columns), final])
    return report.markdown_table(["run (SAC; its seed last)", *(f"J at {steps // 1000} k" for steps in columns), "last IAE / P_avg"], rows)


def leaderboard_tables(documents: dict[str, dict[str, Any]], condition: str = "random") -> dict[str, Callable[[], str]]:
    """The leaderboard's tables (:data:`LEADERBOARD`), none until both episode sets are committed: per set its ranking
    (with the regret columns) and, per learner of several seeds, its figures per training seed and rliable's
    statistics; per learner trained from scratch, the agents that dominate it on each set."""
    if len(documents) != len(REALISTIC_TUNED):
        return {}
    learners = [entry["agent"] for entry in documents["held-out"]["ranking"][condition] if entry["agent"].endswith(SCRATCH_SUFFIX)]
    made: dict[str, Callable[[], str]] = {}
    for name, document in documents.items():
        made[f"leaderboard_{name}_ranking"] = functools.partial(ranking_table, document, condition)
        summary = distillation_summary(document, condition)
        made[f"leaderboard_{name}_seeds"] = functools.partial(seeds_table, summary)
        made[f"leaderboard_{name}_statistics"] = functools.partial(statistics_table, summary)
    for agent in learners:
        made[f"leaderboard_dominators_{agent}"] = functools.partial(dominators_table, documents, agent, condition)
    return made


def publish_leaderboard(source: Path, target: Path = RESULTS) -> list[Path]:
    """``source/<set>/results.json`` of each set of :data:`REALISTIC_TUNED` into ``target/<LEADERBOARD>/<set>/``, trimmed."""
    written = []
    for name, file in REALISTIC_TUNED.items():
        document = trimmed(json.loads((source / name / file).read_text()))
        written.append(write_text(target / LEADERBOARD / name / file, json.dumps(document, indent=None, separators=(",", ":"),
                                                                                allow_nan=False) + "\n"))  # fmt: skip
    return written


def load_sets(root: Path = RESULTS) -> dict[str, dict[str, Any]]:
    """Each result set's document (:data:`SETS`), as committed under ``root``."""
    documents = {}
    for name, file in SETS.items():
        path = root / name / file
        documents[name] = read_results(path) if file == "results.json" else json.loads(path.read_text())
    return documents


def tables(root: Path = RESULTS, pareto: Path = PARETO, tuned_folder: Path = TUNED, front: Path = FRONT) -> dict[str, str]:
    """Table name -> Markdown table, every table the pages include, from the committed files."""
    sets = load_sets(root)
    fronts = json.loads(front.read_text())
    distillation = json.loads(DISTILLATION.read_text())
    curves = json.loads(DISTILLATION_CURVES.read_text())
    realistic_tuned = {name: read_results(root / "realistic-tuned" / name / file) for name, file in REALISTIC_TUNED.items()}
    real_loop_learned = {name: read_results(root / REAL_LOOP_LEARNED / name / file) for name, file in REALISTIC_TUNED.items()
                 if (root / REAL_LOOP_LEARNED / name / file).is_file()}  # fmt: skip
    real_loop_mpc = {name: [read_results(root / "real-loop-mpc" / run / "results.json") for run in folders]
                 for name, folders in REAL_LOOP_MPC.items()}  # fmt: skip
    leaderboard = {name: read_results(root / LEADERBOARD / name / file) for name, file in REALISTIC_TUNED.items()
                   if (root / LEADERBOARD / name / file).is_file()}  # fmt: skip
    bench, realistic, paper, mpc = sets["bench"], sets["realistic"], sets["paper"], sets["mpc"]
    made: dict[str, Callable[[], str]] = {
        "ranking_random": lambda: ranking_table(bench, "random"),
        "ranking_paper": lambda: ranking_table(bench, "paper"),
        "ranking_nominal": lambda: ranking_table(bench, "nominal"),
        "difficulty": lambda: difficulty_table(bench),
        "stressors_iae": lambda: stressor_table(bench),
        "ranking_realistic": lambda: ranking_table(realistic, "random"),
        "tuning": lambda: tuning_table(bench, tuned_folder),
        "table_i": lambda: table_i(paper),
        "claims": lambda: claims_table(paper),
        "claims_tuned": lambda: claims_tuned_table(paper),
        "pareto": lambda: pareto_table(json.loads(pareto.read_text())),
        "front": lambda: front_table(fronts),
        "bound": lambda: bound_table(fronts),
        "price": lambda: price_table(fronts),
        "regret": lambda: regret_table(bench, fronts),
        "ranking_mpc": lambda: ranking_table(mpc, "random"),
        "ranking_mpc_paper": lambda: ranking_table(mpc, "paper"),
        "regret_mpc": lambda: regret_table(mpc, fronts),
        "distillation_ranking": lambda: pareto_table({"entries": distillation["ranking"]}),
        "distillation_seeds": lambda: seeds_table(distillation),
        "distillation_statistics": lambda: statistics_table(distillation),
        "distillation_curves": lambda: curves_table(curves),
        "realistic_tuned": lambda: realistic_tuned_table(realistic_tuned),
        **({"real_loop_dominators": lambda: dominators_table(real_loop_learned, REAL_LOOP_LEARNED_AGENT),
            **{f"real_loop_{name}_{kind}": functools.partial(make, distillation_summary(document))
               for name, document in real_loop_learned.items()
               for kind, make in (("seeds", seeds_table), ("statistics", statistics_table))}}
           if len(real_loop_learned) == len(REALISTIC_TUNED) else {}),
        "real_loop_mpc": lambda: real_loop_table(real_loop_mpc, realistic_tuned),
        "off_policy_representation": representation_table,
        "tqc_probes": lambda: logged_runs_table(json.loads(TQC_PROBES.read_text())),
        "snapshot_ensembles": lambda: snapshot_ensembles_table(json.loads(SNAPSHOT_ENSEMBLES.read_text())),
        "learner_tuning": learner_tuning_table,
        **leaderboard_tables(leaderboard),
        **{f"gains_{agent}": functools.partial(gains_table, agent, tuned_folder) for agent in tuned_agents(tuned_folder)},
    }
    return {name: make() + "\n" for name, make in made.items()}


def write_tables(root: Path = RESULTS) -> list[Path]:
    out = root / "tables"
    out.mkdir(exist_ok=True)
    return [write_text(out / f"{name}.md", text) for name, text in tables(root).items()]


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m wmr_bench.published", description=__doc__.split("\n\n")[0])
    parser.add_argument("--source", type=Path, default=SCRATCH, help="the benchmark's result sets (default: results/published)")
    parser.add_argument("--tables-only", action="store_true", help="only regenerate the tables from the committed files")
    parser.add_argument("--refront", action="store_true", help="first recompute the committed sets' regret columns against the "
                        "shipped front file (after `wmr front --replace-shipped`), then the tables")
    parser.add_argument("--sets", type=lambda text: text.split(","), default=list(SETS), metavar="NAMES",
                        help=f"comma-separated result sets to publish, of {', '.join(SETS)} (default: all)")
    parser.add_argument("--distillation", type=Path, metavar="RESULTS_JSON",
                        help=f"also write {DISTILLATION.relative_to(ROOT)} from this multi-seed wmr bench run's results.json")
    parser.add_argument("--leaderboard", type=Path, metavar="SOURCE",
                        help=f"also publish the RL leaderboard's runs SOURCE/held-out and SOURCE/fresh into docs/results/{LEADERBOARD}/")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.sets) - set(SETS))
    if unknown:
        parser.error(f"--sets: unknown set(s) {', '.join(unknown)}; the sets are {', '.join(SETS)}")
    published = [] if args.tables_only or args.refront else publish(args.source, names=args.sets)
    if args.refront:
        published += refront()
    if args.leaderboard is not None:
        published += publish_leaderboard(args.leaderboard)
    if args.distillation is not None:
        summary = distillation_summary(read_results(args.distillation))
        published.append(write_text(DISTILLATION, json.dumps(summary, indent=1, allow_nan=False) + "\n"))
    written = write_tables()
    print(f"wrote {len(published)} result files and figures and {len(written)} tables under {RESULTS}")


if __name__ == "__main__":
    main()
