"""The `wmr` command: a tiny bench run end to end, its files, atomic writes, and bad input."""

from __future__ import annotations

import csv
import json
import math
import os
import random
import re
import signal
import subprocess
import sys
import textwrap
import time
import types
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from processes import running_with
from scipy import stats

import wmr_baselines
from wmr_bench import bench, choices
from wmr_bench.bench import SCHEMA
from wmr_bench.episodes import Condition, per_agent, run_condition
from wmr_bench.ranking import SOLVER_FIELDS, pareto_front, rank
from wmr_bench.results import read_results
from wmr_cli.wmr import main
from wmr_files.atomic import atomic_write, write_text
from wmr_files.output_manifest import OutputFolderError
from wmr_gym import REALISTIC_STRESSORS, WMRConfig
from wmr_gym.metrics import METRICS, EpisodeTrace, episode_metrics, mean_ci, mean_metrics
from wmr_gym.observation import Obs


class StandIn:
    """A Kanayama-like tracking law from the observation (tests only; no baselines code)."""

    name = "standin"

    def __init__(self, dt: float = 0.01) -> None:
        self.dt = dt

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        o = np.asarray(observation, dtype=np.float64)
        vx, vy, ax, ay = (o[:, i] for i in (Obs.REF_VELOCITY_X, Obs.REF_VELOCITY_Y, Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y))
        v_r = np.hypot(vx, vy)
        omega_r = (vx * ay - vy * ax) / np.maximum(v_r, 1e-9) ** 2
        sin_e, cos_e = o[:, Obs.SIN_HEADING_ERROR], o[:, Obs.COS_HEADING_ERROR]
        v = v_r * cos_e + 10.0 * o[:, Obs.ROBOT_ERROR_X]
        omega = omega_r + v_r * (64.0 * o[:, Obs.ROBOT_ERROR_Y] + 16.0 * sin_e)
        return np.stack((v, omega), axis=1).astype(np.float32), state


class Runaway(StandIn):
    """Drives away from the reference at full speed, steering along e = p - p_r: diverges (|e| above
    the termination bound) well before the horizon, whatever the angular slip."""

    name = "runaway"

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.atleast_2d(observation)
        c, s = obs[:, Obs.COS_HEADING], obs[:, Obs.SIN_HEADING]
        e_x, e_y = obs[:, Obs.ERROR_X], obs[:, Obs.ERROR_Y]
        away = np.arctan2(c * e_y - s * e_x, c * e_x + s * e_y)  # from the heading to e's direction
        return np.stack((np.full(len(obs), 6.0), 20.0 * away), axis=1).astype(np.float32), state


@pytest.fixture
def stand_ins(monkeypatch):
    monkeypatch.setitem(wmr_baselines.AGENTS, "standin", StandIn)
    monkeypatch.setitem(wmr_baselines.AGENTS, "runaway", Runaway)


def tiny_bench(out: Path) -> dict:
    argv = ["bench", "--agents", "standin,runaway", "--scenarios", "random", "--episodes", "2", "--difficulties", "1",
            "--no-plots", "--no-progress", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    return json.loads((out / "results.json").read_text())


def test_tiny_bench_writes_results_matching_the_schema(stand_ins, tmp_path, capsys):
    results = tiny_bench(tmp_path)
    assert results["schema"] == SCHEMA and results["env_id"] == "WMRSlip-v0"
    assert results["protocol"]["seeds"] == [100_000, 100_001] and results["protocol"]["conditions"] == ["random"]
    assert all(row["training_seed"] is None for row in results["episodes"]) and results["per_seed"] == {}
    assert set(results["statistics"]["random"]["agents"]) == {"standin", "runaway"}  # IQM and profiles of every agent
    assert read_results(tmp_path / "results.json") == results
    assert isinstance(results["created"], str) and isinstance(results["versions"], dict)
    episodes = results["episodes"]
    assert len(episodes) == 4
    types = {"agent": str, "scenario": str, "iae_x": float, "iae_y": float, "iae": float, "p_avg": float,
             "wheel_effort": float, "chattering": float, "max_error": float, "diverged": bool}  # fmt: skip
    for row in episodes:
        for key, kind in types.items():
            assert isinstance(row[key], kind), key
        assert isinstance(row["seed"], int)
        assert row["iae"] == pytest.approx(row["iae_x"] + row["iae_y"])
    seeds = {agent: [row["seed"] for row in episodes if row["agent"] == agent] for agent in ("standin", "runaway")}
    assert seeds["standin"] == seeds["runaway"] == [100_000, 100_001]  # the same held-out episodes for every agent
    assert not any((tmp_path / name).exists() for name in ("xy_paths_random.png", "iae_per_agent.png", "iae_per_agent.pdf"))
    with open(tmp_path / "results.csv", newline="") as file:
        assert len(list(csv.DictReader(file))) == 4
    assert "## random" in (tmp_path / "report.md").read_text()
    printed = capsys.readouterr().out
    assert "standin" in printed and "Pareto" in printed


def test_the_ranking_follows_from_the_episode_rows(stand_ins, tmp_path):
    results = tiny_bench(tmp_path)
    entries = results["ranking"]["random"]
    for entry in entries:
        rows = [row for row in results["episodes"] if row["agent"] == entry["agent"]]
        for metric in METRICS:
            assert entry[f"{metric}_mean"] == pytest.approx(np.mean([row[metric] for row in rows]))
            assert entry[f"{metric}_ci_low"] <= entry[f"{metric}_mean"] <= entry[f"{metric}_ci_high"]
        assert entry["n_diverged"] == sum(row["diverged"] for row in rows)
    means = [entry["iae_mean"] for entry in entries]
    assert means == sorted(means) and [entry["rank"] for entry in entries] == [1, 2]
    assert [entry["agent"] for entry in entries] == ["standin", "runaway"]


def test_a_diverged_episode_is_flagged_and_holds_its_error_to_the_horizon(stand_ins, tmp_path):
    bound = WMRConfig().max_position_error
    rows = [row for row in tiny_bench(tmp_path)["episodes"] if row["agent"] == "runaway"]
    for row in rows:
        assert row["diverged"] and row["steps"] < 1000
        assert bound < row["max_error"] < bound + 0.2  # ends the period it crossed the bound (at most ~0.1 m travel per period)
        # at least the held error at the bound over the rest of the 10 s horizon
        assert row["iae"] >= bound * (1000 - row["steps"]) * 0.01
    tracked = [row for row in tiny_bench(tmp_path)["episodes"] if row["agent"] == "standin"]
    assert not any(row["diverged"] for row in tracked) and all(row["steps"] == 1000 for row in tracked)


def test_pareto_front_and_ranking_on_hand_made_rows():
    assert pareto_front([(1.0, 5.0), (2.0, 1.0), (3.0, 3.0), (1.0, 5.0)]) == [True, True, False, True]
    rows = [{"agent": agent, "condition": "c", "diverged": False, "compute_time_us": 1.0,
             **{metric: value for metric in METRICS}, "p_avg": effort}
            for agent, value, effort in (("a", 3.0, 1.0), ("b", 1.0, 9.0), ("c", 2.0, 10.0), ("b", 2.0, 9.0))]  # fmt: skip
    entries = rank(rows)["c"]
    assert [(e["agent"], e["iae_mean"], e["n"], e["pareto"]) for e in entries] == [
        ("b", 1.5, 2, True), ("c", 2.0, 1, False), ("a", 3.0, 1, True)]  # fmt: skip


def test_an_episode_row_holds_its_identity_condition_metrics_and_compute_time():
    from wmr_bench.episodes import Episode
    from wmr_bench.ranking import episode_row

    condition = Condition("random", difficulty=0.5, stressor="latency", level=2.0)
    metrics = {metric: float(k) for k, metric in enumerate(METRICS)} | {"diverged": False, "steps": 1000}
    row = episode_row(Episode("fsmc", condition, 100003, metrics, 7.5, None))
    assert row == {"agent": "fsmc", "condition": "random@d=0.5+latency=2", "scenario": "random", "difficulty": 0.5,
                   "stressor": "latency", "stressor_level": 2.0, "seed": 100003, **metrics, "compute_time_us": 7.5,
                   **dict.fromkeys(SOLVER_FIELDS), "privileged": False}  # fmt: skip
    solver = {"fallbacks": 3, "solve_time_median_us": 900.0, "solve_time_p99_us": 4000.0}
    row = episode_row(Episode("mpc-oracle", condition, 100003, metrics, 7.5, None, solver, privileged=True))
    assert {key: row[key] for key in (*SOLVER_FIELDS, "privileged")} == {**solver, "privileged": True}


def test_a_privileged_agent_is_never_ranked_nor_on_the_pareto_front():
    rows = [{"agent": agent, "condition": "c", "diverged": False, "compute_time_us": 1.0, "privileged": agent == "oracle",
             **{metric: value for metric in METRICS}, "p_avg": 1.0} for agent, value in (("a", 3.0), ("oracle", 0.5), ("b", 2.0))]
    entries = rank(rows)["c"]
    assert [(e["agent"], e["rank"], e["pareto"]) for e in entries] == [("b", 1, True), ("a", 2, False), ("oracle", None, False)]


def test_per_seed_entries_come_in_seed_order_untagged_last_at_the_confidence_asked():
    from wmr_bench.ranking import rank_per_seed

    rows = [{"agent": agent, "condition": "k", "diverged": False, "compute_time_us": 1.0, "training_seed": seed,
             **{metric: value for metric in METRICS}}
            for agent, seed, value in (("ppo", 2, 1.0), ("ppo", None, 2.0), ("ppo", 0, 3.0), ("ppo", 0, 5.0), ("fsmc", None, 9.0))]
    entries = rank_per_seed(rows, ["ppo"], confidence=0.5)["k"]["ppo"]  # fmt: skip
    assert [(e["training_seed"], e["iae_mean"], e["n"]) for e in entries] == [(0, 4.0, 2), (2, 1.0, 1), (None, 2.0, 1)]
    assert (entries[0]["iae_ci_low"], entries[0]["iae_ci_high"]) == pytest.approx(mean_ci([3.0, 5.0], 0.5)[1:])
    assert mean_ci([3.0, 5.0], 0.5)[1:] != mean_ci([3.0, 5.0])[1:]


def test_a_tie_on_one_axis_is_decided_by_the_other():
    """p is dominated by q when q is no worse on both axes and better on one: a tie on one axis leaves the
    other to decide, on either axis; equal points dominate neither each other nor anything else."""
    assert pareto_front([(1.0, 5.0), (1.0, 3.0)]) == [False, True]  # same IAE, less effort wins
    assert pareto_front([(4.0, 2.0), (1.0, 2.0)]) == [False, True]  # same effort, less IAE wins
    assert pareto_front([(1.0, 3.0), (1.0, 3.0), (0.5, 4.0)]) == [True, True, True]
    assert pareto_front([(2.0, 2.0), (2.0, 2.0), (1.0, 2.0)]) == [False, False, True]
    assert pareto_front([(3.0, 1.0)]) == [True]


def test_ranking_entries_sort_by_mean_iae_then_name_with_each_metrics_mean_and_interval():
    values = {"b": [2.0, 4.0, 6.0], "a": [4.0, 4.0, 4.0], "c": [1.0, 1.0, 1.5]}
    rows = [{"agent": agent, "condition": "k", "diverged": k == 0 and agent == "b", "compute_time_us": 2.0 + k,
             **{metric: value for metric in METRICS}, "p_avg": 10.0 - value + (agent == "b")}
            for agent, series in values.items() for k, value in enumerate(series)]  # fmt: skip
    entries = rank(rows + [{**rows[0], "condition": "other"}])["k"]
    assert [(e["agent"], e["rank"]) for e in entries] == [("c", 1), ("a", 2), ("b", 3)]  # a and b tie at IAE 4: by name
    b = entries[2]
    assert (b["n"], b["n_diverged"]) == (3, 1)
    for metric in (*METRICS, "compute_time_us"):
        mean, low, high = mean_ci([row[metric] for row in rows if row["agent"] == "b"])
        assert (b[f"{metric}_mean"], b[f"{metric}_ci_low"], b[f"{metric}_ci_high"]) == pytest.approx((mean, low, high)), metric
    assert b["compute_time_us_mean"] == pytest.approx(3.0) and b["p_avg_mean"] == pytest.approx(7.0)
    assert [e["pareto"] for e in entries] == [True, True, False]  # b ties a on IAE and spends more: dominated
    from wmr_bench.ranking import summarise

    assert summarise(rows[:3]) == summarise(rows[:3], 0.95)  # 95 % intervals by default
    narrow = rank(rows, confidence=0.5)["k"][2]
    assert (narrow["iae_ci_low"], narrow["iae_ci_high"]) == pytest.approx(mean_ci([2.0, 4.0, 6.0], 0.5)[1:])
    assert narrow["iae_ci_high"] - narrow["iae_ci_low"] < b["iae_ci_high"] - b["iae_ci_low"]


def test_an_interrupted_write_leaves_the_previous_file_intact(tmp_path):
    target = write_text(tmp_path / "results.json", '{"schema": 1}\n')

    def half_then_interrupted(file):
        file.write('{"schema": 1, "episodes": [')
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, half_then_interrupted)
    assert target.read_text() == '{"schema": 1}\n'
    assert [path.name for path in tmp_path.iterdir()] == ["results.json"]  # no temporary file left behind


def test_an_interrupted_bench_keeps_the_previous_results(stand_ins, tmp_path, monkeypatch, capsys):
    out = tmp_path / "results"
    before = tiny_bench(out)

    def crash(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("wmr_bench.bench.json.dumps", crash)  # while the new set is being written
    argv = ["bench", "--agents", "standin", "--scenarios", "random", "--episodes", "3", "--difficulties", "1", "--no-plots",
            "--no-progress", "--out", str(out)]  # fmt: skip
    assert main(argv) == 130
    assert capsys.readouterr().err.strip().splitlines() == [f"wmr bench: interrupted; {out} left as it was"]
    assert json.loads((out / "results.json").read_text()) == before
    assert sorted(path.name for path in tmp_path.iterdir()) == ["results"]  # no temporary left beside it


def test_a_new_set_replaces_the_old_one_whole(stand_ins, tmp_path):
    """A --json-only run after a full one leaves no old CSV or report beside its new JSON."""
    out = tmp_path / "results"
    tiny_bench(out)
    assert {"results.csv", "report.md"} <= {path.name for path in out.iterdir()}
    argv = ["bench", "--agents", "standin", "--scenarios", "paper", "--json-only", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    assert sorted(path.name for path in out.iterdir()) == [".wmr-manifest.json", "results.json"]
    assert [path.name for path in tmp_path.iterdir()] == ["results"]


BENCH = [sys.executable, "-c", "import sys; from wmr_cli.wmr import main; sys.exit(main())", "bench", "--agents", "fbtc",
         "--scenarios", "paper,random", "--episodes", "2", "--difficulties", "1", "--no-progress"]  # fmt: skip


def whole_set_seed(out: Path) -> int:
    """The first held-out seed of the result set in ``out``, after checking that every file of the
    set is there, nothing else is, and all of them come from the same run."""
    results = json.loads((out / "results.json").read_text())
    seed = results["settings"]["seeds"][0]
    names = sorted(path.name for path in out.iterdir())
    if "--json-only" in results["settings"]["command"]:
        assert names == [".wmr-manifest.json", "results.json"], names
        return seed
    assert names == [".wmr-manifest.json", "report.md", "results.csv", "results.json"], names
    with open(out / "results.csv", newline="") as file:
        assert sorted({row["seed"] for row in csv.DictReader(file)} - {""}) == [str(seed), str(seed + 1)]
    assert f"random scenario: {seed} to {seed + 1}" in (out / "report.md").read_text()
    return seed


def test_kills_at_random_moments_leave_the_previous_set_or_the_new_one_whole(tmp_path):
    """20 SIGKILLs of a tiny `wmr bench` at random moments (half of them late, around the write):
    each leaves the output folder with the last complete set or the killed run's, whole; the next
    run removes what the killed ones left beside it."""
    out = tmp_path / "results"
    started = time.perf_counter()
    subprocess.run([*BENCH, "--no-plots", "--seed", "0", "--out", str(out)], check=True, capture_output=True)
    duration = time.perf_counter() - started
    in_place, draw = 0, random.Random(20261215)
    for attempt in range(1, 21):
        mode = "--json-only" if attempt % 2 else "--no-plots"  # the sets differ in their files, so a mix would show
        process = subprocess.Popen([*BENCH, mode, "--seed", str(10 * attempt), "--out", str(out)], stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)  # fmt: skip
        time.sleep(duration * (draw.uniform(0.1, 1.1) if attempt % 4 < 2 else draw.uniform(0.85, 1.05)))
        process.send_signal(signal.SIGKILL)
        process.wait()
        seed = whole_set_seed(out)
        assert seed in (in_place, 10 * attempt), (attempt, seed)
        in_place = seed
    subprocess.run([*BENCH, "--no-plots", "--seed", "500", "--out", str(out)], check=True, capture_output=True)
    assert whole_set_seed(out) == 500
    assert [path.name for path in tmp_path.iterdir()] == ["results"]  # the killed runs' temporaries are gone


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["bench", "--agents", "fbtc,nosuch"], ["'nosuch'", "fbtc", "fsmc"]),
        (["bench", "--scenarios", "moon"], ["'moon'", "paper", "nominal", "random"]),
        (["bench", "--episodes", "0"], ["--episodes"]),
        (["bench", "--difficulties", "-1"], ["--difficulties"]),
        (["bench", "--difficulties", "inf"], ["--difficulties", "finite"]),
        (["bench", "--difficulties", "11"], ["--difficulties", "[0, 10]"]),
        (["bench", "--difficulties", "nan"], ["--difficulties"]),
        (["bench", "--difficulties", "0,1e40"], ["--difficulties"]),
        (["bench", "--episodes", "10001"], ["--episodes", "10000"]),
        (["bench", "--seed", "-5"], ["--seed"]),
        (["bench", "--stressors", "latency,nosuch"], ["'nosuch'", "all", "latency", "model_mismatch"]),
        (["bench", "--stressors", "latency", "--scenarios", "paper"], ["--stressors", "random"]),
        (["bench", "--env", "CartPole-v1"], ["'CartPole-v1'", "WMRSlip-v0", "WMRSlipRealistic-v0"]),
        (["bench", "--env", "WMRSlipRealistic-v0", "--stressors", "latency"], ["--stressors", "--env"]),
    ],
)
def test_bad_input_exits_2_with_one_line_naming_the_valid_choices(argv, words, tmp_path, capsys):
    status = _status(lambda: main([*argv, "--out", str(tmp_path), "--no-progress"]))
    assert status == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1
    for word in words:
        assert word in error
    assert not (tmp_path / "results.json").exists()


@pytest.mark.parametrize("where", ["file", "under_file", "foreign", "unwritable", "current", "too_long"])
def test_output_folder_problems_exit_2_before_any_episode(where, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("wmr_bench.bench.run_episodes", lambda *args: pytest.fail("an episode ran"))
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    out = {"file": tmp_path / "a_file", "under_file": tmp_path / "a_file" / "results", "foreign": tmp_path / "mine",
           "unwritable": unwritable_folder(tmp_path) / "results", "current": Path("."),
           "too_long": tmp_path / ("r" * 300)}[where]  # fmt: skip
    (tmp_path / "empty").mkdir()
    monkeypatch.chdir(tmp_path / "empty")
    assert _status(lambda: main(["bench", "--agents", "fbtc", "--no-progress", "--out", str(out)])) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and "--out" in error and str(out) in error, error
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"
    if where not in ("foreign", "current"):  # paper writes its files into a folder, not a set
        assert _status(lambda: main(["paper", "--out", str(out)])) == 2


def unwritable_folder(tmp_path: Path) -> Path:
    """A folder no run can create anything in: read-only for a user, /sys (read-only) for root."""
    if os.geteuid() != 0:
        folder = tmp_path / "read_only"
        folder.mkdir(mode=0o555)
        return folder
    if not Path("/sys").is_dir() or os.access("/sys", os.W_OK) and _creatable(Path("/sys")):
        pytest.skip("no read-only folder to test with as root")
    return Path("/sys")


def _creatable(folder: Path) -> bool:
    try:
        (folder / ".wmr_probe").mkdir()
    except OSError:
        return False
    (folder / ".wmr_probe").rmdir()
    return True


SLOW_BENCH = """
import sys, time
import wmr_baselines
from scipy import stats
from wmr_baselines.fbtc import FBTC

class Slow(FBTC):  # 10 ms a period: a paper episode takes 10 s
    def predict(self, *args, **kwargs):
        time.sleep(0.01)
        return super().predict(*args, **kwargs)

wmr_baselines.AGENTS["slow"] = Slow
from wmr_cli.wmr import main
sys.exit(main())
"""


def test_sigint_ends_with_one_line_and_leaves_the_output_alone(tmp_path):
    out = tmp_path / "results"
    command = [sys.executable, "-c", SLOW_BENCH, "bench", "--agents", "slow", "--scenarios", "paper", "--out", str(out)]
    # a shell's background job inherits SIGINT ignored, and Python then keeps it so: restore the default
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # fmt: skip
    seen, deadline = b"", time.monotonic() + 120
    while b"wmr bench" not in seen and process.poll() is None and time.monotonic() < deadline:  # the bar: episodes run
        seen += os.read(process.stderr.fileno(), 4096)
    time.sleep(0.5)
    process.send_signal(signal.SIGINT)
    rest = process.communicate(timeout=60)[1]
    printed = (seen + rest).decode()
    assert process.returncode == 130, printed
    lines = [line for line in re.split(r"[\r\n]+", printed) if line.strip() and "%|" not in line]
    assert lines == [f"wmr bench: interrupted; {out} left as it was"]
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_ppo_without_a_model_exits_2_and_is_skipped_by_default(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("wmr_train.agent.SHIPPED_MODEL", tmp_path / "missing" / "ppo")
    assert _status(lambda: main(["bench", "--agents", "ppo", "--out", str(tmp_path), "--no-progress"])) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and "ppo" in error and "fbtc" in error
    agents, skipped = choices.build_agents(None, dt=0.01)
    assert "ppo" not in agents and "fbtc" in agents and any("ppo" in note for note in skipped)


def _status(call) -> int:
    """The exit status of a `wmr` call, whether returned or raised by argparse."""
    try:
        return call()
    except SystemExit as exit_:
        return exit_.code if isinstance(exit_.code, int) else 1


def test_deterministic_scenarios_run_one_episode_with_a_null_seed(stand_ins, tmp_path):
    argv = ["bench", "--agents", "standin", "--scenarios", "paper", "--json-only", "--no-progress", "--out", str(tmp_path)]
    assert main(argv) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert [(row["scenario"], row["seed"]) for row in results["episodes"]] == [("paper", None)]
    assert not (tmp_path / "report.md").exists()
    assert math.isfinite(results["ranking"]["paper"][0]["iae_mean"])


def test_train_forwards_the_rest_of_the_command_line_to_train_cli(monkeypatch):
    seen = []
    fake = types.ModuleType("wmr_train.cli")
    fake.main = lambda argv, several_seeds: seen.append((argv, several_seeds)) or 7
    monkeypatch.setitem(sys.modules, "wmr_train.cli", fake)  # the real one imports torch
    assert main(["train", "--total-steps", "10", "--seed", "3"]) == 7
    from wmr_bench.seeds import train_seeds

    assert seen == [(["--total-steps", "10", "--seed", "3"], train_seeds)]  # --seeds, if given, run by wmr_bench.seeds


def single_env_episode(agent, seed: int, scenario: str = "random", **env_kwargs) -> dict:
    """The same episode on the single env, one robot at a time: an independent path to the metrics."""
    env = gymnasium.make("WMRSlip-v0", scenario=scenario, **env_kwargs)
    observation, info = env.reset(seed=seed)
    samples = [(info["position_error"], info["applied_action"], info["wheel_speeds"])]
    terminated = truncated = False
    while not (terminated or truncated):
        action, _ = agent.predict(observation[None])
        observation, _, terminated, truncated, info = env.step(action[0])
        samples.append((info["position_error"], info["applied_action"], info["wheel_speeds"]))
    error, applied, wheels = (np.array([s[i] for s in samples], dtype=float) for i in range(3))
    return episode_metrics(EpisodeTrace(error, applied, wheels, 0.01, 1000, bool(terminated)))


def test_the_batched_runner_matches_single_env_episodes():
    episodes = run_condition({"standin": StandIn(), "runaway": Runaway()}, Condition("random"), [7, 8])
    for episode in (episodes[1], episodes[2]):  # standin on seed 8, runaway on seed 7
        expected = single_env_episode(StandIn() if episode.agent == "standin" else Runaway(), episode.seed)
        assert episode.metrics["steps"] == expected["steps"] and episode.metrics["diverged"] == expected["diverged"]
        for metric in METRICS:
            assert episode.metrics[metric] == pytest.approx(expected[metric], rel=1e-5, abs=1e-9), metric
    runaway = episodes[2]
    assert runaway.metrics["diverged"] and len(runaway.series.t) == runaway.metrics["steps"] + 1  # first episode only
    grouped = per_agent(episodes)
    assert list(grouped) == ["standin", "runaway"] and [e.seed for e in grouped["runaway"]] == [7, 8]
    means = mean_metrics([e.metrics for e in grouped["runaway"]], keys=("iae", "steps"))
    assert means == pytest.approx({"iae": (episodes[2].metrics["iae"] + episodes[3].metrics["iae"]) / 2,
                                   "steps": (episodes[2].metrics["steps"] + episodes[3].metrics["steps"]) / 2})  # fmt: skip


def test_perfect_tracking_of_the_nominal_circle_scores_p_avg_one_and_no_error():
    """On the nominal scenario the exact law keeps v = 1 m/s, omega = 1 rad/s: P_avg = 0 + 1^2 (eq. 42)."""
    (episode,) = run_condition({"standin": StandIn()}, Condition("nominal"), [None])
    m = episode.metrics
    assert m["p_avg"] == pytest.approx(1.0, abs=1e-6)
    assert m["iae"] < 1e-6 and m["chattering"] < 1e-3 and not m["diverged"]
    assert m["wheel_effort"] == pytest.approx(((1.0 + 0.15) ** 2 + (1.0 - 0.15) ** 2) / 2 / 0.1**2, rel=1e-6)  # eq. 2-3 inverted


def test_model_option_ranks_stored_models_by_name_and_refuses_bad_ones_before_running(tmp_path, capsys):
    import shutil

    from wmr_train.agent import SHIPPED_MODEL

    copy = tmp_path / "mine"
    shutil.copytree(SHIPPED_MODEL, copy)
    argv = ["bench", "--agents", "fbtc", "--model", f"mine={copy}", "--model", f"ppo={SHIPPED_MODEL}", "--scenarios", "paper",
            "--json-only", "--no-progress"]  # fmt: skip
    assert main([*argv, "--out", str(tmp_path / "out")]) == 0
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert results["settings"]["models"] == {"mine": [str(copy)], "ppo": [str(SHIPPED_MODEL)]}
    rows = {row["agent"]: row for row in results["episodes"]}
    assert sorted(rows) == ["fbtc", "mine", "ppo"]
    assert rows["mine"]["iae"] == rows["ppo"]["iae"]  # the same model under two names
    for bad, words in (
        (f"x={tmp_path / 'nothing'}", ("--model x=", "nothing", "is missing")),
        (f"fsmc={copy}", ("classical agent",)),
        ("no-equals-sign", ("NAME=DIR",)),
    ):
        assert _status(lambda bad=bad: main(["bench", "--model", bad, "--no-progress", "--out", str(tmp_path / "bad")])) == 2
        error = capsys.readouterr().err.strip()
        assert len(error.splitlines()) == 1 and all(word in error for word in words), error
    assert not (tmp_path / "bad").exists()


@pytest.mark.regression
def test_a_streamed_run_reproduces_the_rows_and_ranking_of_the_unchunked_runner(tmp_path, monkeypatch):
    """Chunks of 5 seeds (10 robots) give bit for bit the rows and ranking of one chunk holding every
    seed, and, within round-off, those the runner gave before it streamed and before the env's
    phasors (tests/data/bench_before_streaming.json, stored from that code). That file was written on an
    AVX-512 CPU; its largest deviation, 9.13e-10 relative (fsmc's rms_error_last_half at d = 0.5), comes from
    the phasors' round-off and moves by 4e-14 between this CPU's SIMD dispatch and the baseline dispatch
    (AVX2 CPU), so rel 1e-9 holds across CPUs (tests/cross_cpu.py)."""
    from wmr_bench import episodes as runner

    argv = ["bench", "--agents", "fsmc,kanayama", "--scenarios", "paper,random", "--episodes", "24", "--difficulties", "0.5,1",
            "--json-only", "--no-progress"]  # fmt: skip
    drop = lambda entry: {k: v for k, v in entry.items() if not k.startswith("compute_time_us")  # noqa: E731
                          and k not in ("training_seed", *SOLVER_FIELDS, "privileged") and not k.startswith("regret_")}
    # schema 2's and 3's; the stored rows are schema 1's
    documents = []
    for robots, out in ((48, tmp_path / "one"), (10, tmp_path / "chunked")):
        monkeypatch.setattr(runner, "ROBOTS_PER_CHUNK", robots)
        assert main([*argv, "--out", str(out)]) == 0
        results = json.loads((out / "results.json").read_text())
        documents.append({"episodes": [drop(row) for row in results["episodes"]],
                          "ranking": {c: [drop(e) for e in entries] for c, entries in results["ranking"].items()}})  # fmt: skip
    whole, chunked = documents
    assert chunked == whole
    stored = json.loads((Path(__file__).parent / "data" / "bench_before_streaming.json").read_text())
    pairs = [*zip(chunked["episodes"], stored["episodes"], strict=True)]
    for condition, entries in stored["ranking"].items():  # the same agents in the same places
        pairs += zip(chunked["ranking"][condition], entries, strict=True)
    interval = ("_ci_low", "_ci_high")  # the stored file's are percentile intervals; BCa's are checked below
    for now, before in pairs:
        assert now.keys() - {"stressor", "stressor_level"} == before.keys()  # rows gained the stressor sweep's columns
        for key, value in before.items():
            if not key.endswith(interval):
                assert now[key] == (pytest.approx(value, rel=1e-9, abs=1e-12) if isinstance(value, float) else value), key
    for condition, entries in chunked["ranking"].items():  # the intervals: scipy's BCa on each metric's values, computed here
        for entry in entries:
            rows = [row for row in chunked["episodes"] if row["condition"] == condition and row["agent"] == entry["agent"]]
            for metric in ("iae", "p_avg", "max_error", "chattering"):
                values = np.array([row[metric] for row in rows])
                expected = (values[0], values[0])  # one deterministic episode: the point interval
                if len(values) > 1:
                    bca = stats.bootstrap((values,), np.mean, n_resamples=4000, method="BCa", rng=np.random.default_rng(0))
                    expected = tuple(bca.confidence_interval)
                now = (entry[f"{metric}_ci_low"], entry[f"{metric}_ci_high"])
                assert now == pytest.approx(expected, rel=1e-12, abs=0), (condition, entry["agent"], metric)


def test_chunks_hold_at_most_robots_per_chunk_robots_and_the_bar_moves_per_chunk(monkeypatch):
    from wmr_bench import episodes as runner

    chunks, done = [], []
    real_chunk = runner._run_chunk

    def chunk(agents, condition, seeds, kept, on_done, *options):
        chunks.append((len(seeds), kept))
        done.append([])
        return real_chunk(agents, condition, seeds, kept, done[-1].append, *options)

    monkeypatch.setattr(runner, "_run_chunk", chunk)
    episodes = run_condition({"standin": StandIn(), "runaway": Runaway()}, Condition("random"), list(range(7)), robots_per_chunk=6,
                             on_done=lambda count: None)  # fmt: skip
    assert chunks == [(3, 1), (3, 0), (1, 0)] and [sum(reports) for reports in done] == [6, 6, 2]
    horizon = WMRConfig().max_episode_steps
    assert len(done[0]) == horizon // runner.PROGRESS_PERIODS  # during the chunk, and once more at its end
    assert done[0][:-1] == [6 * k * runner.PROGRESS_PERIODS // horizon - 6 * (k - 1) * runner.PROGRESS_PERIODS // horizon
                            for k in range(1, len(done[0]))]  # fmt: skip
    assert [(e.agent, e.seed) for e in episodes] == [(a, s) for a in ("standin", "runaway") for s in range(7)]


def test_series_are_kept_for_the_first_seeds_only_and_copied_out_of_the_chunk():
    episodes = run_condition({"standin": StandIn()}, Condition("random"), [3, 4, 5], keep_series=2, robots_per_chunk=1)
    assert [e.seed for e in episodes] == [3, 4, 5]
    assert [e.series is not None for e in episodes] == [True, True, False]
    assert len(episodes[1].series.t) == episodes[1].metrics["steps"] + 1 and episodes[1].series.t.base is None


def test_several_runs_of_one_learned_agent_are_ranked_together_and_per_training_seed(tmp_path):
    import shutil

    from wmr_train.agent import SHIPPED_MODEL

    for seed in (0, 1):  # a wmr train --seeds folder: one run directory per seed, its selected model in ppo/
        shutil.copytree(SHIPPED_MODEL, tmp_path / "seeds" / f"seed_{seed}" / "ppo")
        card = tmp_path / "seeds" / f"seed_{seed}" / "ppo" / "card.json"
        card.write_text(json.dumps({**json.loads(card.read_text()), "seed": seed}))
        from wmr_train.model_store import CARD_DIGEST, digest_line

        (card.parent / CARD_DIGEST).write_text(digest_line(card))  # the card changed, so its digest
    argv = ["bench", "--agents", "fsmc", "--model", f"ppo={tmp_path / 'seeds'}", "--scenarios", "random", "--episodes", "2",
            "--difficulties", "1", "--json-only", "--no-progress", "--no-tuned", "--out", str(tmp_path / "out")]  # fmt: skip
    assert main(argv) == 0
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert results["settings"]["runs"] == {"ppo": ["ppo#0", "ppo#1"]}
    ppo = [row for row in results["episodes"] if row["agent"] == "ppo"]
    assert sorted((row["training_seed"], row["seed"]) for row in ppo) == [(0, 100_000), (0, 100_001), (1, 100_000), (1, 100_001)]
    assert [entry["training_seed"] for entry in results["per_seed"]["random"]["ppo"]] == [0, 1]
    entry = results["statistics"]["random"]["agents"]["ppo"]
    assert entry["training_seeds"] == [0, 1] and set(entry["probability_of_improvement"]) == {"fsmc"}
    assert entry["iqm"]["ci_low"] <= entry["iqm"]["value"] <= entry["iqm"]["ci_high"]
    (ranked,) = [e for e in results["ranking"]["random"] if e["agent"] == "ppo"]
    assert ranked["n"] == 4  # both seeds' episodes in the ranking
    (tmp_path / "seeds" / "seed_1" / "ppo" / "card.json").write_text((tmp_path / "seeds" / "seed_0" / "ppo" / "card.json").read_text())
    assert _status(lambda: main(argv)) == 2  # two runs with one training seed: refused before any episode


def test_tuned_companions_run_beside_their_agents_on_the_scenarios_but_not_the_sweep():
    from wmr_bench.bench import run_episodes

    assert choices.tuned_companions(["fsmc", "ppo", "fbtc", "fbtc-tuned"]) == ["fsmc-tuned"]  # shipped files; no duplicate
    conditions = [(Condition("random"), [100_000]), (Condition("random", 2.0), [100_000])]
    episodes = run_episodes({"standin": StandIn(), "standin-tuned": StandIn()}, conditions, progress=False, beside=["standin-tuned"],
                            main=["random"])  # fmt: skip
    assert [(e.agent, e.condition.name) for e in episodes] == [("standin", "random"), ("standin-tuned", "random"),
                                                              ("standin", "random@d=2")]  # fmt: skip


def test_the_stressor_sweep_tables_name_every_stressor_of_the_env():
    from wmr_gym.stressors import STRESSOR_ARGUMENTS

    assert list(bench.STRESSOR_LEVELS) == list(bench.STRESSOR_UNITS) == list(STRESSOR_ARGUMENTS)


def test_stressor_sweeps_run_each_stressor_alone_and_plot_iae_and_p_avg_against_its_level(stand_ins, tmp_path, capsys):
    argv = ["bench", "--agents", "standin", "--scenarios", "random", "--episodes", "2", "--difficulties", "1",
            "--stressors", "latency,velocity_noise", "--no-progress", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    levels = bench.STRESSOR_LEVELS
    assert results["settings"]["stressor_levels"] == {"latency": [0, *levels["latency"]], "velocity_noise": [0, *levels["velocity_noise"]]}
    expected = ["random", *(f"random+latency={level:g}" for level in levels["latency"]),
                *(f"random+velocity_noise={level:g}" for level in levels["velocity_noise"])]  # fmt: skip
    assert list(results["ranking"]) == expected
    row = next(r for r in results["episodes"] if r["condition"] == "random+latency=2" and r["seed"] == 100_001)
    assert (row["stressor"], row["stressor_level"]) == ("latency", 2)
    alone = single_env_episode(StandIn(), 100_001, latency=2)  # the stressor and nothing else
    assert row["iae"] == pytest.approx(alone["iae"], rel=1e-6) and row["p_avg"] == pytest.approx(alone["p_avg"], rel=1e-6)
    for stressor in ("latency", "velocity_noise"):
        for metric in ("iae", "p_avg"):
            assert (tmp_path / f"{metric}_vs_{stressor}.png").stat().st_size > 10_000
            assert (tmp_path / f"{metric}_vs_{stressor}.pdf").read_bytes().startswith(b"%PDF")
    report = (tmp_path / "report.md").read_text()
    assert "## IAE against latency alone" in report and "## P_avg against velocity_noise alone" in report
    printed = capsys.readouterr().out
    assert "== IAE against latency [periods]" in printed
    assert max(map(len, printed.splitlines())) <= 120  # every printed table within the terminal width
    default = bench.BenchSettings(out=tmp_path / "default")
    assert not any(condition.stressor for condition, _ in bench.plan(default))  # the default run has no sweep


def test_bench_runs_on_the_realistic_env_when_asked(stand_ins, tmp_path):
    argv = ["bench", "--agents", "standin", "--scenarios", "random", "--episodes", "1", "--difficulties", "1",
            "--env", "WMRSlipRealistic-v0", "--json-only", "--no-progress", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["env_id"] == "WMRSlipRealistic-v0"
    (row,) = results["episodes"]
    alone = single_env_episode(StandIn(), 100_000, **REALISTIC_STRESSORS)
    assert row["iae"] == pytest.approx(alone["iae"], rel=1e-6)
    assert row["iae"] != pytest.approx(single_env_episode(StandIn(), 100_000)["iae"], rel=1e-3)


def test_a_broken_tuned_file_drops_only_its_own_companion(tmp_path, monkeypatch, capsys):
    from wmr_baselines.tuned import TUNED_DIR

    tuned = tmp_path / "tuned"
    tuned.mkdir()
    for path in TUNED_DIR.glob("*.json"):
        (tuned / path.name).write_bytes(path.read_bytes())
    (tuned / "fsmc-tuned.json").write_text("[" * 50 + "]" * 50)
    monkeypatch.setattr("wmr_baselines.tuned.TUNED_DIR", tuned)
    argv = ["bench", "--scenarios", "paper", "--json-only", "--no-progress", "--out", str(tmp_path / "out")]
    assert main(argv) == 0
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert "fsmc-tuned" not in results["settings"]["agents"] and {"fsmc", "fbtc-tuned", "stsmc-tuned"} <= set(results["settings"]["agents"])
    assert any("fsmc-tuned.json is nested deeper than" in note for note in results["skipped"])


def test_conditions_run_in_forked_workers_give_this_process_rows_bit_for_bit(monkeypatch, tmp_path):
    """``wmr bench`` forks a worker per CPU, each running whole conditions: the rows equal a ``--serial`` run's but
    for the compute times, and an agent class that cannot be pickled (defined here) runs, being inherited, not sent."""

    class Local(StandIn):  # a class local to this test: pickle cannot name it
        name = "local"

    monkeypatch.setitem(wmr_baselines.AGENTS, "local", Local)
    monkeypatch.setitem(wmr_baselines.AGENTS, "runaway", Runaway)
    results = {}
    for label, extra in (("serial", ["--serial"]), ("forked", ["--num-cpus", "2"])):
        argv = ["bench", "--agents", "local,runaway", "--scenarios", "paper,nominal,random", "--episodes", "2", "--difficulties",
                "0,1", "--no-plots", "--no-progress", "--out", str(tmp_path / label), *extra]  # fmt: skip
        assert main(argv) == 0
        results[label] = json.loads((tmp_path / label / "results.json").read_text())
    assert results["serial"]["settings"]["engine"] == {"engine": "this process"}
    assert results["forked"]["settings"]["engine"] == {"engine": "forked processes", "cpus": 2}

    def rows(document):
        return [{key: value for key, value in row.items() if key != "compute_time_us"} for row in document["episodes"]]

    assert rows(results["forked"]) == rows(results["serial"])
    assert [row["condition"] for row in results["forked"]["episodes"]][::2] == ["paper", "nominal", *["random@d=0"] * 2, *["random"] * 2]
    assert main(["bench", "--serial", "--ray", "--out", str(tmp_path / "x")]) == 2 and not (tmp_path / "x").exists()


@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="reads the process table from /proc (Linux)")
def test_the_forked_workers_end_when_the_run_is_killed(tmp_path):
    """A run killed outright (SIGKILL: nothing of it runs again) cannot stop its workers; they end by themselves within
    about a second (wmr_bench.engine.end_with_parent) instead of blocking for ever on a queue nobody reads."""
    out = tmp_path / "results"
    command = [sys.executable, "-c", SLOW_BENCH, "bench", "--agents", "slow", "--scenarios", "paper,nominal", "--num-cpus", "2",
               "--out", str(out)]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while len(running_with(str(out))) < 3 and time.monotonic() < deadline:  # the run and its two workers
        time.sleep(0.1)
    assert len(running_with(str(out))) == 3
    process.kill()
    process.wait()
    deadline = time.monotonic() + 10
    while running_with(str(out)) and time.monotonic() < deadline:
        time.sleep(0.1)
    survivors = running_with(str(out))
    for pid in survivors:  # not left behind by a failing run of this test
        os.kill(pid, signal.SIGKILL)
    assert survivors == []


def test_sigint_stops_the_forked_workers_at_once(tmp_path):
    """Ctrl-C on a run whose conditions are in worker processes: the run ends within seconds (each episode of the
    slow agent takes 10 s), with the one-line message, and no worker outlives it."""
    out = tmp_path / "results"
    command = [sys.executable, "-c", SLOW_BENCH, "bench", "--agents", "slow", "--scenarios", "paper,nominal", "--num-cpus", "2",
               "--out", str(out)]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # fmt: skip
    seen, deadline = b"", time.monotonic() + 120
    while b"wmr bench" not in seen and process.poll() is None and time.monotonic() < deadline:
        seen += os.read(process.stderr.fileno(), 4096)
    time.sleep(1.0)
    process.send_signal(signal.SIGINT)
    sent = time.monotonic()
    rest = process.communicate(timeout=60)[1]
    assert process.returncode == 130 and time.monotonic() - sent < 5, (seen + rest).decode()
    assert f"wmr bench: interrupted; {out} left as it was" in rest.decode()
    time.sleep(0.5)
    assert running_with(str(out)) == [] and not out.exists()


def test_a_file_the_user_adds_to_the_output_folder_during_a_run_is_never_lost(tmp_path, capsys):
    """A user's file appearing in the output folder while the episodes run (an agent writes it from a worker, as
    ``echo notes > OUT/notes.txt`` would) refuses the new set with status 2 and keeps the file and the folder as they
    were; one appearing while the set is written, just before the swap, likewise (the swap's own check)."""
    from wmr_files.atomic import replace_directory_atomically
    from wmr_files.output_manifest import check_replaceable

    out = tmp_path / "res"
    small = ["--scenarios", "random", "--episodes", "2", "--difficulties", "1", "--no-progress", "--json-only"]
    assert main(["bench", "--agents", "fsmc", *small, "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    agent = tmp_path / "writer.py"
    agent.write_text(textwrap.dedent(f"""
        from pathlib import Path
        import numpy as np

        class Writer:
            calls = 0

            def predict(self, observation, state=None, episode_start=None, deterministic=True):
                self.calls += 1
                if self.calls == 50:
                    Path({str(out / "notes.txt")!r}).write_text("my notes\\n")
                return np.tile([1.0, 0.5], (len(observation), 1)), None
    """))
    assert main(["bench", "--agent", f"w={agent}:Writer", "--agents", "fsmc,w", *small, "--out", str(out)]) == 2
    assert "notes.txt" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "my notes\n"
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.name != "notes.txt"} == before
    (out / "notes.txt").unlink()

    def write(folder):
        (folder / "results.json").write_text("{}")
        (out / "late.txt").write_text("written while the set was")

    with pytest.raises(OutputFolderError, match="late.txt"):
        replace_directory_atomically(out, write, check=lambda: check_replaceable(out))
    assert (out / "late.txt").is_file() and not [p for p in tmp_path.iterdir() if p.name.startswith(".res.")]


def test_files_named_like_temporaries_are_the_users_unless_they_have_their_exact_shape(tmp_path):
    from wmr_files.atomic import remove_stale_temporaries

    ended = subprocess.Popen(["true"])
    ended.wait()  # a process id no process has now
    out, pid = tmp_path / "res", ended.pid
    users = [tmp_path / f".res.{pid}.{kind}" for kind in ("backup.old", "keep.tmp", "abcdefgh.tmp")]
    users[0].write_text("mine")
    users[1].mkdir()
    (users[1] / "a.txt").write_text("mine too")
    users[2].write_text("a file, not a folder")
    stale = tmp_path / f".res.{pid}.k2_x9q0a.tmp"
    stale.mkdir()
    assert remove_stale_temporaries(out) == [stale]
    assert all(user.exists() for user in users) and (users[1] / "a.txt").read_text() == "mine too" and not stale.exists()


def test_several_runs_of_your_own_agent_are_one_entry_with_the_across_seed_statistics(tmp_path, capsys):
    """``--agent NAME#SEED=...`` repeated: the runs are ranked together and per seed, with rliable's statistics, as
    ``--model`` folders are; each run's episodes are what it scores alone."""
    source = tmp_path / "mine.py"
    source.write_text("from wmr_baselines import make_agent\n\n\ndef seed3(dt):\n    return make_agent('fsmc', dt=dt, kappa_1=4.0)\n\n\n"
                      "def seed8(dt):\n    return make_agent('fsmc', dt=dt, kappa_1=30.0)\n")  # fmt: skip
    common = ["--scenarios", "random", "--episodes", "3", "--difficulties", "1", "--json-only", "--no-progress", "--no-tuned"]
    argv = ["bench", "--agents", "fsmc,mine", "--agent", f"mine#3={source}:seed3", "--agent", f"mine#8={source}:seed8", *common,
            "--out", str(tmp_path / "runs")]  # fmt: skip
    assert main(argv) == 0
    results = json.loads((tmp_path / "runs" / "results.json").read_text())
    entry = results["statistics"]["random"]["agents"]["mine"]
    assert entry["learned"] and entry["training_seeds"] == [3, 8] and set(entry["probability_of_improvement"]) == {"fsmc"}
    per_seed = {run["training_seed"]: run["iae_mean"] for run in results["per_seed"]["random"]["mine"]}
    for seed in (3, 8):  # each run alone
        alone = ["bench", "--agents", "single", "--agent", f"single={source}:seed{seed}", *common, "--out", str(tmp_path / f"alone{seed}")]
        assert main(alone) == 0
        (ranked,) = json.loads((tmp_path / f"alone{seed}" / "results.json").read_text())["ranking"]["random"]
        assert per_seed[seed] == pytest.approx(ranked["iae_mean"], rel=1e-12)
    assert per_seed[3] != pytest.approx(per_seed[8], rel=1e-3)  # two different runs, not one counted twice
    capsys.readouterr()
    mixed = ["bench", "--agents", "mine", "--agent", f"mine={source}:seed3", "--agent", f"mine#8={source}:seed8", *common,
             "--out", str(tmp_path / "mixed")]  # fmt: skip
    assert _status(lambda: main(mixed)) == 2
    assert "give every run of 'mine' a seed" in capsys.readouterr().err
