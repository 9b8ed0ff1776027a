"""Your own agents in the benchmark: ``wmr bench --agent NAME=file.py:attr`` / ``module:attr``, entry points, objects by name."""

import json
import math
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import wmr_bench
from wmr_bench import agent_spec
from wmr_bench.bench import BenchSettings
from wmr_bench.choices import UsageError
from wmr_cli.wmr import main

USER_AGENTS = textwrap.dedent('''
    import numpy as np
    import torch

    from wmr_gym import Obs


    class PD:
        """A PD law on the position error: drive along r' - kp e - kd e', turn toward it."""

        def __init__(self, kp=2.0, kd=0.1, k_heading=5.0, dt=0.01):
            self.kp, self.kd, self.k_heading, self.dt = kp, kd, k_heading, dt

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            o = np.atleast_2d(observation)
            wx = o[:, Obs.REF_VELOCITY_X] - self.kp * o[:, Obs.ERROR_X] - self.kd * o[:, Obs.VELOCITY_ERROR_X]
            wy = o[:, Obs.REF_VELOCITY_Y] - self.kp * o[:, Obs.ERROR_Y] - self.kd * o[:, Obs.VELOCITY_ERROR_Y]
            c, s = o[:, Obs.COS_HEADING], o[:, Obs.SIN_HEADING]
            action = np.stack((c * wx + s * wy, self.k_heading * np.arctan2(c * wy - s * wx, c * wx + s * wy)), axis=1)
            return action.astype(np.float32), state


    stiff = PD(kp=4.0)


    def policy(observation):
        return stiff.predict(observation)[0] * 0.9


    class Net(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.kp = torch.nn.Parameter(torch.tensor(2.0))

        def forward(self, o):
            wx, wy = o[:, 6] - self.kp * o[:, 0], o[:, 7] - self.kp * o[:, 1]
            c, s = o[:, 4], o[:, 5]
            return torch.stack((c * wx + s * wy, 5.0 * torch.atan2(c * wy - s * wx, c * wx + s * wy)), 1)


    net = Net()


    def wide(observation):
        return np.zeros((len(observation), 3))


    def nan(observation):
        return np.full((len(observation), 2), np.nan)


    def needs_gains(kp, ki):
        return PD(kp)


    NOT_CALLABLE = 3
''')

SMALL = ["--scenarios", "random", "--episodes", "3", "--difficulties", "1", "--json-only", "--no-progress"]


@pytest.fixture
def user_file(tmp_path):
    """The user's agents, in a folder outside the package."""
    folder = tmp_path / "lab"
    folder.mkdir()
    path = folder / "my_agents.py"
    path.write_text(USER_AGENTS)
    return path


def without_timing(rows):
    return [{key: value for key, value in row.items() if key != "compute_time_us"} for row in rows]


def test_a_class_an_instance_a_function_and_a_torch_module_are_ranked_beside_fsmc_and_equal_the_python_api(user_file, tmp_path):
    specs = {"pd": "PD", "stiff": "stiff", "fn": "policy", "net": "net"}
    argv = ["bench", *[f"--agent={name}={user_file}:{attr}" for name, attr in specs.items()], "--agents", "fsmc", *SMALL,
            "--out", str(tmp_path / "out")]  # fmt: skip
    assert main(argv) == 0
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert [entry["agent"] for entry in results["ranking"]["random"]][0] == "fsmc"  # FSMC tracks best
    assert {entry["agent"] for entry in results["ranking"]["random"]} == {"fsmc", *specs}
    assert results["settings"]["user_agents"] == {name: f"{user_file}:{attr}" for name, attr in specs.items()}
    for name, attr in specs.items():
        target = agent_spec.load_target(f"{user_file}:{attr}")  # the object itself, handed to the Python API
        document = wmr_bench.evaluate(target, scenario="random", episodes=3, name=name)
        cli_rows = [row for row in results["episodes"] if row["agent"] == name]
        assert without_timing(document["episodes"]) == without_timing(cli_rows), name  # bit for bit
        assert [row["seed"] for row in cli_rows] == [100_000, 100_001, 100_002]
        entry = document["ranking"]["random"][0]
        joint = next(e for e in results["ranking"]["random"] if e["agent"] == name)
        assert entry["iae_mean"] == joint["iae_mean"] and entry["iae_ci_low"] == joint["iae_ci_low"]
    distinct = {entry["iae_mean"] for entry in results["ranking"]["random"]}
    assert len(distinct) == 5  # five different laws, not one agent five times


def test_run_bench_takes_agent_objects_by_name_and_refuses_an_object_among_names(user_file, tmp_path):
    pd = agent_spec.load_target(f"{user_file}:PD")()
    settings = BenchSettings(agents=["fsmc"], user_agents={"pd": pd}, scenarios=["paper"], out=tmp_path / "a", progress=False)
    results = wmr_bench.bench.run_bench(settings)
    assert [entry["agent"] for entry in results["ranking"]["paper"]] == ["fsmc", "pd"]
    assert results["settings"]["user_agents"] == {"pd": f"{type(pd).__module__}:PD object"}
    assert BenchSettings(agents={"pd": pd}, out=None).agents == ["pd"]
    with pytest.raises(UsageError, match=r"user_agents=\{'mine': PD\(...\)\}"):
        BenchSettings(agents=[pd], out=None)
    with pytest.raises(UsageError, match=r"models\['pd'\] must be stored model directories.*user_agents=\{'pd': PD\(...\)\}"):
        BenchSettings(models={"pd": pd}, out=None)


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("nosuch_module_xyz:PD", ["no module 'nosuch_module_xyz'"]),
        ("{file}:PDD", ["has no attribute 'PDD'", "did you mean 'PD'"]),
        ("{folder}/absent.py:PD", ["no file", "absent.py"]),
        ("{file}:NOT_CALLABLE", ["'x'", "int object is neither"]),
        ("{file}:wide", ["'x'", "shape (2, 3)", "(2, 2)"]),
        ("{file}:nan", ["'x'", "NaN"]),
        ("{file}:needs_gains", ["'x'", "needs kp, ki"]),
    ],
)
def test_a_bad_spec_is_refused_before_any_episode_with_one_line(spec, words, user_file, tmp_path, monkeypatch, capsys):
    def no_episodes(*args, **kwargs):
        raise AssertionError("an episode ran")

    monkeypatch.setattr("wmr_bench.bench.run_episodes", no_episodes)
    spec = spec.format(file=user_file, folder=user_file.parent)
    assert main(["bench", "--agent", f"x={spec}", *SMALL, "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1, error
    for word in words:
        assert word in error, error
    assert not (tmp_path / "out").exists()


def test_agent_is_not_read_as_an_abbreviation_of_agents(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["bench", "--agent", "fsmc"])
    assert stop.value.code == 2 and "expected NAME=module:attr" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["bench", "--agen", "fsmc"])
    assert "unrecognized arguments: --agen" in capsys.readouterr().err


def test_a_misspelled_agent_or_scenario_gets_a_did_you_mean(tmp_path, capsys):
    assert main(["bench", "--agents", "fsmcc", "--out", str(tmp_path / "a")]) == 2
    assert "did you mean 'fsmc'?" in capsys.readouterr().err
    assert main(["bench", "--scenarios", "rnadom", "--out", str(tmp_path / "a")]) == 2
    assert "did you mean 'random'?" in capsys.readouterr().err


def test_a_name_given_twice_or_taken_is_refused(user_file, tmp_path, capsys):
    assert main(["bench", "--agent", f"a={user_file}:PD", "--agent", f"a={user_file}:net", "--out", str(tmp_path / "a")]) == 2
    assert "given twice" in capsys.readouterr().err
    assert main(["bench", "--agent", f"fsmc={user_file}:PD", "--out", str(tmp_path / "a")]) == 2
    assert "'fsmc' is already an agent's name" in capsys.readouterr().err


def test_a_plain_function_and_a_torch_module_are_wrapped_as_predictors():
    import torch

    observation = agent_spec.probe_observations("WMRSlip-v0")
    doubled = agent_spec.adapt(lambda o: np.stack((o[:, 0], 2 * o[:, 1]), axis=1), None, 0.01, "t")
    action, state = doubled.predict(observation)
    assert action.dtype == np.float32 and state is None and np.allclose(action[:, 1], 2 * observation[:, 1], rtol=1e-6)
    assert doubled.predict(observation[0])[0].shape == (2,)
    module = torch.nn.Linear(16, 2)
    wrapped = agent_spec.adapt(module, None, 0.01, "t")
    with torch.no_grad():
        expected = module(torch.as_tensor(observation, dtype=torch.float32)).numpy()
    assert np.array_equal(wrapped.predict(observation)[0], expected) and not module.training


def test_a_factory_gets_env_and_dt_when_it_takes_them():
    seen = {}

    def make(env, dt=0.5):
        seen.update(env=env, dt=dt)
        return lambda o: np.zeros((len(o), 2))

    agent = agent_spec.adapt(make, "the env", 0.01, "t")
    assert seen == {"env": "the env", "dt": 0.01} and agent.predict(np.zeros((3, 16)))[0].shape == (3, 2)


def plugin(tmp_path: Path) -> dict:
    """A tiny installed plug-in: a package and its dist-info with an entry point, on PYTHONPATH only."""
    site = tmp_path / "site"
    (site / "labagents").mkdir(parents=True)
    (site / "labagents" / "__init__.py").write_text(USER_AGENTS)
    info = site / "labagents-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: labagents\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[wmr_gym.agents]\nlab-pd = labagents:PD\nfsmc = labagents:PD\n")
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])}


def test_an_installed_plug_in_is_listed_with_its_source_and_ranked_by_name(tmp_path):
    environment = plugin(tmp_path)
    wmr = [sys.executable, "-c", "import sys; from wmr_cli.wmr import main; sys.exit(main())"]
    listed = subprocess.run([*wmr, "bench", "--list-agents"], capture_output=True, text=True, env=environment, check=True).stdout
    lines = {re.split(r"\s{2,}", line)[0]: line for line in listed.splitlines()}
    assert "entry point wmr_gym.agents of labagents (labagents:PD)" in lines["lab-pd"]
    assert "built in" in lines["fsmc"] and "labagents" in lines["fsmc [shadowed]"]  # a plug-in cannot replace a shipped agent
    assert "tuned-gains file" in lines["fsmc-tuned"]
    out = tmp_path / "out"
    subprocess.run([*wmr, "bench", "--agents", "lab-pd,fsmc", *SMALL, "--out", str(out)], capture_output=True, text=True,
                   env=environment, check=True)  # fmt: skip
    ranked = [entry["agent"] for entry in json.loads((out / "results.json").read_text())["ranking"]["random"]]
    assert ranked == ["fsmc", "lab-pd"]


def test_an_sb3_model_trained_on_the_normalized_box_is_ranked_as_it_acts_there_and_another_box_is_refused(tmp_path, capsys):
    """A PPO model of an ``action_scale="normalized"`` env outputs a in [-1, 1]^2: ranked through the bench, its episode
    is the one it drives in that env itself (its actions mapped as the env maps them), not [-1, 1] read as m/s and
    rad/s. A model of any other box is refused in one line before any episode."""
    import gymnasium
    from gymnasium import spaces
    from stable_baselines3 import PPO

    from wmr_gym.metrics import hold_to_horizon, integral_absolute_error
    from wmr_gym.scenarios import DEFAULT_MAX_EPISODE_STEPS

    env = gymnasium.make("WMRSlip-v0", action_scale="normalized")
    model = PPO("MlpPolicy", env, seed=0, device="cpu")
    obs, info = env.reset(seed=100000)
    errors, done = [info["position_error"]], False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        errors.append(info["position_error"])
        done = terminated or truncated
    held = hold_to_horizon(np.array(errors), DEFAULT_MAX_EPISODE_STEPS)  # eq. 42 with the divergence rule
    iae = integral_absolute_error(held, env.unwrapped.config.dt).sum()
    ranked = wmr_bench.evaluate(model, episodes=1, name="normalized")["episodes"][0]
    assert "mapped to (v, omega)" in capsys.readouterr().err
    assert math.isclose(ranked["iae"], iae, rel_tol=1e-6), (ranked["iae"], iae)
    model.action_space = spaces.Box(-2.0, 2.0, shape=(2,), dtype=np.float32)
    with pytest.raises(UsageError, match=r"action_space \[-2, 2\] x \[-2, 2\] is neither the env's") as refused:
        wmr_bench.evaluate(model, episodes=1, name="other")
    assert "\n" not in str(refused.value)
