"""wmr train --seeds (wmr_bench.seeds): seed lists, each seed's own command and run directory, resume. Serial engine here;
the same through Ray on a two-node cluster is in tests/test_ray_cluster.py."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from wmr_bench.seeds import SUMMARY, parse_seeds, seed_argv, seed_state
from wmr_cli.wmr import main as wmr
from wmr_train.model_store import CARD, read_model


def main(argv: list[str]) -> int:
    """``wmr train ARGV``: the command passes the multi-seed runner to wmr_train.cli."""
    return wmr(["train", *argv])


TINY = ["--total-steps", "512", "--n-envs", "4", "--eval-freq", "0", "--checkpoint-freq", "256", "--no-progress-bar"]


def test_seed_lists_and_ranges():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("3, 0-1,3") == [3, 0, 1]
    for bad in ("", "a", "4-2", "-1", "1.5"):
        with pytest.raises(ValueError, match="--seeds"):
            parse_seeds(bad)


def test_each_seed_gets_the_single_seed_command_with_its_own_run_directory():
    argv = ["--seeds", "0-1", "--total-steps", "9", "--out", "runs/x", "--ray-address=h:1", "--serial", "--seed", "5", "--resume", "r"]
    assert seed_argv(argv, 1, Path("runs/x")) == ["--total-steps", "9", "--seed", "1", "--out", "runs/x/seed_1"]


def test_a_seed_killed_after_its_last_checkpoint_resumes_from_the_one_before(tmp_path):
    """Killed between its checkpoint at the total steps (and its last model) and its selected model, a seed has no step
    left to train there, which --resume refuses: it resumes from the newest checkpoint short of the total."""
    run = tmp_path / "seed_0"
    for folder, steps in (("checkpoints/ppo_256_steps", 256), ("checkpoints/ppo_512_steps", 512), ("last_model", 512)):
        (run / folder).mkdir(parents=True)
        (run / folder / CARD).write_text(json.dumps({"model_steps": steps}))
    assert seed_state(run, 512) == ("checkpoint", run / "checkpoints" / "ppo_256_steps")
    assert seed_state(run, 1024) == ("checkpoint", run / "checkpoints" / "ppo_512_steps")
    assert seed_state(run, 256) == ("new", None)


def test_two_seeds_train_apart_and_a_resumed_run_skips_the_finished_one(tmp_path, capsys):
    out = tmp_path / "seeds"
    assert main(["--seeds", "0-1", "--serial", "--out", str(out), *TINY]) == 0
    cards = {seed: read_model(out / f"seed_{seed}" / "ppo").card for seed in (0, 1)}
    assert [cards[s]["seed"] for s in (0, 1)] == [0, 1]
    assert cards[1]["command"] == f"wmr train --total-steps 512 --n-envs 4 --eval-freq 0 --checkpoint-freq 256 --no-progress-bar " \
                                  f"--seed 1 --out {out / 'seed_1'}"  # fmt: skip
    assert read_model(out / "seed_0" / "ppo").tensors("policy.pt") is not None
    assert main(["--seeds", "0-1", "--serial", "--out", str(out), *TINY]) == 2  # an existing multi-seed run is not overwritten
    assert "pass --resume" in capsys.readouterr().err
    # seed 1 killed after its first checkpoint: no selected or last model, a checkpoint at 256 steps
    shutil.rmtree(out / "seed_1" / "ppo")
    shutil.rmtree(out / "seed_1" / "last_model")
    shutil.rmtree(out / "seed_1" / "checkpoints" / "ppo_512_steps")
    assert seed_state(out / "seed_0", 512) == ("done", None)
    assert seed_state(out / "seed_1", 512) == ("checkpoint", out / "seed_1" / "checkpoints" / "ppo_256_steps")
    finished = (out / "seed_0" / "ppo" / CARD).stat().st_mtime_ns
    assert main(["--seeds", "0-1", "--serial", "--resume", str(out), *TINY]) == 0
    assert (out / "seed_0" / "ppo" / CARD).stat().st_mtime_ns == finished  # not retrained
    resumed = read_model(out / "seed_1" / "ppo").card
    killed, segment = resumed["segments"]  # the killed segment is kept, up to its checkpoint, with its command
    assert (killed["from_step"], killed["to_step"], killed["interrupted"]) == (0, 256, True) and "--seed 1" in killed["command"]
    assert segment["from_step"] == 256 and segment["to_step"] >= 512  # continued from the checkpoint (whole rollouts)
    # a finished run trained on to more steps continues each seed from its latest model: a checkpoint, else last_model
    assert seed_state(out / "seed_0", 1024) == ("checkpoint", out / "seed_0" / "checkpoints" / "ppo_512_steps")
    shutil.rmtree(out / "seed_0" / "checkpoints")
    assert seed_state(out / "seed_0", 1024) == ("checkpoint", out / "seed_0" / "last_model")
    summary = json.loads((out / SUMMARY).read_text())
    assert {seed: run["state"] for seed, run in summary["runs"].items()} == {"0": "done", "1": "checkpoint"}
