"""Every script of examples/ runs, with small arguments, in an empty folder (nothing is written into the
checkout), and does what its docstring says. Examples are found by globbing examples/*.py, so a new one
fails here until it is given its small arguments and a check below."""

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from cross_cpu import SHIPPED_PPO_PAPER_IAE, SHIPPED_PPO_RTOL

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
TIMEOUT_S = 300  # each takes seconds; the margin is for a loaded 2-core machine


def check_train_sb3(folder: Path, stdout: str) -> None:
    import wmr_gym
    from wmr_train.agent import LearnedAgent

    card = json.loads((folder / "sac" / "card.json").read_text())
    assert card["algorithm"] == "SAC" and card["num_timesteps"] >= 300
    agent = LearnedAgent(folder / "sac")  # the stored model loads (hashes, fingerprint, spaces) and acts
    action, _ = agent.predict(wmr_gym.WMRSlipEnv().reset(seed=0)[0])
    assert action.shape == (2,)


def check_evaluate_against_baselines(folder: Path, stdout: str) -> None:
    results = json.loads((folder / "results" / "results.json").read_text())
    assert set(results["ranking"]) == {"paper"}
    assert {entry["agent"] for entry in results["ranking"]["paper"]} == {"fbtc", "fsmc", "stsmc", "bsmc", "shipped"}
    line = next(line for line in stdout.splitlines() if line.startswith("paper: shipped IAE "))
    printed = float(line.split("IAE ")[1].split()[0])
    (shipped,) = (entry for entry in results["ranking"]["paper"] if entry["agent"] == "shipped")
    assert printed == float(f"{shipped['iae_mean']:.4g}"), line  # the figure printed is the result file's
    assert printed == pytest.approx(SHIPPED_PPO_PAPER_IAE, rel=SHIPPED_PPO_RTOL), line  # and agrees across CPUs
    assert "best baseline bsmc" in stdout, stdout


def check_record_video(folder: Path, stdout: str) -> None:
    from moviepy import VideoFileClip

    videos = list((folder / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000, videos
    with VideoFileClip(str(videos[0])) as clip:
        assert abs(clip.duration - 0.3) < 0.02, clip.duration  # plays in real time: 0.3 s simulated, 31 frames at 1 / dt


def check_custom_scenario(folder: Path, stdout: str) -> None:
    lines = stdout.splitlines()
    assert [line.split(":")[0] for line in lines] == ["fsmc", "stsmc", "hand-set circle"], stdout
    iae = [float(line.split("mean IAE ")[1].split()[0]) for line in lines[:2]]
    assert all(0 < value < 10 for value in iae), iae


def check_your_agent(name: str, spec: str):
    def check(folder: Path, stdout: str) -> None:
        results = json.loads((folder / "results" / "results.json").read_text())
        ranked = [entry["agent"] for entry in results["ranking"]["random"]]
        assert ranked == ["fsmc", name], ranked  # FSMC tracks better than a hand-tuned law
        assert results["settings"]["user_agents"] == {name: str(ROOT / "examples" / spec)}
        assert results["protocol"]["seeds"] == [100_000, 100_001, 100_002, 100_003]
        entry = results["ranking"]["random"][1]
        assert entry["n_diverged"] == 0 and 0 < entry["iae_mean"] < 2, entry  # it tracks: no divergence, IAE within 10x FSMC's
        assert f"2  {name}" in stdout, stdout

    return check


SHIPPED_PPO = str(ROOT / "train" / "models" / "ppo")
SMALL_RUNS = {
    "train_sb3.py": (["--algo", "SAC", "--steps", "300", "--n-envs", "2", "--out", "sac"], check_train_sb3),
    "evaluate_against_baselines.py": (
        ["--model", SHIPPED_PPO, "--name", "shipped", "--scenarios", "paper", "--no-plots", "--out", "results"],
        check_evaluate_against_baselines,
    ),
    "record_video.py": (["--seconds", "0.3", "--out", "videos"], check_record_video),
    "custom_scenario.py": (["--episodes", "4"], check_custom_scenario),
    "pd_controller.py": (["--episodes", "4", "--out", "results"], check_your_agent("pd", "pd_controller.py:PD")),
    "torch_policy.py": (["--episodes", "4", "--out", "results"], check_your_agent("net", "torch_policy.py:PolicyNet")),
}
"""Each example's small arguments and the check of what it wrote and printed."""


@pytest.mark.parametrize("example", EXAMPLES, ids=[path.name for path in EXAMPLES])
def test_example_runs_and_does_what_it_says(example, tmp_path):
    assert example.name in SMALL_RUNS, f"give examples/{example.name} its small arguments and a check in SMALL_RUNS"
    docstring = ast.get_docstring(ast.parse(example.read_text())) or ""
    assert "What it shows" in docstring and "How long" in docstring, f"{example.name}: say what it shows and how long it runs"
    arguments, check = SMALL_RUNS[example.name]
    environment = {**os.environ, "MPLBACKEND": "Agg"}
    checkout_before = checkout_status()
    run = subprocess.run([sys.executable, str(example), *arguments], cwd=tmp_path, capture_output=True, text=True, timeout=TIMEOUT_S,
                         env=environment)  # fmt: skip
    assert run.returncode == 0, f"examples/{example.name} failed:\n{run.stderr[-3000:]}"
    check(tmp_path, run.stdout)
    assert checkout_status() == checkout_before, f"examples/{example.name} wrote into the checkout"


def checkout_status() -> list[str]:
    """``git status`` of the checkout, untracked and ignored paths included (results/, runs/, videos/, ...), less the
    bytecode caches that importing the project may write."""
    status = subprocess.run(["git", "status", "--porcelain", "--ignored"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [line for line in status.splitlines() if "__pycache__" not in line]


def test_every_small_run_names_an_existing_example():
    assert sorted(SMALL_RUNS) == [path.name for path in EXAMPLES]
