"""The results on the docs site cannot go stale: the committed tables are what the committed result files give, and
a rerun of a slice of the benchmark (a few agents and episodes) gives the committed per-episode rows."""

import json
import math
import statistics

import pytest

from wmr_baselines import LEARNED, PREDICTED, REAL_LOOP
from wmr_baselines.tuned import shipped_names, tuned_gains
from wmr_bench import published
from wmr_bench.bench import BenchSettings, run_bench
from wmr_bench.paper import run_paper

METRICS = ("iae_x", "iae_y", "iae", "p_avg", "wheel_effort", "chattering", "max_error", "rms_error_last_half", "steps", "diverged")
"""Every per-episode figure but compute_time_us, a machine timing."""
AGREEMENT = 1e-9
"""Relative agreement asked of a rerun: the committed files come from one machine; another CPU's round-off may differ
in the last digits (docs/reproducibility.md), never in the figures the tables print (four digits)."""
LEARNED_AGREEMENT = 1e-5
"""The same for a torch policy: its matrix products round differently with the batch's size (a slice runs fewer robots
at once than the full run), a few 1e-7 relative on an episode's metrics."""
LEARNED_MEAN_AGREEMENT = 1e-4
"""The same for a learner's means over its 500 episodes, at the tables' four digits: a closed loop near bang-bang can
fork on the last bit of another CPU's dispatch. Measured under the baseline dispatch (tests/cross_cpu.py): one held-out
episode of ppo-scratch (PPO on its tuned YAML, P_avg 1,913; seed 100014 of training seed 0) moved by 1.75 % in IAE,
its mean IAE by 2.0e-5 and its mean P_avg by 3.4e-5, while every other episode of it and of SAC, TD3, PPO on its base
YAML and TQC's ensembles agreed to 3.4e-8."""
OPTIMIZER_AGREEMENT = {"iae_x": 0.04, "iae_y": 0.04, "iae": 0.03, "p_avg": 0.03, "wheel_effort": 0.01, "chattering": 0.12,
                       "max_error": 0.01, "rms_error_last_half": 0.03, "steps": 0.0, "diverged": 0.0}
FALLBACK_SLACK = 3
"""A model-predictive agent's episode is compared by what it means, not by its bits: the round-off of another CPU can
end a solve one iteration earlier or later, and where that decides whether IPOPT's iteration cap is reached a
fallback appears or goes (seen: seed 100000 of mpc-tuned, 2 fallbacks on one CPU, 1 on another), the next periods'
commands differ and the episode's figures move. The relative tolerances per metric, and the fallback count's slack,
cover what moving the cap itself by one or two iterations does to the committed slice's episodes (measured there:
IAE and P_avg up to 2 %, chattering, which counts the jumps a fallback makes, up to 7 %;
:func:`test_the_optimizers_rule_covers_a_moved_iteration_cap` holds them to it), far below the differences between
agents the pages state (tens of percent); whether the episode ran to the end is exact."""


def committed(name: str) -> dict:
    return json.loads((published.RESULTS / name / published.SETS[name]).read_text())


def dominates(a: dict, b: dict) -> bool:
    """a's mean IAE is lower than b's at no more mean P_avg (the bar of the pages' comparisons)."""
    return a["iae_mean"] < b["iae_mean"] and a["p_avg_mean"] <= b["p_avg_mean"]


SWITCHING_AGREEMENT = 2e-3
"""The steady-state figures of the super-twisting law (STSMC) across CPUs: its switching amplifies the last bits a CPU
rounds differently, 1.8e-4 relative at most under the baseline dispatch (tests/test_portability.py) against 1e-10 for
FSMC and below for the learned agents; ten times that."""
SWITCHING_LAWS = ("stsmc",)
OPTIMIZERS = ("mpc", "mpc-oracle", *REAL_LOOP)
"""The laws that solve an optimization each period (IPOPT), whose episodes are compared by :func:`optimizer_disagreements`."""


def law_of(agent: str) -> str:
    """The law an agent runs: a shipped tuned agent's (``stsmc-tuned``: ``stsmc``), a predicted law's own law on the
    predicted observation (``mpc-predicted``: ``mpc``), else the agent's own name."""
    law = tuned_gains(agent).agent if agent in shipped_names() else agent
    return law.removesuffix("-predicted") if law in PREDICTED else law


def agree(ours: dict, theirs: dict, keys=METRICS, amplified: bool = False) -> list[str]:
    """What differs between a rerun's row ``ours`` and the committed ``theirs``, by the law it runs (:func:`law_of`):
    an optimizer's (:data:`OPTIMIZERS`) by :func:`optimizer_disagreements`, a learned agent's to
    :data:`LEARNED_AGREEMENT`, a law's to :data:`AGREEMENT`; of figures that amplify round-off (``amplified``: the
    steady-state diagnostic's spectra and windows), a switching law's to :data:`SWITCHING_AGREEMENT` and any other's to
    :data:`LEARNED_AGREEMENT`."""
    law = law_of(str(ours.get("agent")))
    if law in OPTIMIZERS:
        return optimizer_disagreements(ours, theirs, keys)
    if amplified:
        tolerance = SWITCHING_AGREEMENT if law in SWITCHING_LAWS else LEARNED_AGREEMENT
    else:
        tolerance = LEARNED_AGREEMENT if law in LEARNED else AGREEMENT
    return [f"{key}: {ours[key]!r} != committed {theirs[key]!r}" for key in keys
            if not math.isclose(float(ours[key]), float(theirs[key]), rel_tol=tolerance, abs_tol=1e-15)]  # fmt: skip


def optimizer_disagreements(ours: dict, theirs: dict, keys=METRICS) -> list[str]:
    """What differs beyond :data:`OPTIMIZER_AGREEMENT` and :data:`FALLBACK_SLACK` between two rows of an optimizer."""
    found = [f"{key}: {ours[key]!r} != committed {theirs[key]!r} (to {OPTIMIZER_AGREEMENT[key]:.0%})" for key in keys
             if not math.isclose(float(ours[key]), float(theirs[key]), rel_tol=OPTIMIZER_AGREEMENT[key], abs_tol=1e-15)]  # fmt: skip
    if "fallbacks" in ours and abs(ours["fallbacks"] - theirs["fallbacks"]) > FALLBACK_SLACK:
        found.append(f"fallbacks: {ours['fallbacks']} against committed {theirs['fallbacks']} (slack {FALLBACK_SLACK})")
    return found


def test_the_committed_tables_are_what_the_committed_result_files_give():
    tables = published.tables()
    on_disk = {path.stem: path.read_text() for path in (published.RESULTS / "tables").glob("*.md")}
    assert set(on_disk) == set(tables), "docs/results/tables/ holds other tables than wmr_bench.published writes"
    stale = [name for name, text in tables.items() if on_disk[name] != text]
    assert not stale, f"stale tables {stale}: run `python -m wmr_bench.published --tables-only` (or `make results`) and commit"
    assert all("µs/" not in text for text in tables.values())  # machine timings stay on the performance page


def test_every_figure_a_page_shows_is_published_with_its_pdf():
    for name, figures in published.FIGURES.items():
        for figure in figures:
            for kind in (".png", ".pdf"):
                assert (published.RESULTS / name / figure).with_suffix(kind).is_file(), (name, figure, kind)


@pytest.mark.regression
@pytest.mark.parametrize(("name", "settings"), [
    ("bench", {"agents": ["fsmc", "bsmc", "fbtc-tuned", "ppo"], "scenarios": ("random", "paper")}),
    ("realistic", {"agents": ["stsmc"], "scenarios": ("random",), "env_id": "WMRSlipRealistic-v0"}),
    ("mpc", {"agents": ["mpc-tuned", "mpc-oracle"], "scenarios": ("random",)}),
])  # fmt: skip
def test_a_rerun_slice_of_the_benchmark_gives_the_committed_episodes(name, settings, tmp_path):
    document = committed(name)
    episodes = 2
    rerun = run_bench(BenchSettings(**settings, episodes=episodes, difficulties=[1.0], out=tmp_path / "slice", plots=False,
                                    json_only=True, progress=False), stream=open("/dev/null", "w"))  # fmt: skip
    rows = {(r["agent"], r["condition"], r["seed"]): r for r in document["episodes"]}
    compared = 0
    for row in rerun["episodes"]:
        key = (row["agent"], row["condition"], row["seed"])
        assert key in rows, f"{key} is not among the committed episodes of docs/results/{name}"
        assert not agree(row, rows[key]), f"docs/results/{name} is stale for {key}: {agree(row, rows[key])}; run `make results`"
        compared += 1
    assert compared == len(settings["agents"]) * sum(episodes if s == "random" else 1 for s in settings["scenarios"])
    paper = {e["agent"]: e for e in document["ranking"].get("paper", [])}  # a deterministic episode is its own mean
    for row in rerun["episodes"]:
        if row["condition"] == "paper":
            assert not agree({"agent": row["agent"], "iae": row["iae"]}, {"iae": paper[row["agent"]]["iae_mean"]}, keys=("iae",))


@pytest.mark.regression
def test_a_rerun_of_the_leaderboards_learners_gives_the_committed_episodes(tmp_path):
    """The leaderboard's stored seeds (data/leaderboard/) load as data, run at the benchmark's 0.01 s though trained at
    0.02 s, and give the committed held-out rows of every training seed and each learner's whole ranking entry. All 100
    episodes run, as in the committed run: a policy's actions round differently with the number of robots it acts for
    at once (PPO's P_avg of an episode moved 4 % between 2 and 100 robots, SAC's 1e-6), not with the CPU's dispatch."""
    document = json.loads((published.RESULTS / published.LEADERBOARD / "held-out" / "results.json").read_text())
    learners = {entry["agent"] for entry in document["ranking"]["random"] if entry["agent"].endswith(published.SCRATCH_SUFFIX)}
    models = {f"{folder.name}{published.SCRATCH_SUFFIX}": str(folder) for folder in (published.ROOT / "data" / "leaderboard").iterdir()}
    assert learners == set(models)
    rerun = run_bench(BenchSettings(agents=[], models=models, scenarios=("random",), episodes=document["settings"]["episodes"],
                                    seed=document["settings"]["seeds"][0], difficulties=[1.0], out=tmp_path / "rerun", plots=False,
                                    json_only=True, progress=False), stream=open("/dev/null", "w"))  # fmt: skip
    rows = {(r["agent"], r["seed"], r["training_seed"]): r for r in document["episodes"]}
    compared = 0
    for row in rerun["episodes"]:
        key = (row["agent"], row["seed"], row["training_seed"])
        if key not in rows:  # the committed file keeps each run's first episodes
            continue
        mismatches = [f"{k}: {row[k]!r} != committed {rows[key][k]!r}" for k in METRICS
                      if not math.isclose(float(row[k]), float(rows[key][k]), rel_tol=LEARNED_AGREEMENT, abs_tol=1e-15)]  # fmt: skip
        assert not mismatches, f"docs/results/leaderboard is stale for {key}: {mismatches}"
        compared += 1
    seeds = {(r["agent"], r["training_seed"]) for r in document["episodes"] if r["agent"] in learners}
    assert compared == 3 * len(seeds) == 3 * 5 * len(learners)  # the first three episodes of each of five training seeds
    entries = {entry["agent"]: entry for entry in document["ranking"]["random"]}
    for entry in rerun["ranking"]["random"]:
        for metric in ("iae_mean", "p_avg_mean", "rms_error_last_half_mean"):
            assert math.isclose(entry[metric], entries[entry["agent"]][metric], rel_tol=LEARNED_MEAN_AGREEMENT), (entry["agent"], metric)


def test_the_optimizers_rule_covers_a_moved_iteration_cap():
    """mpc-tuned on the MPC set's slice episodes with IPOPT's iteration cap one and two below and above its own: each
    episode agrees with the cap's own run by the optimizer's rule, though the fallbacks (where the cap is reached) and
    the figures differ; a real change (lambda ten times larger) is caught."""
    from wmr_baselines import make_agent

    gains = tuned_gains("mpc-tuned").gains
    caps = {f"cap{cap}": make_agent("mpc", **gains, max_iterations=cap) for cap in (18, 19, 20, 21, 22)}
    other = {"lam10": make_agent("mpc", **{**gains, "lam": 10 * gains["lam"]})}
    settings = BenchSettings(agents={**caps, **other}, scenarios=("random",), episodes=2, difficulties=[1.0], out=None, plots=False,
                             json_only=True, progress=False, workers=2)  # fmt: skip
    rows = run_bench(settings, stream=open("/dev/null", "w"))["episodes"]
    by = {(row["agent"], row["seed"]): row for row in rows}
    seeds = sorted({row["seed"] for row in rows})
    assert make_agent("mpc-tuned").max_iterations == 20
    assert any(by[(name, seed)]["fallbacks"] != by[("cap20", seed)]["fallbacks"] for name in caps for seed in seeds)  # a cap flips
    for seed in seeds:
        for name in caps:
            assert not optimizer_disagreements(by[(name, seed)], by[("cap20", seed)]), (name, seed)
    assert all(optimizer_disagreements(by[("lam10", seed)], by[("cap20", seed)]) for seed in seeds)


@pytest.mark.regression
def test_a_rerun_of_wmr_paper_gives_the_committed_table_i(tmp_path):
    document = committed("paper")
    rerun = run_paper(tmp_path / "paper", plots=False, stream=open("/dev/null", "w"))
    for agent, row in rerun["table_i"].items():
        assert not agree(row, document["table_i"][agent]), f"docs/results/paper is stale for {agent}; run `make results`"
    assert [c["verdict"] for c in rerun["claims"]] == [c["verdict"] for c in document["claims"]]


def test_the_slice_kept_is_every_agent_s_first_episodes_of_each_scenario():
    document = committed("bench")
    seeds = document["settings"]["seeds"][: published.SLICE_EPISODES]
    kept = {(r["agent"], r["condition"], r["seed"]) for r in document["episodes"]}
    for agent in document["settings"]["agents"]:
        assert {(agent, "random", seed) for seed in seeds} <= kept and (agent, "paper", None) in kept
    assert len(kept) == len(document["episodes"]) == len(document["settings"]["agents"]) * (published.SLICE_EPISODES + 2)
    assert all(row["condition"] in document["settings"]["scenarios"] for row in document["episodes"])


def test_the_regret_table_names_the_front_points_that_dominate_an_agent():
    point = lambda lam, iae, p_avg: {"lam": lam, "iae_mean": iae, "p_avg_mean": p_avg}  # noqa: E731
    front = {"fronts": {"realistic": [point(1e-7, 0.018, 100.0), point(1e-6, 0.020, 70.0), point(1e-5, 0.030, 50.0)]}}
    entry = lambda agent, iae, p_avg, realistic: {"agent": agent, "n": 1, "iae_mean": iae, "p_avg_mean": p_avg,  # noqa: E731
                                                  "regret_oracle": None, "regret_realistic": realistic}
    results = {"ranking": {"random": [entry("a", 0.021, 140.0, 1.17), entry("b", 0.021, 66.0, 1.02), entry("c", 0.5, 10.0, None)]}}
    rows = {line.split(" | ")[0].strip("| "): line.split(" | ") for line in published.regret_table(results, front).splitlines()[2:]}
    assert rows["a"][4:] == ["no", "1e-07, 1e-06 |"]  # both points have lower IAE at less effort
    assert rows["b"][4:] == ["yes", "none |"]  # 1e-6's IAE is lower, but at more effort
    assert rows["c"][3:5] == ["", ""]  # below the front's smallest P_avg: no regret


def test_the_curves_table_gives_each_run_its_first_last_and_lowest_iae_models():
    point = lambda steps, iae, p_avg: {"n": 1, "steps": steps, "iae_mean": iae, "p_avg_mean": p_avg}  # noqa: E731
    document = {"runs": {"run-a": {"points": [point(0, 0.03, 300.0), point(1000, 0.02, 200.0), point(2000, 0.04, 100.0)]}}}
    row = published.curves_table(document).splitlines()[2]
    assert row == "| run-a | 0 | 0.03 | 300 | 2,000 | 0.04 | 100 | 1,000 | 0.02 |"


def test_the_logged_runs_table_gives_each_run_its_lowest_and_last_evaluation():
    point = lambda steps, j: {"steps": steps, "j_mean": j, "j_ci_low": j - 0.01, "j_ci_high": j + 0.01, "episodes": 20}  # noqa: E731
    document = {"logged": {"runs/a/seed_0": {"points": [point(50_000, 0.5), point(100_000, 0.04), point(150_000, 0.06)]}}}
    row = published.logged_runs_table(document).splitlines()[2]
    assert row == "| `runs/a/seed_0` | 50,000 to 150,000 | 0.04 [0.03, 0.05] | 100,000 | 0.06 |"


def test_what_the_mpc_page_says_of_the_bound_holds_in_the_committed_files():
    """docs/mpc.md, "Regret of every agent in the default run": every agent above the bound, the closest four at 2.2
    to 2.7 times its IAE, the paper's FSMC at 7.5; the bound tracks to centimetre-seconds at P_avg 13 to 20, where
    both MPCs' last points reach IAE 3.0 and 3.8."""
    bench = {entry["agent"]: entry for entry in committed("bench")["ranking"]["random"]}
    for name in [agent for agent in bench if agent in PREDICTED]:  # without a delay a -predicted law is its law, row for row
        assert bench.pop(name)["regret_bound"] == bench[name.removesuffix("-predicted")]["regret_bound"]
    closest = sorted(bench.values(), key=lambda entry: entry["regret_bound"])[:4]
    assert {entry["agent"] for entry in closest} == {"stsmc", "distilled", "fsmc-tuned", "stsmc-tuned"}
    assert all(2.2 <= entry["regret_bound"] <= 2.7 for entry in closest) and round(bench["fsmc"]["regret_bound"], 1) == 7.5
    front = json.loads(published.FRONT.read_text())["fronts"]
    assert all(0.01 <= p["iae_mean"] <= 0.05 for p in front["bound"] if 13 <= p["p_avg_mean"] <= 20)
    last = [round(max(front[name], key=lambda p: p["lam"])["iae_mean"], 1) for name in ("realistic", "oracle")]
    assert last == [3.0, 3.8]


def test_what_the_mpc_page_says_of_the_tuned_mpc_and_the_front_holds_in_the_committed_files():
    """docs/mpc.md, "Regret of every agent in the default run" and "The MPC agents beside the tuned laws": each
    sentence's comparison, on the committed data."""
    document, front = committed("mpc"), json.loads(published.FRONT.read_text())
    bench = {entry["agent"]: entry for entry in committed("bench")["ranking"]["random"]}
    for law in ("bsmc-tuned", "stsmc-tuned", "fsmc-tuned", "bsmc"):
        assert any(dominates(point, bench[law]) for point in front["fronts"]["realistic"]), law
        assert bench[law]["regret_realistic"] > 1.1, law
    for law in ("stsmc", "fsmc"):  # the thin low-effort end
        assert not any(dominates(point, bench[law]) for point in front["fronts"]["realistic"]) and bench[law]["regret_realistic"] < 1
    assert any(dominates(point, bench["stsmc"]) for point in front["fronts"]["oracle"])
    random = {entry["agent"]: entry for entry in document["ranking"]["random"]}
    tuned, default = random["mpc-tuned"], random["mpc"]
    assert dominates(tuned, random["bsmc-tuned"]) and tuned["regret_realistic"] < 1 and tuned["fallbacks"] > default["fallbacks"]
    assert dominates(default, random["stsmc-tuned"]) and default["regret_realistic"] > 1
    paper = {entry["agent"]: entry for entry in document["ranking"]["paper"]}
    assert paper["mpc-tuned"]["iae_mean"] < paper["mpc"]["iae_mean"] and paper["mpc-tuned"]["p_avg_mean"] > 3 * paper["mpc"]["p_avg_mean"]


@pytest.mark.parametrize("name", ["bench", "mpc"])
def test_every_agent_of_the_committed_runs_has_a_regret_of_at_least_one_to_the_bound(name):
    """The bound is a bound: on the 100 held-out episodes every shipped agent (paper and tuned gains, the MPCs, the
    privileged oracle, PPO, the distilled and residual agents) lies on or above its envelope, within the tolerance of
    wmr_bench.bound_front (2 %); and the committed sets' regrets are what the shipped front gives today."""
    from wmr_bench.bound_front import REGRET_TOLERANCE, bound_regret
    from wmr_bench.front import SHIPPED, read_front

    document = committed(name)
    bound = read_front(SHIPPED)["fronts"]["bound"]
    entries = document["ranking"]["random"]
    assert len(entries) >= (15 if name == "bench" else 6)
    for entry in entries:
        assert entry["regret_bound"] >= 1 - REGRET_TOLERANCE, entry["agent"]
        assert math.isclose(entry["regret_bound"], bound_regret(entry["iae_mean"], entry["p_avg_mean"], bound), rel_tol=1e-12)


def test_the_distillation_summary_keeps_a_conditions_ranking_per_seed_figures_and_statistics():
    document = committed("bench")
    summary = published.distillation_summary(document)
    assert [entry["agent"] for entry in summary["ranking"]] == [entry["agent"] for entry in document["ranking"]["random"]]
    assert set(summary["per_seed"]) == set(document["per_seed"]["random"]) and summary["seeds"] == [100000, 100099]
    assert summary["statistics"].keys() == document["statistics"]["random"]["agents"].keys()
    assert not any("performance_profile" in entry for entry in summary["statistics"].values())
    assert summary["command"] == document["settings"]["command"]


def test_what_the_distillation_page_says_holds_in_the_committed_files():
    """docs/distillation.md, "What this shows" and "Which model ships", on the committed summary, curves and default run."""
    summary, curves = json.loads(published.DISTILLATION.read_text()), json.loads(published.DISTILLATION_CURVES.read_text())
    ranking = {entry["agent"]: entry for entry in summary["ranking"]}
    distilled = ranking["distilled"]
    seeds, tuned_seeds = summary["per_seed"]["distilled"], summary["per_seed"]["fine-tuned"]
    assert [run["training_seed"] for run in seeds] == [0, 1, 2]
    for run, tuned in zip(seeds, tuned_seeds, strict=True):
        assert all(dominates(run, ranking[law]) for law in ("stsmc-tuned", "bsmc", "ppo")), run
        assert tuned["iae_mean"] > run["iae_mean"]  # fine-tuning raises IAE in every seed
    assert min(summary["ranking"], key=lambda entry: entry["iae_mean"]) is distilled and distilled["pareto"]
    improvement = summary["statistics"]["distilled"]["probability_of_improvement"]
    assert improvement["stsmc-tuned"]["value"] >= 0.5 and improvement["bsmc"]["value"] >= 0.5 and improvement["bsmc-tuned"]["value"] < 0.5
    expert = next(point for point in json.loads(published.FRONT.read_text())["fronts"]["realistic"] if point["lam"] == 3e-6)
    # it does not reach its expert: a third more IAE at about its effort
    assert expert["iae_mean"] < 0.8 * distilled["iae_mean"] and abs(expert["p_avg_mean"] / distilled["p_avg_mean"] - 1) < 0.05
    assert not dominates(distilled, ranking["fsmc-tuned"])  # nor tuned FSMC's effort
    mpc, seed_0 = {entry["agent"]: entry for entry in committed("mpc")["ranking"]["random"]}["mpc"], seeds[0]
    assert dominates(expert, seed_0) and dominates(mpc, seed_0) and not dominates(mpc, distilled) and not dominates(expert, distilled)
    for run in ("distilled-seed0", "distilled-seed1", "distilled-seed2"):  # the selection rule picks each distilled model
        assert min(curves["runs"][run]["points"], key=lambda point: point["iae_mean"])["steps"] == 0, run
    bench = {entry["agent"]: entry for entry in committed("bench")["ranking"]["random"]}
    shipped = bench["distilled"]
    classical = [name for name in bench if name not in LEARNED]
    assert not any(dominates(bench[name], shipped) for name in classical)
    assert all(dominates(shipped, bench[name]) for name in ("stsmc-tuned", "bsmc", "ppo"))


def test_what_the_tuning_page_says_of_the_realistic_tuned_gains_holds_in_the_committed_files():
    """docs/tuning.md, "Do they beat the classical laws?", on the two committed runs of docs/results/realistic-tuned/."""
    folder = published.RESULTS / "realistic-tuned"
    runs = {name: published.read_results(folder / name / file) for name, file in published.REALISTIC_TUNED.items()}
    held_out, fresh = (run["settings"]["seeds"] for run in runs.values())
    assert held_out == list(range(100000, 100100)) and fresh == list(range(200000, 200100))
    spared = {}
    for name, run in runs.items():
        entries = {entry["agent"]: entry for entry in run["ranking"]["random"]}
        laws = [agent for agent in entries if published.classical_law(agent)]
        assert len(laws) == 39 and len(entries) == 58 and {"stsmc-realistic-tuned-lam0.1", "fsmc-tuned-lam0.01", "fbtc"} <= set(laws)
        spared[name] = {agent: {law for law in laws if law != agent and not published.dominates(entries[agent], entries[law])}
                        for agent in entries}  # fmt: skip
        assert all(spared[name].values())  # no agent dominates every classical law
        assert min(entries.values(), key=lambda entry: entry["p_avg_mean"])["agent"] == "fbtc"
    assert spared["held-out"]["stsmc-predicted-realistic-tuned-lam0.005"] == {"fsmc-realistic-tuned-lam0.1", "fbtc"}
    assert spared["held-out"]["stsmc-predicted-realistic-tuned-lam0.01"] == {"stsmc-realistic-tuned", "fbtc"}
    assert spared["fresh"]["stsmc-predicted-realistic-tuned-lam0.01"] == {"fbtc"}


def test_a_classical_law_is_a_law_with_its_paper_ideal_loop_or_realistic_tuned_gains():
    laws = ("stsmc", "fsmc-sign-tuned", "bsmc-kinematic-tuned-lam0.01", "fsmc-realistic-tuned-lam0.1")
    others = ("stsmc-predicted", "stsmc-predicted-realistic-tuned", "mpc", "mpc-tuned", "ppo", "distilled", "stsmc-realistic")
    assert all(map(published.classical_law, laws)) and not any(map(published.classical_law, others))


def test_the_real_loop_table_refuses_runs_of_other_episodes():
    entry = {"agent": "mpc-real-loop", "n": 2, **{f"{m}_{k}": 1.0 for m in ("iae", "p_avg") for k in ("mean", "ci_low", "ci_high")}}
    reference = {"env_id": "WMRSlipRealistic-v0", "settings": {"seeds": [1, 2]}, "ranking": {"random": [{**entry, "agent": "stsmc"}]}}
    run = {"env_id": "WMRSlipRealistic-v0", "settings": {"seeds": [1, 2]}, "ranking": {"random": [entry]}}
    assert "| mpc-real-loop | delay + lag model + estimator | 1 [1, 1] | 1 [1, 1] | stsmc |" in published.real_loop_table(
        {"held-out": [run]}, {"held-out": reference})
    for changed in ({"env_id": "WMRSlip-v0"}, {"settings": {"seeds": [1, 3]}}):
        with pytest.raises(ValueError, match="held-out"):
            published.real_loop_table({"held-out": [{**run, **changed}]}, {"held-out": reference})


def test_what_the_mpc_page_says_of_the_real_loop_mpc_holds_in_the_committed_files():
    """docs/mpc.md, "The MPC on a real loop": the runs hold the realistic-tuned run's held-out episodes; no part and no
    effort weight dominates every classical law, paper FBTC's P_avg out of reach; and on the ideal loop's same seeds
    the clairvoyant bound's points that track as well as the best classical law all spend more than FBTC's P_avg."""
    folder = published.RESULTS / "real-loop-mpc"
    reference = published.read_results(published.RESULTS / "realistic-tuned" / "held-out" / "results.json")
    laws = {e["agent"]: e for e in reference["ranking"]["random"] if published.classical_law(e["agent"])}
    entries = {}
    for run in published.REAL_LOOP_MPC["held-out"]:
        document = published.read_results(folder / run / "results.json")
        assert document["settings"]["seeds"] == list(range(100000, 100100)) and document["env_id"] == "WMRSlipRealistic-v0"
        entries.update({entry["agent"]: entry for entry in document["ranking"]["random"]})
    assert set(published.REAL_LOOP_PARTS) == set(entries)
    iae = {agent: entry["iae_mean"] for agent, entry in entries.items()}
    assert iae["mpc-predicted"] < iae["mpc"] and iae["mpc-lag-model"] < iae["mpc"]
    for agent, entry in entries.items():
        assert not published.dominates(entry, laws["fbtc"]) and entry["p_avg_mean"] > laws["fbtc"]["p_avg_mean"], agent
    best = min(law["iae_mean"] for law in laws.values())
    bound = json.loads(published.FRONT.read_text())["fronts"]["bound"]
    assert json.loads(published.FRONT.read_text())["seeds"][0] == 100000
    tracking = [point["p_avg_mean"] for point in bound if point["iae_mean"] <= best]  # the bound's points as good as the best law
    assert tracking and min(tracking) > laws["fbtc"]["p_avg_mean"]
    latency = json.loads((folder / "latency-5.json").read_text())
    assert latency["condition"] == "random+latency=5" and latency["seeds"] == [100000, 100099] and len(latency["episodes"]) == 100
    (entry,) = latency["ranking"]
    episodes = sorted((row["iae"] for row in latency["episodes"]), reverse=True)
    assert entry["agent"] == "mpc-real-loop" and entry["iae_mean"] > 0.06 and round(entry["iae_mean"], 3) == 0.080  # the goal not met
    assert round(episodes[49] / 2 + episodes[50] / 2, 3) == 0.031 and 0.3 < sum(episodes[:3]) / sum(episodes) < 0.4
    fresh = published.read_results(folder / "fresh" / "results.json")
    fresh_reference = published.read_results(published.RESULTS / "realistic-tuned" / "fresh" / "results.json")
    assert fresh["settings"]["seeds"] == list(range(200000, 200100)) == fresh_reference["settings"]["seeds"]
    (half,) = fresh["ranking"]["random"]
    assert half["agent"] == "mpc-real-loop-share0.5" and half["iae_mean"] < min(e["iae_mean"] for e in fresh_reference["ranking"]["random"])
    held_out = [entry for agent, entry in entries.items() if agent != "mpc-real-loop-share0.5"] + reference["ranking"]["random"]
    assert published.dominates(entries["mpc-real-loop-share0.5"], entries["mpc-predicted"])
    assert entries["mpc-real-loop-share0.5"]["iae_mean"] < min(entry["iae_mean"] for entry in held_out)


@pytest.mark.parametrize("episodes", ["held-out", "fresh"])
def test_what_the_learning_page_says_of_the_leaderboard_holds_in_the_committed_files(episodes):
    """docs/learning.md, "The RL leaderboard", "What this shows", on both committed episode sets."""
    document = json.loads((published.RESULTS / published.LEADERBOARD / episodes / "results.json").read_text())
    ranking = {entry["agent"]: entry for entry in document["ranking"]["random"]}
    sac = ranking["sac-scratch"]
    assert sac["n"] == 500 and sac["n_diverged"] == 0  # five seeds of 100 episodes, none diverged
    assert all(dominates(ranking[law], sac) for law in ("stsmc-tuned", "fsmc-tuned", "stsmc"))
    assert not dominates(sac, ranking["ppo"]) and not dominates(ranking["ppo"], sac)  # the bar is not met
    # its loss is the steady state: the start's error is the laws', the last half's RMS error over ten times tuned STSMC's
    assert abs(sac["max_error_mean"] / ranking["stsmc-tuned"]["max_error_mean"] - 1) < 0.05
    assert sac["rms_error_last_half_mean"] > 10 * ranking["stsmc-tuned"]["rms_error_last_half_mean"]
    assert sac["rms_error_last_half_mean"] > 3 * ranking["ppo"]["rms_error_last_half_mean"]
    # PPO from scratch on its tuned YAML and on its base one: SAC dominates both, neither the other; the tuned one's
    # lower mean is its seed 4's, and it loses on a typical episode (IQM 18 to 24 % higher) at eight times the effort
    ppo, base = ranking["ppo-scratch"], ranking["ppo-base-scratch"]
    assert ppo["n"] == base["n"] == 500 and ppo["n_diverged"] == base["n_diverged"] == 0
    assert dominates(sac, ppo) and dominates(sac, base) and not dominates(ppo, base) and not dominates(base, ppo)
    agents = document["statistics"]["random"]["agents"]
    iqm = {learner: agents[learner]["iqm"]["value"] for learner in ("ppo-scratch", "ppo-base-scratch")}
    assert ppo["iae_mean"] < base["iae_mean"] and 1.15 < iqm["ppo-scratch"] / iqm["ppo-base-scratch"] < 1.27
    tuned_over_base = agents["ppo-scratch"]["probability_of_improvement"]["ppo-base-scratch"]
    assert 0.3 < tuned_over_base["ci_low"] <= tuned_over_base["value"] <= tuned_over_base["ci_high"] < 0.45
    assert 7.5 < ppo["p_avg_mean"] / base["p_avg_mean"] < 8.5
    per_seed = document["per_seed"]["random"]
    ppo_seeds, base_seeds = ({r["training_seed"]: r["iae_mean"] for r in per_seed[a]} for a in ("ppo-scratch", "ppo-base-scratch"))
    assert max(ppo_seeds, key=ppo_seeds.get) == max(base_seeds, key=base_seeds.get) == 4 and base_seeds[4] > 2 * ppo_seeds[4]
    improvement = agents["sac-scratch"]["probability_of_improvement"]
    assert 0.8 < improvement["ppo-scratch"]["ci_low"] <= improvement["ppo-scratch"]["value"] < 0.86
    assert 0.73 < improvement["ppo-base-scratch"]["ci_low"] <= improvement["ppo-base-scratch"]["value"] < 0.79
    td3 = ranking["td3-scratch"]  # TD3 from scratch, tuned: last, dominated by SAC, PPO on its base YAML and the shipped ppo
    assert td3["n"] == 500 and td3["n_diverged"] == 0
    assert all(dominates(ranking[a], td3) for a in ("sac-scratch", "ppo-base-scratch", "ppo")) and not dominates(ppo, td3)
    assert 0.85 < improvement["td3-scratch"]["ci_low"] <= improvement["td3-scratch"]["value"] < 0.92
    for learner, low, high in (("ppo-scratch", 0.62, 0.71), ("ppo-base-scratch", 0.69, 0.78)):
        over_td3 = agents[learner]["probability_of_improvement"]["td3-scratch"]
        assert low < over_td3["ci_low"] <= over_td3["value"] <= over_td3["ci_high"] < high, learner
    td3_seeds = sorted(r["iae_mean"] for r in document["per_seed"]["random"]["td3-scratch"])
    assert td3_seeds[0] < 1.05 * sac["iae_mean"] and td3_seeds[-1] > 5 * td3_seeds[-2]  # one seed carries the mean
    td3_iqm = document["statistics"]["random"]["agents"]["td3-scratch"]["iqm"]["value"]
    assert td3_iqm < 0.5 * td3["iae_mean"] and td3_iqm < 0.263  # below the untuned seeds' IQM (the changelog)
    tqc = ranking["tqc-scratch"]  # TQC from scratch on its tuned YAML: the best learner from scratch, dominating the other three
    assert tqc["n"] == 500 and tqc["n_diverged"] == 0
    assert all(dominates(tqc, ranking[other]) for other in ("sac-scratch", "ppo-scratch", "td3-scratch"))
    tqc_improvement = document["statistics"]["random"]["agents"]["tqc-scratch"]["probability_of_improvement"]
    assert tqc_improvement["sac-scratch"]["ci_low"] > 0.95
    scratch = [agent for agent in ranking if agent.endswith(published.SCRATCH_SUFFIX)]
    at_600k = ["sac-scratch", "ppo-scratch", "td3-scratch", "tqc-scratch"]  # the four algorithms' learners on the budget
    assert tqc["chattering_mean"] == min(ranking[a]["chattering_mean"] for a in at_600k) < ranking["fsmc-tuned"]["chattering_mean"]
    # still dominated by laws; tuned STSMC tracks with about half its IAE at a higher effort
    assert all(dominates(ranking[law], tqc) for law in ("fsmc-tuned", "stsmc")) and not dominates(ranking["stsmc-tuned"], tqc)
    assert 0.45 < ranking["stsmc-tuned"]["iae_mean"] / tqc["iae_mean"] < 0.55 and ranking["stsmc-tuned"]["p_avg_mean"] > tqc["p_avg_mean"]
    # against the shipped ppo: the same IAE (to 3 %) at a sixth of its effort or less; it dominates ppo on the fresh
    # episodes, not on the held-out ones (where ppo's mean IAE is lower by 0.2 %): the bar is not met
    assert abs(tqc["iae_mean"] / ranking["ppo"]["iae_mean"] - 1) < 0.03 and tqc["p_avg_mean"] < ranking["ppo"]["p_avg_mean"] / 6
    assert dominates(tqc, ranking["ppo"]) == (episodes == "fresh") and not dominates(ranking["ppo"], tqc)
    assert 2.2 < tqc["regret_realistic"] < 2.7
    assert tqc["rms_error_last_half_mean"] > 4 * ranking["stsmc-tuned"]["rms_error_last_half_mean"]
    seeds = sorted(r["iae_mean"] for r in document["per_seed"]["random"]["tqc-scratch"])
    assert seeds[-1] < 1.12 * seeds[0]  # the five seeds agree to 12 %
    # trained on to 1.2 M steps: the best learner from scratch, 7 to 8 % below its 600,000 steps at about their effort
    longer = ranking["tqc-1200k-scratch"]
    assert longer["n"] == 500 and longer["n_diverged"] == 0
    assert all(dominates(longer, ranking[a]) for a in at_600k) and dominates(longer, ranking["ppo"])
    assert 0.91 < longer["iae_mean"] / tqc["iae_mean"] < 0.935 and abs(longer["p_avg_mean"] / tqc["p_avg_mean"] - 1) < 0.05
    longer_improvement = document["statistics"]["random"]["agents"]["tqc-1200k-scratch"]["probability_of_improvement"]["tqc-scratch"]
    assert 0.6 < longer_improvement["ci_low"] <= longer_improvement["value"] < 0.7
    # their snapshot ensembles: 9 % below the same runs' selected models at 3 to 4 % less effort, beating them on an
    # episode with probability 0.66 to 0.75; at 600,000 steps 2 % below
    ensembles, ensembles_600k = ranking["tqc-1200k-snapshots-scratch"], ranking["tqc-snapshots-scratch"]
    assert ensembles["n"] == ensembles_600k["n"] == 500 and ensembles["n_diverged"] == ensembles_600k["n_diverged"] == 0
    assert 0.90 < ensembles["iae_mean"] / longer["iae_mean"] < 0.915 and 0.95 < ensembles["p_avg_mean"] / longer["p_avg_mean"] < 0.98
    assert 0.97 < ensembles_600k["iae_mean"] / tqc["iae_mean"] < 0.985
    statistics = document["statistics"]["random"]["agents"]
    ensemble_improvement = statistics["tqc-1200k-snapshots-scratch"]["probability_of_improvement"]
    assert 0.66 <= ensemble_improvement["tqc-1200k-scratch"]["ci_low"] <= ensemble_improvement["tqc-1200k-scratch"]["value"] < 0.75
    # trained on to 1.8 M steps: 4 % below the 1.2 M runs at no more effort (to 0.2 %); their ensembles the best learner
    # from scratch, 7 to 9 % below the same runs' selected models and 2 to 3.5 % below the 1.2 M ensembles
    longest, longest_ensembles = ranking["tqc-1800k-scratch"], ranking["tqc-1800k-snapshots-scratch"]
    assert longest["n"] == longest_ensembles["n"] == 500 and longest["n_diverged"] == longest_ensembles["n_diverged"] == 0
    assert 0.955 < longest["iae_mean"] / longer["iae_mean"] < 0.962 and longest["p_avg_mean"] < 1.002 * longer["p_avg_mean"]
    undominated = [a for a in scratch if a != "tqc-1800k-snapshots-scratch" and not dominates(longest_ensembles, ranking[a])]
    assert undominated == ([] if episodes == "held-out" else ["tqc-1200k-snapshots-scratch"])  # at 0.1 % more P_avg (fresh)
    assert longest_ensembles["p_avg_mean"] < 1.002 * ensembles["p_avg_mean"]
    assert 0.91 < longest_ensembles["iae_mean"] / longest["iae_mean"] < 0.93
    assert 0.96 < longest_ensembles["iae_mean"] / ensembles["iae_mean"] < 0.98
    longest_improvement = statistics["tqc-1800k-snapshots-scratch"]["probability_of_improvement"]
    for other, low, high in (("tqc-1200k-snapshots-scratch", 0.53, 0.6), ("tqc-1800k-scratch", 0.69, 0.78)):
        assert low < longest_improvement[other]["ci_low"] <= longest_improvement[other]["value"] < high, other
    # the shipped tqc, the 1.8 M ensemble of seed 3: dominates the shipped ppo on both sets and is dominated by tuned FSMC
    # alone; its regret to the realistic front is below 2 on both sets, below the 1.2 M ensemble of seed 2 shipped
    # before (2.16 and 1.81, the changelog)
    unshipped = ("sac-scratch", "td3-scratch", "ppo-scratch")  # no seed of theirs tracks as well as the shipped ppo
    assert all(row["iae_mean"] > ranking["ppo"]["iae_mean"] for learner in unshipped for row in per_seed[learner])
    shipped = ranking["tqc"]
    assert shipped["n"] == 100 and shipped["n_diverged"] == 0 and dominates(shipped, ranking["ppo"])
    assert [agent for agent, row in ranking.items() if dominates(row, shipped)] == ["fsmc-tuned"]
    before = 2.16 if episodes == "held-out" else 1.81
    assert 1.7 < shipped["regret_realistic"] < min(2, before)
    stsmc_tuned = ranking["stsmc-tuned"]
    assert 0.6 < stsmc_tuned["iae_mean"] / shipped["iae_mean"] < 0.7 and 1.25 < stsmc_tuned["p_avg_mean"] / shipped["p_avg_mean"] < 1.45
    seed_3 = [r for r in per_seed["tqc-1800k-snapshots-scratch"] if r["training_seed"] == 3]
    assert [shipped["iae_mean"]] == [r["iae_mean"] for r in seed_3]  # the same model on the same episodes
    assert shipped["iae_mean"] == min(r["iae_mean"] for r in per_seed["tqc-1800k-snapshots-scratch"])
    single = [r for r in per_seed["tqc-1800k-scratch"] if r["training_seed"] == 3][0]
    assert shipped["iae_mean"] < 0.915 * single["iae_mean"]  # 14 % below its seed's selected model held-out, 9 % fresh


def test_what_the_learning_page_says_of_the_tuned_tqc_curves_holds_in_their_committed_file():
    """docs/learning.md, the tuned TQC seeds' curves to 1.2 M steps: still learning at 600,000, flat after it."""
    document = json.loads((published.ROOT / "docs" / "leaderboard_curves_tqc.json").read_text())
    assert len(document["runs"]) == len(document["logged"]) == 5
    iae = {run: {p["steps"]: p["iae_mean"] for p in entry["points"]} for run, entry in document["runs"].items()}
    j = {run: {p["steps"]: p["j_mean"] for p in entry["points"]} for run, entry in document["logged"].items()}
    change = lambda curve, a, b: curve[b] / curve[a] - 1  # noqa: E731
    assert all(-0.30 < change(curve, 400_000, 600_000) < -0.11 for curve in j.values())  # J fell by 11 to 29 %
    assert all(-0.31 < change(curve, 400_000, 600_000) < -0.09 for curve in iae.values())
    assert all(-0.19 < change(curve, 600_000, 1_200_000) < 0.10 for curve in iae.values())  # -18 to +9 %
    assert all(-0.18 < change(curve, 600_000, 1_200_000) < 0.08 for curve in j.values())
    assert all(550_000 <= min(curve, key=curve.get) and 0.040 < min(curve.values()) < 0.045 for curve in j.values())
    diverged = {run: steps for run, curve in iae.items() for steps, value in curve.items() if steps > 600_000 and value > 0.1}
    assert diverged == {"runs/leaderboard/tqc-tuned-1200k/seed_1": 1_100_000}


def test_what_the_learning_page_says_of_the_tqc_curves_to_1800k_holds_in_their_committed_file():
    """docs/learning.md, the tuned TQC seeds trained on to 1.8 M steps: on the 1.2 M runs' plateau, one divergence."""
    from wmr_train.model_store import read_model

    document = json.loads((published.ROOT / "docs" / "leaderboard_curves_tqc_1800k.json").read_text())
    j = {run: {p["steps"]: p["j_mean"] for p in entry["points"]} for run, entry in document["logged"].items()}
    assert sorted(j) == [f"runs/leaderboard/tqc-tuned-1800k/seed_{seed}" for seed in range(5)]
    before = {run: min(v for k, v in curve.items() if k <= 1_200_000) for run, curve in j.items()}
    after = {run: min(v for k, v in curve.items() if k > 1_200_000) for run, curve in j.items()}
    assert all(-0.07 < after[run] / before[run] - 1 < -0.013 for run in j)  # 1.4 to 6.9 % below
    assert 0.0391 < min(after.values()) < max(after.values()) < 0.0424
    spikes = {(run, k) for run, curve in j.items() for k, v in curve.items() if k > 1_200_000 and v > 0.1}
    assert {(run[-6:], k) for run, k in spikes if j[run][k] > 1} == {("seed_0", 1_550_000)}
    for seed in range(5):  # each seed's selected model: its lowest evaluation after 1.2 M steps
        card = read_model(published.ROOT / "data" / "leaderboard" / "tqc-1800k" / f"seed_{seed}").card
        curve = j[f"runs/leaderboard/tqc-tuned-1800k/seed_{seed}"]
        assert card["model_steps"] == min(curve, key=curve.get) and 5_000 < card["wall_time_s"] < 6_000

def test_the_shipped_tqc_is_its_seeds_choice_on_the_selection_episodes_and_learned_from_scratch():
    """train/models/tqc: python -m wmr_bench.shipping's seed, the lowest mean IAE on the selection episodes (the card's
    record), byte for byte that seed's committed model; from scratch, as its card says."""
    from wmr_bench.shipping import RULE, SELECTION_SEED, from_scratch
    from wmr_train.agent import TQC_MODEL
    from wmr_train.model_store import read_model

    card = read_model(TQC_MODEL).card
    record = card["selection"]
    assert record["rule"].startswith(RULE) and record["evaluation_seeds"].startswith(f"{SELECTION_SEED}..")
    assert "--seed 1000100" in record["command"]
    scores = {int(seed): score["iae_mean"] for seed, score in record["scores"].items()}
    assert sorted(scores) == record["training_seeds"] == [0, 1, 2, 3, 4]
    assert record["selected_seed"] == min(scores, key=lambda seed: (scores[seed], seed)) == card["seed"] == 3
    assert record["siblings"] == ["data/leaderboard/tqc-1800k-snapshots"]
    families = record["families"]  # both TQC families ranked on the same episodes: the 1.8 M ensembles' seed 3 is the lowest
    assert record["agent"] == "tqc-1800k-snapshots-scratch" and sorted(families) == ["tqc-1200k-snapshots-scratch", record["agent"]]
    assert families[record["agent"]] == {"selected_seed": 3, **record["scores"]["3"]}
    assert families[record["agent"]]["iae_mean"] < families["tqc-1200k-snapshots-scratch"]["iae_mean"]
    page = (published.ROOT / "docs" / "learning.md").read_text()
    assert all(f"{entry['iae_mean']:.5f}" in page for entry in families.values())
    sibling = read_model(published.ROOT / "data" / "leaderboard" / "tqc-1800k-snapshots" / f"seed_{card['seed']}")
    assert all((sibling.directory / name).read_bytes() == (TQC_MODEL / name).read_bytes() for name in card["files"])
    assert {k: v for k, v in card.items() if k not in ("selection", "from_scratch")} == sibling.card
    assert card["from_scratch"] == from_scratch(sibling.card) and "no demonstrations" in card["from_scratch"]
    assert "16 newest checkpoints (a snapshot ensemble" in card["from_scratch"] and len(card["snapshots"]["steps"]) == 15


def trials_of(card: dict) -> dict[int, dict]:
    """A tuned learner's card's trials by number."""
    return {t["number"]: t for t in card["trials"]}


def test_what_the_learning_page_says_of_the_tuned_learners_holds_in_the_committed_cards():
    """docs/learning.md, "The studies so far": every study on the one budget, and TQC's tuned entry as the page gives it."""
    cards = {path.parent.name: json.loads(path.read_text()) for path in published.LEARNER_TUNING.glob("*/*-tuned.json")}
    assert {"tqc", "td3", "ppo", "sac"} <= set(cards)
    for algo, card in cards.items():
        assert card["algo"] == algo and (published.LEARNER_TUNING / algo / "study.journal").is_file()
        assert card["budget"]["trials_completed"] == 16 and card["budget"]["steps_per_trial"] == 200_000
        assert card["seeds"] == {**card["seeds"], "training": 0, "tuning_first": 1000, "tuning_count": 16, "sampler": 0}
        assert card["result"]["value"] == min(t["value"] for t in card["trials"]) <= card["result"]["base_value"]
    tqc = cards["tqc"]
    trials = trials_of(tqc)
    best, base = trials[tqc["result"]["best_trial"]], trials[0]
    assert best["number"] == 3 and base["value"] == tqc["result"]["base_value"]
    assert best["value"] < 0.65 * base["value"] and best["iae"] < 0.65 * base["iae"] and best["p_avg"] < base["p_avg"]
    assert best["params"]["gradient_steps"] == 7 and best["params"]["net_arch"] == "64" and best["params"]["batch_size_pow"] == 7
    assert 1.4 < best["train_s"] / base["train_s"] < 1.6 and 3 * best["train_s"] < 30 * 60
    second = sorted(tqc["trials"], key=lambda t: t["value"])[1]
    assert second["number"] == 12 and second["params"]["gradient_steps"] == 4
    td3 = cards["td3"]  # no trial learns to track in 200,000 steps; the best is 5 gradient steps on a slower target
    values = sorted(t["value"] for t in td3["trials"])
    assert td3["result"]["best_trial"] == 15 and values[0] < 0.9 < values[1] == td3["result"]["base_value"] < 1.1
    assert sum(value > 1.3 for value in values) == 13 and 9 < values[1] / base["value"] < 10  # TQC's shipped YAML: about a tenth
    assert trials_of(td3)[15]["params"]["gradient_steps"] == 5 and trials_of(td3)[15]["params"]["tau"] < 0.002
    ppo = cards["ppo"]  # no trial tracks in 200,000 steps either; two beat the base, the best at a third of its J
    values = sorted(t["value"] for t in ppo["trials"])
    assert ppo["result"]["best_trial"] == 1 and values[0] < values[1] < values[2] == ppo["result"]["base_value"] < values[3]
    assert ppo["result"]["tuning_iae"] > 4 and 0.3 < values[0] / values[2] < 0.35 and ppo["wall_time_s_this_run"] < 4 * 60
    assert trials_of(ppo)[14]["value"] == values[1] and trials_of(ppo)[1]["params"]["net_arch"] == "64-64"
    sac = cards["sac"]  # no trial beats the shipped YAML (trial 0); tuned TQC's J is about a ninth of its
    values = sorted(t["value"] for t in sac["trials"])
    assert sac["result"]["best_trial"] == 0 and values[0] == sac["result"]["base_value"] < 0.65 and 1 < values[1] < 1.1
    assert sum(value > 1.3 for value in values) == 14 and 8 < values[0] / tqc["result"]["value"] < 9.5
    assert trials_of(sac)[14]["value"] == values[1] and trials_of(sac)[14]["params"]["gradient_steps"] == 4
    # its five leaderboard seeds (tqc-scratch): the tuned YAML's hyperparameters, within the moonshot's 30 minutes a seed
    tuned_seeds = sorted((published.ROOT / "data" / "leaderboard" / "tqc").glob("seed_*/card.json"))
    assert len(tuned_seeds) == 5
    for path in tuned_seeds:
        run = json.loads(path.read_text())
        assert run["backend"] == "sbx" and run["hyperparameters"]["gradient_steps"] == 7 and run["total_steps"] == 600_000
        assert "--conf-file data/tuning/learners/tqc/tqc-tuned.yml" in run["command"] and run["wall_time_s"] < 30 * 60


def test_what_the_learning_page_says_of_the_tuned_ppo_curves_holds_in_their_committed_file():
    """docs/learning.md, PPO's seeds on the tuned YAML level off above the base YAML's: each seed's best evaluation."""
    best = {}
    for name, folder in (("leaderboard_curves_ppo.json", "ppo-tuned"), ("leaderboard_curves.json", "ppo")):
        document = json.loads((published.ROOT / "docs" / name).read_text())
        runs = {run: entry for run, entry in document["logged"].items() if run.startswith(f"runs/leaderboard/{folder}/")}
        assert sorted(runs) == [f"runs/leaderboard/{folder}/seed_{seed}" for seed in range(5)]
        best[folder] = sorted(min(p["j_mean"] for p in entry["points"]) for entry in runs.values())
    assert [round(best["ppo-tuned"][0], 3), round(best["ppo-tuned"][-1], 3)] == [0.221, 0.684]
    assert [round(best["ppo"][0], 3), round(best["ppo"][-1], 3)] == [0.125, 0.258]
    cards = [json.loads((published.ROOT / "data" / "leaderboard" / "ppo" / f"seed_{seed}" / "card.json").read_text()) for seed in range(5)]
    assert all("--conf-file data/tuning/learners/ppo/ppo-tuned.yml" in card["command"] for card in cards)
    assert [round(card["wall_time_s"]) for card in cards] == [1080, 1162, 760, 619, 626]


def test_what_the_learning_page_says_of_sbxs_crossq_speed_holds_in_its_committed_file():
    """docs/learning.md, "Off-policy algorithms": SBX's CrossQ trains faster than sb3-contrib's, the ratio the page gives."""
    speed = json.loads((published.ROOT / "docs" / "results" / "performance" / "sbx_speed_crossq.json").read_text())
    assert speed["algo"] == "crossq" and speed["command"] == "python -m benchmarks.sbx_speed --algo crossq"
    ratios = [sbx / torch for sbx, torch in zip(speed["steps_per_second"]["sbx"], speed["steps_per_second"]["torch"], strict=True)]
    assert len(ratios) == speed["rounds"] == 4 and speed["ratio_sbx_over_torch"] == round(statistics.median(ratios), 2) == 2.41
    page = " ".join((published.ROOT / "docs" / "learning.md").read_text().split())
    assert "CrossQ trains at 2.41 times sb3-contrib's env steps per second, the median of 4 interleaved chunks of 8000 steps" in page


STEADY_STATE = published.RESULTS / "steady_state.json"


@pytest.mark.regression
def test_a_rerun_of_the_steady_state_diagnostic_gives_the_committed_figures(tmp_path):
    from benchmarks import steady_state

    document = json.loads(STEADY_STATE.read_text())
    models = [option for name, directory in document["models"].items() for option in ("--model", f"{name}={directory}")]
    assert document["command"] == " ".join(["python -m benchmarks.steady_state", *models])
    steady_state.main([*models, "--out", str(tmp_path / "steady_state.json")])
    rerun = json.loads((tmp_path / "steady_state.json").read_text())
    settings = ("first_seed", "episodes", "dt", "models")
    assert {key: rerun[key] for key in settings} == {key: document[key] for key in settings}
    assert rerun["difficulties"].keys() == document["difficulties"].keys()
    for difficulty, rows in document["difficulties"].items():
        assert rerun["difficulties"][difficulty].keys() == rows.keys()
        for agent, row in rows.items():
            mismatches = agree({"agent": agent, **rerun["difficulties"][difficulty][agent]}, row, keys=tuple(row), amplified=True)
            assert not mismatches, (difficulty, agent, mismatches)


def test_what_the_learning_page_says_of_tqc_s_steady_state_holds_in_the_committed_diagnostic():
    """docs/learning.md, "Where TQC loses its IAE": the start is TQC's best, the rest its loss, without slip and wind too."""
    document = json.loads(STEADY_STATE.read_text())
    assert document["first_seed"] == 300_000 and document["episodes"] == 100
    rows = document["difficulties"]
    tqc, stsmc, fsmc = (rows["1"][name] for name in ("tqc", "stsmc-tuned", "fsmc-tuned"))
    assert tqc["iae_start"] < stsmc["iae_start"] < fsmc["iae_start"]  # the start's offset: closed best by TQC
    assert tqc["iae_rest"] > 1.9 * fsmc["iae_rest"] > 2 * stsmc["iae_rest"]
    assert 0.6 < tqc["iae_rest"] / tqc["iae"] < 0.65  # three fifths
    calm = rows["0"]
    assert calm["tqc"]["steady_error_mm"] > 0.4 * tqc["steady_error_mm"]  # two fifths of it without any slip or wind
    assert calm["fsmc-tuned"]["steady_error_mm"] < 0.05 and calm["stsmc-tuned"]["steady_error_mm"] < 0.3
    assert 0.5 < tqc["slow_share"] < 0.6 and 0.6 < calm["tqc"]["slow_share"] < 0.65  # more than half below 0.5 Hz
    single, calm_single = rows["1"]["tqc-1800k-seed-3"], calm["tqc-1800k-seed-3"]  # the shipped ensemble's seed, one model
    assert document["models"] == {"tqc-1800k-seed-3": "data/leaderboard/tqc-1800k/seed_3"}
    assert abs(single["iae_start"] / tqc["iae_start"] - 1) < 0.01 and single["iae_rest"] > 1.1 * tqc["iae_rest"]
    assert calm_single["steady_error_mm"] > 1.2 * calm["tqc"]["steady_error_mm"]
    page = (published.ROOT / "docs" / "learning.md").read_text()
    for figure in (tqc["iae_start"], stsmc["iae_start"], fsmc["iae_start"], tqc["iae_rest"], stsmc["iae_rest"], fsmc["iae_rest"],
                   single["iae_rest"]):  # fmt: skip
        assert f"{figure:.4f}" in page, figure
    for figure in (tqc["steady_error_mm"], calm["tqc"]["steady_error_mm"], calm["fsmc-tuned"]["steady_error_mm"], stsmc["steady_error_mm"],
                   single["steady_error_mm"], calm_single["steady_error_mm"]):  # fmt: skip
        assert f"{figure:.2f} mm" in page, figure
    assert f"{tqc['slow_share']:.0%} of its variance at difficulty 1, {calm['tqc']['slow_share']:.0%} at 0".replace("%", " %") in page


def test_what_the_learning_page_says_of_the_tqc_probes_holds_in_their_committed_curves():
    """docs/learning.md, "Where TQC loses its IAE": no probe moves the lowest J_lambda of its seed's tuned run by more
    than a run's own evaluations move; the log-error reward learns faster early and ends a little above."""
    document = json.loads(published.TQC_PROBES.read_text())
    curves = {run: {p["steps"]: p["j_mean"] for p in entry["points"]} for run, entry in document["logged"].items()}
    best = {run: min(curve.values()) for run, curve in curves.items()}
    probes = {"memory": ("runs/memory/tqc-memory1", "tqc-tuned"), "motion": ("runs/motion/tqc-motion", "tqc-tuned"),
              "log-error": ("runs/log-error", "tqc-tuned"), "anneal": ("runs/anneal", "tqc-tuned-1200k"),
              "entropy": ("runs/entropy", "tqc-tuned-1200k")}  # fmt: skip
    change = {(name, seed): best[f"{folder}/seed_{seed}"] / best[f"runs/leaderboard/{base}/seed_{seed}"] - 1
              for name, (folder, base) in probes.items() for seed in (0, 1)}  # fmt: skip
    assert set(best) == {f"{folder}/seed_{seed}" for folder, _ in probes.values() for seed in (0, 1)} | {
        f"runs/leaderboard/{base}/seed_{seed}" for base in ("tqc-tuned", "tqc-tuned-1200k") for seed in (0, 1)}
    assert min(change.values()) == change[("entropy", 0)] and max(change.values()) == change[("entropy", 1)]
    page = (published.ROOT / "docs" / "learning.md").read_text()
    stated = {"memory": "-3.3 and +0.7 %", "motion": "-1.6 and -2.2 %", "anneal": "-2.4 and +0.1 %", "entropy": "-3.9 and +10.4 %",
              "log-error": "+6.1 and +7.3 %"}  # fmt: skip
    for name, text in stated.items():
        assert text == f"{100 * change[(name, 0)]:+.1f} and {100 * change[(name, 1)]:+.1f} %" and text in page, name
    for seed in (0, 1):  # after 1.2 M steps from 0.6: consecutive evaluations move by a median of 3 to 6 %
        curve = curves[f"runs/leaderboard/tqc-tuned-1200k/seed_{seed}"]
        steps = [k for k in sorted(curve) if k >= 600_000]
        moves = sorted(abs(curve[b] / curve[a] - 1) for a, b in zip(steps[:-1], steps[1:], strict=True) if max(curve[a], curve[b]) < 0.1)
        assert 0.025 < moves[len(moves) // 2] < 0.06
        logged, tuned = curves[f"runs/log-error/seed_{seed}"], curves[f"runs/leaderboard/tqc-tuned/seed_{seed}"]
        early = [logged[k] / tuned[k] - 1 for k in range(100_000, 350_001, 50_000)]
        assert -0.39 < min(early) and max(early) < -0.06 and logged[600_000] > tuned[600_000]


def test_what_the_learning_page_says_of_the_snapshot_ensembles_holds_in_their_committed_file():
    """docs/learning.md, "Snapshot ensembles": K chosen per family on the selection episodes, every 1.2 M run improved,
    the weights' mean worse; the leaderboard's ensembles are those of the chosen K, each of its run's newest checkpoints."""
    from wmr_bench.shipping import SELECTION_SEED
    from wmr_train.model_store import read_model

    document = json.loads(published.SNAPSHOT_ENSEMBLES.read_text())
    assert document["first_seed"] == SELECTION_SEED and document["episodes"] == 100 and document["members"] == [4, 6, 10, 16]
    families = document["families"]
    assert {family: entry["chosen"] for family, entry in families.items()} == {"tqc-tuned": 4, "tqc-tuned-1200k": 16,
                                                                               "tqc-tuned-1800k": 16, "td3-tuned": 4}  # fmt: skip
    for entry in families.values():  # the chosen K: the lowest five-run mean of the actions' among those every run has
        actions = {int(name.split("-")[1]): value for name, value in entry["iae_mean_of_runs"].items() if name.startswith("actions-")}
        assert entry["chosen"] == min(actions, key=lambda k: (actions[k], k)) and entry["runs"] == 5
    longer, budget, longest = families["tqc-tuned-1200k"], families["tqc-tuned"], families["tqc-tuned-1800k"]
    assert longer["improved_runs"] == longest["improved_runs"] == 5 and budget["improved_runs"] == 4
    for name in ("actions-16", "selected"):  # 1.8 M against 1.2 M: 2 % below, the ensembles and the selected models alike
        assert 0.97 < longest["iae_mean_of_runs"][name] / longer["iae_mean_of_runs"][name] < 0.985, name
    assert budget["iae_mean_of_runs"]["actions-10"] > budget["iae_mean_of_runs"]["selected"]
    td3 = families["td3-tuned"]  # still learning: one run (seed 3) carries the chosen K's mean, the only run it improves
    assert td3["improved_runs"] == 1 and td3["iae_mean_of_runs"]["actions-4"] < td3["iae_mean_of_runs"]["selected"]
    seed_3 = document["runs"]["runs/leaderboard/td3-tuned/seed_3"]["agents"]
    assert seed_3["actions-4"]["iae_mean"] < seed_3["selected"]["iae_mean"]
    def weights_over_actions(families: tuple[str, ...]) -> list[float]:
        runs = [entry["agents"] for entry in document["runs"].values() if entry["family"] in families]
        return [agents[f"weights-{k}"]["iae_mean"] / agents[f"actions-{k}"]["iae_mean"] for agents in runs for k in document["members"]
                if f"actions-{k}" in agents]  # fmt: skip

    pairs = weights_over_actions(("tqc-tuned", "tqc-tuned-1200k"))
    assert len(pairs) == 35 and sum(ratio < 1 for ratio in pairs) == 6 and min(pairs) > 0.99 and 8.5 < max(pairs) < 9
    late = weights_over_actions(("tqc-tuned-1800k",))  # checkpoints from 1.05 M steps on: nearly one basin
    assert len(late) == 20 and sum(ratio < 1 for ratio in late) == 10 and 0.966 < min(late) < 0.97 and max(late) < 3
    assert all(means[f"weights-{k}"] > means[f"actions-{k}"] for means in (entry["iae_mean_of_runs"] for entry in (longer, budget, longest))
               for k in document["members"] if f"actions-{k}" in means)  # fmt: skip
    assert 2.6 < longer["iae_mean_of_runs"]["weights-16"] / longer["iae_mean_of_runs"]["selected"] < 2.7
    assert 1.25 < longest["iae_mean_of_runs"]["weights-16"] / longest["iae_mean_of_runs"]["selected"] < 1.27
    page = (published.ROOT / "docs" / "learning.md").read_text()
    means, budget_means, longest_means = longer["iae_mean_of_runs"], budget["iae_mean_of_runs"], longest["iae_mean_of_runs"]
    for figure in (means["actions-16"], means["selected"], budget_means["actions-4"], budget_means["selected"], means["weights-16"],
                   td3["iae_mean_of_runs"]["actions-4"], longest_means["actions-16"], longest_means["selected"],
                   longest_means["weights-16"]):  # fmt: skip
        assert f"{figure:.5f}" in page, figure
    for family in ("tqc-tuned", "tqc-tuned-1200k", "tqc-tuned-1800k"):
        folder = family.replace("-tuned", "") + "-snapshots"  # tqc-snapshots, tqc-1200k-snapshots, tqc-1800k-snapshots
        for seed in range(5):
            run = f"runs/leaderboard/{family}/seed_{seed}"
            card = read_model(published.ROOT / "data" / "leaderboard" / folder / f"seed_{seed}").card
            steps = document["runs"][run]["checkpoints"][-families[family]["chosen"]:]
            assert card["snapshots"]["run"] == run and card["snapshots"]["steps"] == steps[:-1]
            assert card["snapshots"]["newest_steps"] == card["model_steps"] == steps[-1] and card["seed"] == seed


def test_what_the_learning_page_says_of_the_tuned_td3_curves_holds_in_their_committed_file():
    """docs/learning.md, the tuned TD3 seeds' curves: still learning at 600,000 steps, each seed's best evaluation its last."""
    document = json.loads((published.ROOT / "docs" / "leaderboard_curves_td3.json").read_text())
    j = {run: {p["steps"]: p["j_mean"] for p in entry["points"]} for run, entry in document["logged"].items()}
    assert sorted(j) == [f"runs/leaderboard/td3-tuned/seed_{seed}" for seed in range(5)]
    assert all(min(curve, key=curve.get) == max(curve) == 600_000 for curve in j.values())
    assert min(curve[600_000] for curve in j.values()) == pytest.approx(0.122, abs=5e-4)
    assert max(curve[600_000] for curve in j.values()) == pytest.approx(1.55, abs=5e-3)
    assert all(-0.695 < curve[600_000] / curve[400_000] - 1 < -0.395 for curve in j.values())  # 40 to 69 % below


def test_only_an_optimizer_is_compared_by_the_optimizers_tolerances():
    row = {"iae": 0.03, "p_avg": 50.0}
    moved = {"iae": 0.03 * 1.01, "p_avg": 50.0}  # 1 %: within an optimizer's tolerance, far beyond a law's round-off
    for agent in ("mpc-tuned", "mpc-predicted", "mpc-real-loop"):
        assert not agree({"agent": agent, **moved}, row, keys=("iae", "p_avg")), agent
    for agent in ("stsmc-predicted", "fsmc-tuned", "tqc"):
        assert agree({"agent": agent, **moved}, row, keys=("iae", "p_avg")) == [f"iae: {moved['iae']!r} != committed 0.03"], agent
