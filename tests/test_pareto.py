"""wmr pareto and the learning curves, end to end on tiny runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

import wmr_gym
from wmr_bench import curves, pareto
from wmr_bench.styles import agent_style
from wmr_cli import pareto as pareto_command
from wmr_cli.wmr import main as wmr

FAST = ["--eval-freq", "0"]


@pytest.fixture(scope="module")
def conf(tmp_path_factory: pytest.TempPathFactory) -> Path:
    document = yaml.safe_load(Path("train/residual_stsmc.yml").read_text())
    entry = document[wmr_gym.ENV_ID]
    entry.update(n_envs=4, n_timesteps=512, batch_size=256)
    path = tmp_path_factory.mktemp("conf") / "conf.yml"
    path.write_text(yaml.safe_dump(document))
    return path


def test_pareto_trains_each_weight_and_plots_every_agent(conf: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    argv = ["pareto", "--conf-file", str(conf), "--weights", "0,40", "--out", str(out), "--episodes", "2", "--first-seed", "1000000"]
    assert wmr([*argv, *FAST]) == 0
    for weight in ("0", "40"):
        trained = yaml.safe_load((out / f"effort_weight={weight}" / "conf.yml").read_text())
        assert trained[wmr_gym.ENV_ID]["env_kwargs"]["reward"]["effort_weight"] == float(weight)
        card = json.loads((out / f"effort_weight={weight}" / "ppo" / "card.json").read_text())
        assert card["env_kwargs"]["reward"]["effort_weight"] == float(weight)
    document = json.loads((out / "pareto.json").read_text())
    names = {entry["agent"] for entry in document["entries"]}
    assert {"w=0", "w=40", "fsmc", "stsmc", "fbtc", "base stsmc(beta=5,disturbance_rate_bound=20)"} <= names
    assert any(entry["pareto"] for entry in document["entries"])
    assert all(entry["iae_ci_low"] <= entry["iae_mean"] <= entry["iae_ci_high"] for entry in document["entries"])
    assert (out / "pareto.png").stat().st_size > 10_000
    # a rerun finds the models and trains nothing
    stamp = (out / "effort_weight=0" / "ppo" / "card.json").stat().st_mtime_ns
    assert pareto.train_weight(pareto_command.parser().parse_args(argv[1:]), 0.0) == out / "effort_weight=0" / "ppo"
    assert (out / "effort_weight=0" / "ppo" / "card.json").stat().st_mtime_ns == stamp
    with pytest.raises(SystemExit) as refused:
        wmr(["pareto", "--conf-file", str(conf), "--weights", "x"])
    assert refused.value.code == 2


def test_learning_curves_evaluate_every_checkpoint(conf: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    assert wmr(["train", "--conf-file", str(conf), "--total-steps", "1024", "--out", str(run), "--checkpoint-freq", "512",
                "--no-progress-bar", *FAST]) == 0  # fmt: skip
    out = tmp_path / "curves.png"
    assert curves.main([str(run), "--episodes", "2", "--out", str(out)]) == 0
    result = json.loads(out.with_suffix(".json").read_text())
    points = result["runs"][str(run)]["points"]
    assert [p["steps"] for p in points] == [512, 1024]
    assert all(p["wall_s"] >= 0 for p in points) and points[0]["wall_s"] <= points[1]["wall_s"]
    assert set(result["references"]) == {"fsmc", "stsmc", "base stsmc"} and out.stat().st_size > 10_000
    assert curves.main([str(tmp_path / "nothing"), "--episodes", "2", "--out", str(out)]) == 2


def test_a_resumed_runs_wall_time_follows_its_earlier_segments(tmp_path: Path) -> None:
    """Each segment's clock starts at 0 (SB3's time_elapsed); a resumed segment's follows the earlier segments' time at its
    first step, the steps a killed segment ran past its checkpoint dropped, the segments in the order of their steps."""
    logs = {0: [(100, 10.0), (200, 20.0), (300, 30.0)], 200: [(300, 12.0), (1000, 50.0)], 1000: [(1100, 5.0)]}
    for first, rows in logs.items():  # segment_1000 sorts before segment_200 as text
        folder = tmp_path / "logs" / f"segment_{first}"
        folder.mkdir(parents=True)
        lines = ["time/total_timesteps,time/time_elapsed,train/loss", *(f"{steps},{seconds},0.5" for steps, seconds in rows), "1200,,0.4"]
        (folder / "progress.csv").write_text("\n".join(lines) + "\n")
    assert curves.wall_seconds(tmp_path, [0, 100, 200, 300, 1000, 1100]).tolist() == [0.0, 10.0, 20.0, 32.0, 70.0, 75.0]
    (tmp_path / "empty" / "logs" / "segment_0").mkdir(parents=True)
    (tmp_path / "empty" / "logs" / "segment_0" / "progress.csv").write_text("time/total_timesteps,time/time_elapsed\n")
    with pytest.raises(ValueError, match="no progress.csv with time/time_elapsed"):
        curves.wall_seconds(tmp_path / "empty", [100])


def test_the_curves_name_each_run_by_the_fewest_path_parts_that_tell_the_runs_apart() -> None:
    assert curves.run_labels(["runs/a", "other/b"]) == {"runs/a": "a", "other/b": "b"}
    assert curves.run_labels(["lb/sac/seed_0", "lb/ppo/seed_0", "lb/sac/seed_1"]) == {
        "lb/sac/seed_0": "sac/seed_0", "lb/ppo/seed_0": "ppo/seed_0", "lb/sac/seed_1": "sac/seed_1"}  # fmt: skip
    labels = curves.run_labels(["lb/sac/seed_0", "lb/ppo/seed_0", "lb/sac/seed_1"])
    assert curves.run_families(labels) == {"lb/sac/seed_0": ("sac", "o"), "lb/ppo/seed_0": ("ppo", "o"), "lb/sac/seed_1": ("sac", "s")}
    assert curves.run_families({"runs/a": "a", "runs/b": "b"}) == {"runs/a": ("a", "o"), "runs/b": ("b", "o")}  # each its own
    # no two families of a figure share a colour, though sac's and td3's names hash to one colour of the palette
    assert agent_style("sac").colour == agent_style("td3").colour
    colours = curves.family_colours(["sac", "ppo", "td3", "tqc", "sac"], taken=[agent_style("fsmc").colour])
    assert list(colours) == ["sac", "ppo", "td3", "tqc"] and colours["ppo"] == agent_style("ppo").colour
    assert len({*colours.values(), agent_style("fsmc").colour}) == 5
