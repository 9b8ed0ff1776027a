"""Ray as the engine, on a two-node cluster (a head and a worker, both on 127.0.0.1) on this machine.

Network rule: Ray binds the machine's primary interface even when told 127.0.0.1, so these tests run
inside a private network namespace holding only loopback: ``test_in_a_loopback_only_namespace``
re-runs this module under ``unshare -n sh -c 'ip link set lo up; ...'`` (root, or an unprivileged
user namespace, is needed) with ``WMR_LOOPBACK_NAMESPACE=1``; there the cluster tests run, and
outside they are skipped. Nothing here can reach an address outside 127.0.0.0/8.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

INSIDE = os.environ.get("WMR_LOOPBACK_NAMESPACE") == "1"
WMR = [sys.executable, "-c", "import sys; from wmr_cli.wmr import main; sys.exit(main())"]


def test_in_a_loopback_only_namespace():
    """Runs the cluster tests below inside ``unshare -n`` (they skip themselves outside it)."""
    if INSIDE:
        pytest.skip("already inside the loopback-only namespace")
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        pytest.skip("needs unshare(1) and ip(8) to make a loopback-only network namespace")
    probe = subprocess.run(["unshare", "-n", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot make a network namespace here (unshare -n: {probe.stderr.decode().strip()}); run as root")
    command = f"ip link set lo up && WMR_LOOPBACK_NAMESPACE=1 exec {sys.executable} -m pytest -q -p no:cacheprovider {__file__}"
    run = subprocess.run(["unshare", "-n", "sh", "-c", command], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-4000:]
    assert " passed" in run.stdout and "skipped" in run.stdout  # the cluster tests passed; this wrapper skipped inside


inside = pytest.mark.skipif(not INSIDE, reason="runs inside the loopback-only namespace (test_in_a_loopback_only_namespace)")


@pytest.fixture(scope="module")
def cluster():
    from ray.cluster_utils import Cluster

    head = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    head.add_node(num_cpus=1)
    yield head.address
    head.shutdown()


def completed_trials(journal: Path, study: str = "iae") -> dict[int, tuple[float, str]]:
    """Trial number -> (value, completion time) of the study's completed trials in an Optuna journal."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    from optuna.trial import TrialState

    if not journal.exists():
        return {}
    try:
        loaded = optuna.load_study(study_name=study, storage=JournalStorage(JournalFileBackend(str(journal))))
    except KeyError:  # the study is not created yet
        return {}
    return {t.number: (t.value, str(t.datetime_complete)) for t in loaded.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))}


@inside
def test_the_cluster_has_two_nodes_on_loopback(cluster):
    import ray

    ray.init(address=cluster)
    try:
        nodes = [node for node in ray.nodes() if node["Alive"]]
        assert len(nodes) == 2 and {node["NodeManagerAddress"] for node in nodes} == {"127.0.0.1"}
    finally:
        ray.shutdown()


@inside
def test_a_killed_tuning_resumes_without_rerunning_finished_trials(cluster, tmp_path):
    trials = 40
    command = [*WMR, "tune", "fbtc", "--trials", str(trials), "--episodes", "2", "--out", str(tmp_path), "--ray-address", cluster]
    journal = tmp_path / "fbtc" / "study.journal"
    first = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240
    while len(completed_trials(journal)) < 3:
        assert first.poll() is None, first.communicate()
        assert time.monotonic() < deadline, "no trial finished in 240 s"
        time.sleep(0.05)
    first.kill()
    first.communicate()
    before = completed_trials(journal)
    assert 3 <= len(before) < trials, len(before)
    resumed = subprocess.run([*command, "--resume"], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    after = completed_trials(journal)
    assert len(after) == trials
    assert {number: after[number] for number in before} == before  # finished trials kept, not rerun
    card = json.loads((tmp_path / "fbtc" / "fbtc-tuned.json").read_text())["card"]
    assert card["trials_this_run"] == trials - len(before)
    assert card["budget"]["trials_completed"] == trials
    assert card["engine"]["engine"] == "ray" and card["engine"]["nodes"] == 2 and card["engine"]["cpus"] == 2


@inside
def test_two_seeds_train_on_the_cluster_and_a_resumed_run_does_not_retrain_them(cluster, tmp_path):
    out = tmp_path / "seeds"
    tiny = ["--total-steps", "512", "--n-envs", "4", "--eval-freq", "0", "--checkpoint-freq", "0", "--no-progress-bar"]
    trained = subprocess.run([*WMR, "train", "--seeds", "0-1", "--out", str(out), "--ray-address", cluster, *tiny],
                             capture_output=True, text=True, timeout=300)  # fmt: skip
    assert trained.returncode == 0, trained.stderr[-3000:]
    summary = json.loads((out / "seeds.json").read_text())
    assert summary["engine"]["nodes"] == 2 and [run["status"] for run in summary["runs"].values()] == [0, 0]
    cards = {seed: json.loads((out / f"seed_{seed}" / "ppo" / "card.json").read_text()) for seed in (0, 1)}
    assert [cards[seed]["seed"] for seed in (0, 1)] == [0, 1]
    resumed = subprocess.run([*WMR, "train", "--seeds", "0-1", "--resume", str(out), "--ray-address", cluster, *tiny],
                             capture_output=True, text=True, timeout=300)  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert resumed.stdout.count("already done") == 2
    assert {seed: json.loads((out / f"seed_{seed}" / "ppo" / "card.json").read_text()) for seed in (0, 1)} == cards


@inside
def test_bench_conditions_as_ray_tasks_give_the_episodes_of_the_in_process_run(cluster, tmp_path):
    common = ["bench", "--agents", "fsmc,fbtc", "--scenarios", "paper,random", "--episodes", "2", "--difficulties", "1,2",
              "--json-only", "--no-progress", "--no-tuned"]  # fmt: skip
    here = subprocess.run([*WMR, *common, "--out", str(tmp_path / "here")], capture_output=True, text=True, timeout=300)
    there = subprocess.run([*WMR, *common, "--out", str(tmp_path / "ray"), "--ray-address", cluster], capture_output=True, text=True,
                           timeout=300)  # fmt: skip
    assert here.returncode == 0 and there.returncode == 0, there.stderr[-3000:]
    rows = {where: json.loads((tmp_path / where / "results.json").read_text()) for where in ("here", "ray")}
    strip = ("compute_time_us",)
    assert [{k: v for k, v in row.items() if k not in strip} for row in rows["ray"]["episodes"]] == \
        [{k: v for k, v in row.items() if k not in strip} for row in rows["here"]["episodes"]]  # fmt: skip
    assert rows["ray"]["settings"]["engine"]["nodes"] == 2
