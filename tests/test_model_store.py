"""Stored models: no code runs from a model file on any loading path; SB3 and rl-zoo3 models are
imported (trusted) and ranked; the shipped model is usable from plain SB3; its figures are unchanged."""

from __future__ import annotations

import base64
import io
import json
import pickle
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from cross_cpu import SHIPPED_PPO_PAPER_IAE, SHIPPED_PPO_RTOL, shipped_ppo_paper_iae

import wmr_gym
from wmr_baselines import make_agent
from wmr_cli.wmr import main as wmr
from wmr_train.agent import SHIPPED_MODEL, LearnedAgent
from wmr_train.card import ModelFileError
from wmr_train.model_store import CARD, read_model, sha256

ROOT = Path(__file__).resolve().parents[1]
CARD_DIGEST = "card.sha256"
"""The card's digest beside it (sha256sum format), written here as any tool would."""


def digest_line(card: Path) -> str:
    return f"{sha256(card)}  card.json\n"


class Payload:
    """Unpickling this runs code: it writes ``marker``. The audit's attack, made harmless."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (exec, (f"open({str(self.marker)!r}, 'w').write('code ran')",))


def write_card(model: Path, card: dict) -> None:
    """Write ``card`` and its digest, as an attacker who controls the whole directory can."""
    (model / CARD).write_text(json.dumps(card))
    (model / CARD_DIGEST).write_text(digest_line(model / CARD))


def status(call) -> int:
    try:
        return call()
    except SystemExit as exit_:
        return exit_.code if isinstance(exit_.code, int) else 1


@pytest.fixture
def marker(tmp_path: Path) -> Path:
    marker = tmp_path / "MARKER"
    pickle.loads(pickle.dumps(Payload(marker)))  # the payload is live: unpickled, it does write the marker
    assert marker.read_text() == "code ran"
    marker.unlink()
    return marker


def planted_directory(tmp_path: Path, marker: Path) -> Path:
    """A copy of the shipped model with a payload in every file a loader might read: a VecNormalize
    .pkl and an SB3 zip beside it, and policy.pt and optimizer.pt replaced by pickled payloads whose
    hashes the card is made to vouch for (an attacker controls the card too)."""
    import torch

    model = tmp_path / "planted"
    shutil.copytree(SHIPPED_MODEL, model)
    (model / "ppo_vecnormalize.pkl").write_bytes(pickle.dumps(Payload(marker)))
    (model / "vecnormalize.pkl").write_bytes(pickle.dumps(Payload(marker)))
    planted_zip(model / "ppo.zip", marker)
    for name in ("policy.pt", "optimizer.pt"):
        torch.save({"weights": Payload(marker)}, model / name)
    card = json.loads((model / CARD).read_text())
    card["files"] = {name: sha256(model / name) for name in card["files"]}
    write_card(model, card)
    return model


def planted_zip(path: Path, marker: Path) -> Path:
    """An SB3-shaped zip whose ``data`` holds a cloudpickled payload, and a payload .pth."""
    data = {"observation_space": {":type:": "<class 'gymnasium.spaces.box.Box'>",
                                  ":serialized:": base64.b64encode(pickle.dumps(Payload(marker))).decode()}}  # fmt: skip
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("data", json.dumps(data))
        archive.writestr("policy.pth", pickle.dumps(Payload(marker)))
        archive.writestr("_stable_baselines3_version", "2.9.2")
    return path


def test_no_loading_path_runs_code_from_a_planted_model(tmp_path: Path, marker: Path, capsys) -> None:
    model = planted_directory(tmp_path, marker)
    zip_file = planted_zip(tmp_path / "model.zip", marker)
    pickle_file = tmp_path / "model_vecnormalize.pkl"
    pickle_file.write_bytes(pickle.dumps(Payload(marker)))
    with pytest.raises(ModelFileError, match="is not listed in the card's 'files'"):  # the pickles beside the model
        make_agent("ppo", model_path=model)
    bare = tmp_path / "bare"
    shutil.copytree(model, bare, ignore=shutil.ignore_patterns("*.pkl", "*.zip"))
    with pytest.raises(ModelFileError, match="not a plain tensor file"):  # the pickled tensor files
        make_agent("ppo", model_path=bare)
    for path in (zip_file, pickle_file):
        with pytest.raises(ModelFileError, match="wmr import-model"):
            make_agent("ppo", model_path=path)
    out = tmp_path / "out"
    for argv in (
        ["bench", "--model", f"x={model}", "--scenarios", "paper", "--no-progress", "--out", str(out)],
        ["bench", "--model", f"x={zip_file}", "--scenarios", "paper", "--no-progress", "--out", str(out)],
        ["train", "--resume", str(model), "--total-steps", "99999999", "--out", str(out), "--no-progress-bar"],
        ["train", "--resume", str(zip_file), "--total-steps", "99999999", "--out", str(out), "--no-progress-bar"],
        ["import-model", str(model), str(out / "imported")],
        ["import-model", str(bare), str(out / "imported")],
        ["import-model", str(zip_file), str(out / "imported")],
    ):
        assert status(lambda argv=argv: wmr(argv)) == 2, argv
        error = capsys.readouterr().err
        assert "error" in error and not marker.exists(), (argv, error)
    assert "--trusted" in error  # import-model says which flag reads pickles, and what it risks
    assert not marker.exists() and not (out / "imported").exists()


def test_a_card_naming_code_outside_the_libraries_is_refused(tmp_path: Path) -> None:
    model = tmp_path / "m"
    shutil.copytree(SHIPPED_MODEL, model)
    card = json.loads((model / CARD).read_text())
    for field, value in (("class", "builtins.eval"), ("class", "os.system"), ("activation_fn", {"class": "subprocess.Popen"})):
        edited = json.loads(json.dumps(card))
        (edited["policy"] if field == "class" else edited["policy"]["arguments"])[field] = value
        write_card(model, edited)
        with pytest.raises(ModelFileError, match="is not one of the classes wmr-gym writes"):
            LearnedAgent(model)
    edited = {**card, "algorithm": "Pickled"}
    write_card(model, edited)
    with pytest.raises(ModelFileError, match="algorithm 'Pickled' is not one of"):
        LearnedAgent(model)
    edited = {**card, "files": {**card["files"], "../escape.pt": "0" * 64}}
    write_card(model, edited)
    with pytest.raises(ModelFileError, match="unexpected file"):
        LearnedAgent(model)


@pytest.mark.regression
def test_the_converted_shipped_model_scores_as_before_the_conversion() -> None:
    assert shipped_ppo_paper_iae() == pytest.approx(SHIPPED_PPO_PAPER_IAE, rel=SHIPPED_PPO_RTOL)
    card = read_model(SHIPPED_MODEL).card
    assert card["imported"]["files"]["train/models/ppo.zip"] == "9fe4d248523c28ba72b6ca8092e03514f184dc7f135bcf7c6720dff0e4c98b66"
    assert card["command"] == "wmr train --seed 0 --out runs/ppo-shipped --no-progress-bar"  # how to rebuild it


def test_plain_sb3_evaluation_through_the_documented_route_matches_the_agent() -> None:
    from stable_baselines3.common.evaluation import evaluate_policy

    from wmr_train.sb3_export import load_for_sb3

    model, venv = load_for_sb3(SHIPPED_MODEL, n_envs=2, seed=100_000)
    returns, lengths = evaluate_policy(model, venv, n_eval_episodes=2, return_episode_rewards=True)
    agent = make_agent("ppo")
    expected = []
    for seed in (100_000, 100_001):
        env = gym.make(wmr_gym.ENV_ID, **read_model(SHIPPED_MODEL).card["env_kwargs"])
        observation, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            observation, reward, terminated, truncated, _ = env.step(agent.predict(observation)[0])
            total, done = total + reward, terminated or truncated
        expected.append(total)
    assert lengths == [1000, 1000]
    assert sorted(returns) == pytest.approx(sorted(expected), rel=1e-5)
    assert min(returns) > 900  # the policy tracks (the zip alone on a bare env scored 63)


@pytest.mark.parametrize("algo", ["SAC", "TD3", "A2C", "RecurrentPPO", "TQC"])
def test_plain_sb3_models_of_any_algorithm_are_imported_and_act_as_they_did(tmp_path: Path, algo: str) -> None:
    import importlib

    module = "sb3_contrib" if algo in ("RecurrentPPO", "TQC") else "stable_baselines3"
    algorithm = getattr(pytest.importorskip(module), algo)
    env = gym.make(wmr_gym.ENV_ID)
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)  # small networks: one thread is fastest on a shared machine
    small = {"net_arch": [16, 16], **({"lstm_hidden_size": 8} if algo == "RecurrentPPO" else {})}
    on_policy = {"n_steps": 32, "batch_size": 32} if algo in ("A2C", "RecurrentPPO") else {"learning_starts": 48, "batch_size": 16}
    if algo == "A2C":
        on_policy.pop("batch_size")
    policy = "MlpLstmPolicy" if algo == "RecurrentPPO" else "MlpPolicy"
    model = algorithm(policy, env, seed=0, device="cpu", policy_kwargs=small, **on_policy)
    model.learn(64)
    model.save(tmp_path / "model.zip")
    out = tmp_path / "stored"
    assert wmr(["import-model", str(tmp_path / "model.zip"), str(out), "--trusted"]) == 2  # which algorithm? it must be said
    assert wmr(["import-model", str(tmp_path / "model.zip"), str(out), "--trusted", "--algo", algo]) == 0
    stored = read_model(out)
    assert stored.card["algorithm"] == algo and stored.card["action_map"] == {"kind": "identity"}
    assert stored.normalization() is None and stored.card["num_timesteps"] == model.num_timesteps
    agent = LearnedAgent(out, name=algo.lower())
    observations = np.stack([env.reset(seed=s)[0] for s in range(3)])
    state, start = None, np.ones(3, dtype=bool)
    expected_state = None
    for _ in range(3):  # a recurrent policy's state is carried through
        expected, expected_state = model.predict(observations, state=expected_state, episode_start=start, deterministic=True)
        action, state = agent.predict(observations, state=state, episode_start=start)
        assert np.allclose(action, expected, atol=1e-6)
        start = np.zeros(3, dtype=bool)
    assert importlib.import_module("wmr_train.model_store").ALGORITHMS[algo].startswith(module)


def test_an_imported_sac_model_is_ranked_by_the_benchmark(tmp_path: Path) -> None:
    from stable_baselines3 import SAC

    model = SAC("MlpPolicy", gym.make(wmr_gym.ENV_ID), learning_starts=100, seed=0, policy_kwargs={"net_arch": [32, 32]}, device="cpu")
    model.learn(300)
    model.save(tmp_path / "sac.zip")
    assert wmr(["import-model", str(tmp_path / "sac.zip"), str(tmp_path / "sac"), "--trusted", "--algo", "SAC"]) == 0
    ranked = _bench(tmp_path, f"sac={tmp_path / 'sac'}")
    assert {row["agent"] for row in ranked} == {"fsmc", "sac"}


def test_an_rl_zoo3_run_from_our_yaml_is_imported_and_ranked(tmp_path: Path) -> None:
    pytest.importorskip("rl_zoo3")
    conf = tmp_path / "tiny.yml"
    entry = {"n_envs": 4, "n_timesteps": 1024, "policy": "MlpPolicy", "normalize": "dict(norm_obs=True, norm_reward=True)",
             "env_wrapper": [{"wmr_train.action_scaling.RescaledAction": {"max_speed": 3.0, "max_turn_rate": 20.0}},
                             {"wmr_train.shaping.SurvivalBonus": {"bonus": 1.0}}],
             "env_kwargs": {"max_position_error": 5.0}, "n_steps": 64, "batch_size": 128}  # fmt: skip
    conf.write_text(json.dumps({"WMRSlip-v0": entry}))  # JSON is YAML
    command = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "WMRSlip-v0", "--gym-packages", "wmr_gym",
               "--conf-file", str(conf), "-f", str(tmp_path / "logs"), "--eval-freq", "-1", "--seed", "5", "--device", "cpu"]  # fmt: skip
    subprocess.run(command, check=True, cwd=ROOT, capture_output=True, timeout=300)
    (run,) = (tmp_path / "logs" / "ppo").iterdir()
    out = tmp_path / "zoo"
    assert wmr(["import-model", str(run), str(out), "--trusted"]) == 0
    stored = read_model(out)
    assert stored.card["algorithm"] == "PPO" and stored.card["trained_by"] == "rl-zoo3" and stored.card["seed"] == 5
    assert stored.card["action_map"] == {"kind": "rescale", "scale": [3.0, 20.0]}
    assert stored.card["env_kwargs"] == {"max_position_error": 5.0} and stored.normalization() is not None
    ranked = _bench(tmp_path, f"zoo={out}")
    assert {row["agent"] for row in ranked} == {"fsmc", "zoo"}


def _bench(tmp_path: Path, model: str) -> list[dict]:
    out = tmp_path / "bench"
    argv = ["bench", "--agents", "fsmc", "--model", model, "--scenarios", "paper", "--json-only", "--no-progress", "--out", str(out)]
    assert wmr(argv) == 0
    results = json.loads((out / "results.json").read_text())
    assert all(np.isfinite(row["iae"]) for row in results["episodes"])
    return results["ranking"]["paper"]


def test_interrupted_saves_leave_the_previous_model_whole(tmp_path: Path) -> None:
    from wmr_files.atomic import replace_directory_atomically

    target = tmp_path / "model"
    shutil.copytree(SHIPPED_MODEL, target)
    before = {p.name: p.read_bytes() for p in target.iterdir()}

    def half_then_interrupted(temporary: Path) -> None:
        (temporary / "policy.pt").write_bytes(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        replace_directory_atomically(target, half_then_interrupted)
    assert {p.name: p.read_bytes() for p in target.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]  # no temporary left behind
    replace_directory_atomically(target, lambda temporary: (temporary / "x").write_text("new"))
    assert [p.name for p in target.iterdir()] == ["x"] and sorted(p.name for p in tmp_path.iterdir()) == ["model"]


def test_the_normalization_file_is_validated(tmp_path: Path) -> None:
    model = tmp_path / "m"
    shutil.copytree(SHIPPED_MODEL, model)
    statistics = json.loads((model / "normalization.json").read_text())
    statistics["obs_var"] = statistics["obs_var"][:3]
    (model / "normalization.json").write_text(json.dumps(statistics))
    card = json.loads((model / CARD).read_text())
    card["files"]["normalization.json"] = sha256(model / "normalization.json")
    write_card(model, card)
    with pytest.raises(ModelFileError, match="field obs_var must be a list of 16 numbers"):
        LearnedAgent(model)


def test_model_bytes_are_not_read_before_their_hash_is_checked(tmp_path: Path, monkeypatch) -> None:
    import torch

    model = tmp_path / "m"
    shutil.copytree(SHIPPED_MODEL, model)
    (model / "optimizer.pt").write_bytes(io.BytesIO(b"tampered").getvalue())
    loads = []
    monkeypatch.setattr(torch, "load", lambda *a, **k: loads.append(a))
    with pytest.raises(ModelFileError, match="optimizer.pt does not match the SHA-256"):
        LearnedAgent(model)
    assert loads == []


def test_a_zip_trained_on_the_normalized_env_imports_in_one_command_and_every_refusal_names_its_flag(tmp_path: Path, capsys) -> None:
    from stable_baselines3 import PPO

    from wmr_gym.actions import physical_action_space, to_physical

    env = gym.make(wmr_gym.ENV_ID, action_scale="normalized")
    model = PPO("MlpPolicy", env, seed=0, device="cpu", policy_kwargs={"net_arch": [8]}, n_steps=32, batch_size=32)
    model.save(tmp_path / "ppo.zip")
    out = tmp_path / "stored"
    base = ["import-model", str(tmp_path / "ppo.zip"), str(out), "--trusted", "--algo", "PPO"]
    assert wmr(base) == 2
    error = capsys.readouterr().err
    assert "--env-kwargs '{\"action_scale\": \"normalized\"}'" in error and "--action-scale" in error, error
    assert wmr([*base, "--env-kwargs", "{\"action_scale\": \"normalised\"}"]) == 2
    assert "--env-kwargs" in capsys.readouterr().err  # refused before the zip is read
    with pytest.raises(SystemExit):
        wmr([*base, "--env-kwargs", "action_scale=normalized"])
    assert "expected a JSON object" in capsys.readouterr().err
    assert wmr([*base, "--env-kwargs", "{\"action_scale\": \"normalized\"}"]) == 0
    scale = physical_action_space(wmr_gym.WMRConfig().geometry).high
    assert read_model(out).card["action_map"] == {"kind": "rescale", "scale": scale.tolist()}
    observations = np.stack([env.reset(seed=s)[0] for s in range(3)])
    expected = to_physical(model.predict(observations, deterministic=True)[0], scale.astype(np.float64))
    assert np.array_equal(LearnedAgent(out).predict(observations)[0], expected)  # what the normalized env applied


def test_hostile_zips_are_refused_in_one_line_before_sb3_opens_them(tmp_path: Path, capsys) -> None:
    """``wmr import-model --trusted`` checks the zip's directory before SB3 reads it: a path out of the archive, a
    symbolic link, a thousand entries, a zip bomb, a zip without SB3's members, and a file that is no zip are each
    refused with status 2 and one line (they gave KeyError tracebacks and read 4.5 GB before a MemoryError)."""
    import stat
    import zipfile

    from wmr_cli.wmr import main

    def archive(name, fill):
        path = tmp_path / f"{name}.zip"
        with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zipped:
            fill(zipped)
        return path

    def link(zipped):
        info = zipfile.ZipInfo("data")
        info.external_attr = (stat.S_IFLNK | 0o777) << 16
        zipped.writestr(info, "/etc/passwd")
        zipped.writestr("policy.pth", b"x")

    cases = {
        "traversal": archive("traversal", lambda z: [z.writestr(name, b"x") for name in ("../../escape", "data", "policy.pth")]),
        "symlink": archive("symlink", link),
        "entries": archive("entries", lambda z: [z.writestr(f"e{i}", b"") for i in range(1000)]),
        "bomb": archive("bomb", lambda z: (z.writestr("data", b"\0" * (50 << 20)), z.writestr("policy.pth", b"x"))),
        "members": archive("members", lambda z: z.writestr("something", b"x")),
    }  # fmt: skip
    (tmp_path / "text.zip").write_text("not a zip")
    cases["not a zip"] = tmp_path / "text.zip"
    said = {"traversal": "outside the archive", "symlink": "symbolic link", "entries": "1000 entries", "bomb": "zip bomb",
            "members": "lacks data, policy.pth", "not a zip": ""}  # fmt: skip
    for name, path in cases.items():
        assert main(["import-model", str(path), str(tmp_path / f"out-{name.replace(' ', '_')}"), "--trusted", "--algo", "PPO"]) == 2, name
        error = capsys.readouterr().err.strip()
        assert len(error.splitlines()) == 1 and said[name] in error and "Traceback" not in error, (name, error)
    assert not (tmp_path / "escape").exists() and not list(tmp_path.glob("out-*"))
