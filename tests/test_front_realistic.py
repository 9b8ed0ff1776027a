"""WMRSlipRealistic-v0's shipped fronts (wmr_bench/front_realistic.json): the bound on its real loop is below every agent
of the committed realistic result sets on the same held-out episodes, and ``wmr bench --env WMRSlipRealistic-v0`` ranks
with regret columns to that file's bound and mpc-predicted front (the default env keeps front.json)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from wmr_bench.bound_front import REGRET_TOLERANCE, bound_regret, supporting_iae
from wmr_bench.front import SHIPPED, SHIPPED_REALISTIC, front_protocol, read_front, shipped_front
from wmr_bench.regret import regret
from wmr_cli.wmr import main
from wmr_gym import REALISTIC_ENV_ID

ROOT = Path(__file__).resolve().parents[1]
REALISTIC_SETS = ("docs/results/realistic/results.json", "docs/results/realistic-tuned/held-out/results.json")
"""The committed realistic sets on the held-out episodes 100000..100099 (the ``fresh`` set is of other episodes)."""


@pytest.fixture(scope="module")
def shipped():
    document = read_front(SHIPPED_REALISTIC)  # its seal checked
    assert document is not None and shipped_front(REALISTIC_ENV_ID) == SHIPPED_REALISTIC and shipped_front() == SHIPPED
    return document


def test_the_shipped_realistic_front_is_of_the_realistic_envs_held_out_episodes_and_the_bound_never_above_a_warm_start(shipped):
    assert shipped["protocol"] == front_protocol(REALISTIC_ENV_ID) and shipped["seeds"] == [100000, 100099]
    assert shipped["privileged"]["bound"] and len(shipped["lambdas"]["bound"]) >= 2
    records = shipped["bound_episodes"]
    assert len(records) == 100 * len(shipped["lambdas"]["bound"])
    assert set(shipped["bound"]["warm_starts"]) >= {"stsmc-predicted", "bsmc-predicted", "stsmc-realistic-tuned", "fsmc-realistic-tuned"}
    assert all(record["j"] <= min(record["agents_j"].values()) for record in records)
    assert sum(record["failed_solves"] for record in records) == sum(e["failed_solves"] for e in shipped["fronts"]["bound"])
    if "realistic" in shipped["fronts"]:
        assert shipped["tracers"]["realistic"] == "mpc-predicted" and not shipped["privileged"]["realistic"]


@pytest.mark.parametrize("name", REALISTIC_SETS)
def test_every_agent_of_the_committed_realistic_runs_lies_at_or_above_the_realistic_bound(shipped, name):
    """The bound is a bound: every agent of the committed realistic sets (paper, ideal-loop and realistic tuned gains,
    the -predicted laws, PPO, the distilled and residual agents), most of them never a warm start, has regret_bound >= 1."""
    document = json.loads((ROOT / name).read_text())
    assert document["env_id"] == REALISTIC_ENV_ID and document["settings"]["seeds"][:1] == [100000]
    assert len(document["settings"]["seeds"]) == 100
    entries = document["ranking"]["random"]
    assert len(entries) >= 15
    bound = shipped["fronts"]["bound"]
    compared = 0
    for entry in entries:
        value = bound_regret(entry["iae_mean"], entry["p_avg_mean"], bound)
        if value is None:  # at so much effort no lambda's supporting line is above IAE 0: the bound says nothing there
            assert supporting_iae(bound, entry["p_avg_mean"]) <= 0.0, entry["agent"]
            continue
        compared += 1
        assert value >= 1.0, (entry["agent"], value)
    assert compared >= 0.8 * len(entries)


def test_wmr_bench_on_the_realistic_env_ranks_with_regrets_to_its_own_front(shipped, tmp_path, capsys):
    out = tmp_path / "res"
    argv = ["bench", "--env", REALISTIC_ENV_ID, "--agents", "stsmc-predicted", "--scenarios", "random", "--difficulties", "1",
            "--episodes", "2", "--no-progress", "--json-only", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    document = json.loads((out / "results.json").read_text())
    assert document["front"]["file"] == str(SHIPPED_REALISTIC) and document["front"]["protocol"]["env_id"] == REALISTIC_ENV_ID
    (entry,) = document["ranking"]["random"]
    bound = bound_regret(entry["iae_mean"], entry["p_avg_mean"], shipped["fronts"]["bound"])
    assert math.isclose(entry["regret_bound"], bound, rel_tol=1e-12) and entry["regret_bound"] >= 1.0 - REGRET_TOLERANCE
    if "realistic" in shipped["fronts"]:
        points = [(e["p_avg_mean"], e["iae_mean"]) for e in shipped["fronts"]["realistic"]]
        assert entry["regret_realistic"] == regret(entry["iae_mean"], entry["p_avg_mean"], points)
    capsys.readouterr()
    assert main([*argv[:-1], str(tmp_path / "other"), "--front", str(SHIPPED)]) == 2  # the default env's front: another protocol
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and "another protocol" in error and not (tmp_path / "other").exists()
