"""wmr snapshot-ensemble: one run's newest checkpoints as one agent whose action is their mean, stored as data (the
acting weights only), refusing what is not one run's checkpoints, and leaving a user's files alone."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from test_off_policy import easy_conf

from wmr_cli.wmr import main as wmr_main
from wmr_train.agent import LearnedAgent
from wmr_train.card import ModelFileError
from wmr_train.cli import main as train_main
from wmr_train.model_store import SNAPSHOTS, read_model, rewrite_card, run_checkpoints


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    """A short TD3 run on the easy task with checkpoints at 400, 800 and 1200 steps."""
    folder = tmp_path_factory.mktemp("snapshots")
    conf = easy_conf("td3", folder)
    out = folder / "run"
    argv = ["--algo", "td3", "--conf-file", str(conf), "--total-steps", "1200", "--checkpoint-freq", "400", "--eval-freq", "0",
            "--no-progress-bar", "--out", str(out)]  # fmt: skip
    assert train_main(argv) == 0
    assert [steps for steps, _ in run_checkpoints(out)] == [400, 800, 1200]
    return out


def observations(n: int = 64) -> np.ndarray:
    """Observations of the easy task's robots at random states (WMRSlip-v0's layout)."""
    import gymnasium as gym

    env = gym.make("WMRSlip-v0", scenario="random")
    rng = np.random.default_rng(0)
    rows = []
    for seed in range(n):
        observation, _ = env.reset(seed=seed)
        for _ in range(int(rng.integers(0, 30))):
            observation, *_ = env.step(env.action_space.sample())
        rows.append(observation)
    return np.array(rows)


def assert_equal_to_round_off(actual: np.ndarray, desired: np.ndarray) -> None:
    """Equal to float32 round-off at the actions' scale: a sum taken in another order (a batched pass, another CPU's
    vector width) moves a small action by a few ulps of the largest one, here about 1e-7 of 30 rad/s."""
    np.testing.assert_allclose(actual, desired, rtol=1e-5, atol=1e-6 * float(np.abs(desired).max()))


def test_the_ensembles_action_is_its_members_mean_and_it_stores_their_actors_alone(run: Path, tmp_path: Path) -> None:
    out = tmp_path / "ensemble"
    assert wmr_main(["snapshot-ensemble", str(run), str(out), "--members", "3"]) == 0
    stored = read_model(out)
    assert stored.card["snapshots"]["steps"] == [400, 800] and stored.card["snapshots"]["newest_steps"] == 1200
    members = torch.load(out / SNAPSHOTS, weights_only=True)
    assert len(members) == 2 and all(key.startswith("actor.") for member in members for key in member)
    batch = observations()
    ensemble = LearnedAgent(out)
    single = [LearnedAgent(path) for _, path in run_checkpoints(run)]
    actions = np.stack([agent.predict(batch)[0] for agent in single])
    assert not np.allclose(actions[0], actions[2], atol=1e-3)  # the members differ, so the mean is a real test
    assert_equal_to_round_off(ensemble.predict(batch)[0], actions.mean(axis=0))
    assert_equal_to_round_off(ensemble.predict(batch[0])[0], actions.mean(axis=0)[0])
    from wmr_bench.shipping import from_scratch

    assert from_scratch(stored.card).endswith("it acts by the mean action of its run's 3 newest checkpoints (a snapshot ensemble, "
                                              "wmr snapshot-ensemble)")  # what a shipped card says of it
    with pytest.raises(ValueError, match="deterministically only"):
        ensemble.predict(batch, deterministic=False)
    two = tmp_path / "two"
    assert wmr_main(["snapshot-ensemble", str(run), str(two), "--members", "2"]) == 0  # the two newest
    assert_equal_to_round_off(LearnedAgent(two).predict(batch)[0], actions[1:].mean(axis=0))


@pytest.mark.parametrize("model", ["td3-run", "shipped-tqc"])
def test_the_members_batched_pass_is_their_loop(run: Path, tmp_path: Path, model: str) -> None:
    """The ensemble's one batched pass over its members (TD3's actor here, the shipped TQC's squashed Gaussian) gives
    what the loop over the members' own policies gives, to float32 round-off."""
    from wmr_train.agent import TQC_MODEL, actor_layers

    if model == "td3-run":
        path = tmp_path / "ensemble"
        assert wmr_main(["snapshot-ensemble", str(run), str(path), "--members", "3"]) == 0
    else:
        path = TQC_MODEL
    agent = LearnedAgent(path)
    assert agent._ensemble is not None and agent._stacked is not None
    batch = observations()
    batched = agent.predict(batch)[0]
    agent._stacked = None  # each member's statistics in turn: the same numbers, bit for bit
    np.testing.assert_array_equal(agent.predict(batch)[0], batched)
    agent._ensemble = None  # the loop over the members
    assert_equal_to_round_off(batched, agent.predict(batch)[0])
    assert actor_layers(LearnedAgent().policy) is None  # PPO's policy has no off-policy actor: the loop serves it


def test_members_statistics_stack_only_where_they_normalize_alike() -> None:
    """Normalization.stacked gives every member's normalized batch at once, as each member's own; members that do not
    all normalize their observations with one clip and epsilon are not stacked."""
    from dataclasses import replace

    from wmr_train.agent import TQC_MODEL
    from wmr_train.model_store import Normalization

    members = [statistics for _, statistics, _ in LearnedAgent(TQC_MODEL).snapshots[:3]]
    batch = np.random.default_rng(1).normal(size=(5, members[0].obs_mean.size)).astype(np.float32)
    stacked = Normalization.stacked(members)
    np.testing.assert_array_equal(stacked.normalize(batch), np.stack([member.normalize(batch) for member in members]))
    assert not np.array_equal(members[0].normalize(batch), members[1].normalize(batch))  # the members' statistics differ
    for odd in (None, replace(members[0], norm_obs=False), replace(members[0], clip_obs=5.0), replace(members[0], epsilon=1e-4)):
        assert Normalization.stacked([*members, odd]) is None
    assert Normalization.stacked([]) is None


@pytest.mark.parametrize(("members", "message"), [("1", "--members must be an integer of at least 2"),
                                                  ("4", "--members 4: RUN .* holds 3 checkpoints")])  # fmt: skip
def test_a_bad_member_count_is_refused_in_one_line_naming_it(run: Path, tmp_path: Path, capsys, members: str, message: str) -> None:
    import re

    assert wmr_main(["snapshot-ensemble", str(run), str(tmp_path / "out"), "--members", members]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and re.search(message, error[0]), error
    assert not (tmp_path / "out").exists()


def test_a_checkpoint_of_another_run_or_a_users_folder_is_refused(run: Path, tmp_path: Path, capsys) -> None:
    mixed = tmp_path / "mixed"
    shutil.copytree(run / "checkpoints", mixed / "checkpoints")
    other = read_model(mixed / "checkpoints" / "td3_400_steps")
    rewrite_card(other, seed=other.card["seed"] + 1)  # a checkpoint of another training seed, sealed as a model
    assert wmr_main(["snapshot-ensemble", str(mixed), str(tmp_path / "out"), "--members", "3"]) == 2
    assert "card field 'seed' differs" in capsys.readouterr().err
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("my notes")
    assert wmr_main(["snapshot-ensemble", str(run), str(mine), "--members", "2"]) == 2
    assert "not a model directory" in capsys.readouterr().err and (mine / "notes.txt").read_text() == "my notes"
    assert wmr_main(["snapshot-ensemble", str(tmp_path / "nothing"), str(tmp_path / "out"), "--members", "2"]) == 2
    assert "holds 0 checkpoints" in capsys.readouterr().err


def test_a_card_whose_snapshots_do_not_match_its_files_is_refused(run: Path, tmp_path: Path) -> None:
    out = tmp_path / "ensemble"
    assert wmr_main(["snapshot-ensemble", str(run), str(out), "--members", "3"]) == 0
    stored = read_model(out)
    rewrite_card(stored, snapshots={**stored.card["snapshots"], "steps": [800]})  # one step named, two members stored
    with pytest.raises(ModelFileError, match="as many members"):
        LearnedAgent(out)
    rewrite_card(read_model(out), snapshots=[400, 800])
    with pytest.raises(ModelFileError, match="card field 'snapshots' must hold"):
        LearnedAgent(out)
    card = json.loads((out / "card.json").read_text())
    assert card["snapshots"] == [400, 800]


def test_an_ensemble_is_refused_where_one_policy_is_needed(run: Path, tmp_path: Path, capsys) -> None:
    """Resumed, exported to SB3: either would take its newest member alone, so both are refused, naming why."""
    from wmr_train.sb3_export import load_for_sb3

    out = tmp_path / "ensemble"
    assert wmr_main(["snapshot-ensemble", str(run), str(out), "--members", "2"]) == 0
    with pytest.raises(ModelFileError, match="is a snapshot ensemble .* cannot be exported to SB3"):
        load_for_sb3(out)
    argv = ["--algo", "td3", "--conf-file", str(easy_conf("td3", tmp_path)), "--total-steps", "2400", "--resume", str(out),
            "--checkpoint-freq", "0", "--eval-freq", "0", "--no-progress-bar", "--out", str(tmp_path / "resumed")]  # fmt: skip
    assert train_main(argv) == 2
    assert "is a snapshot ensemble (policies acting by their mean action): it cannot be resumed" in capsys.readouterr().err
