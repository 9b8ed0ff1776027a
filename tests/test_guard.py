"""Misbehaving agents (wmr_bench.guard): each one failing mid-run is reported with its reason, condition and step, and
every other agent's results are kept as a run without it gives them; the exit status says an agent failed; no process
outlives the command."""

from __future__ import annotations

import json
import os
import textwrap

import numpy as np
import pytest
from processes import running_with

from wmr_bench.guard import AgentFailed, checked_actions, guarded_predict
from wmr_cli.wmr import main

AGENTS = textwrap.dedent('''
    import os, sys, time
    import numpy as np

    class Bad:
        """Acts as a plain forward command, then misbehaves from its 5th call on (the probe's is the 1st)."""

        def __init__(self, how):
            self.how, self.calls = how, 0

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            self.calls += 1
            n = len(observation)
            good = np.tile([0.5, 0.0], (n, 1))
            if self.calls < 5:
                return good, None
            if self.how == "raise":
                raise KeyError("the map lost its key")
            if self.how == "nan":
                return np.full((n, 2), np.nan), None
            if self.how == "one_row":
                return good[:1], None
            if self.how == "strings":
                return good.astype(str), None
            if self.how == "complex":
                return good + 1j, None
            if self.how == "exit":
                sys.exit(3)
            if self.how == "sleep":
                time.sleep(600)
            if self.how == "fork":
                child = os.fork()
                if child == 0:
                    time.sleep(600)  # a child that stays unless it is ended
                with open(os.environ["WMR_GUARD_TEST_CHILDREN"], "a") as log:
                    log.write(f"{child}\\n")
            return good, None

    def make(how):
        return lambda: Bad(how)

    raise_ = make("raise"); nan = make("nan"); one_row = make("one_row"); strings = make("strings")
    complex_ = make("complex"); exit_ = make("exit"); sleep = make("sleep"); fork = make("fork")
''')
KINDS = {"raise_": "KeyError", "nan": "NaN", "one_row": "shape (1, 2)", "strings": "dtype <U", "complex_": "dtype complex",
         "exit_": "SystemExit", "sleep": "timeout of 1 s", "fork": "forked a process"}  # fmt: skip


@pytest.mark.parametrize("workers", [["--serial"], ["--num-cpus", "2"]])
def test_each_misbehaving_agent_fails_alone_and_the_others_results_are_kept(workers, tmp_path, capsys, monkeypatch):
    from processes import alive

    children = tmp_path / "children.txt"
    monkeypatch.setenv("WMR_GUARD_TEST_CHILDREN", str(children))
    agents = tmp_path / "bad.py"
    agents.write_text(AGENTS)
    small = ["--scenarios", "random", "--episodes", "3", "--difficulties", "1", "--no-progress", "--json-only", *workers]
    assert main(["bench", "--agents", "fsmc", *small, "--out", str(tmp_path / "alone")]) == 0
    specs = [argument for kind in KINDS for argument in ("--agent", f"{kind.strip('_')}={agents}:{kind}")]
    status = main(["bench", "--agents", "fsmc," + ",".join(kind.strip("_") for kind in KINDS), *specs, *small, "--agent-timeout", "1",
                   "--out", str(tmp_path / "with")])  # fmt: skip
    printed = capsys.readouterr().out
    assert status == 3
    results = json.loads((tmp_path / "with" / "results.json").read_text())
    failures = {f["agent"]: f for f in results["failures"]}
    assert set(failures) == {kind.strip("_") for kind in KINDS}
    for kind, said in KINDS.items():
        failure = failures[kind.strip("_")]
        assert said in failure["reason"] and failure["condition"] == "random" and failure["step"] == 4, failure
        assert f"agent {kind.strip('_')!r} failed on random at step 4" in printed
    alone = json.loads((tmp_path / "alone" / "results.json").read_text())
    strip = lambda rows: [{k: v for k, v in row.items() if k != "compute_time_us"} for row in rows]  # noqa: E731
    assert strip(results["episodes"]) == strip(alone["episodes"])  # fsmc's episodes, as a run without them gives
    assert [entry["agent"] for entry in results["ranking"]["random"]] == ["fsmc"]
    forked = [int(line) for line in children.read_text().split()]
    assert forked and not any(alive(pid) for pid in forked)  # the fork's child was killed
    assert not running_with(str(agents))


def test_an_agent_that_ends_its_worker_is_failed_alone_and_the_others_results_are_kept(tmp_path, capsys):
    """``os._exit`` in a forked worker breaks its pool: the conditions not yet back run again agent by agent, each in a
    worker of its own, and only the agent whose worker ends is failed."""
    agents = tmp_path / "ender.py"
    agents.write_text(textwrap.dedent("""
        import os
        import numpy as np

        class Ender:
            calls = 0

            def predict(self, observation, state=None, episode_start=None, deterministic=True):
                self.calls += 1
                if self.calls == 5:
                    os._exit(7)
                return np.tile([0.5, 0.0], (len(observation), 1)), None
    """))
    small = ["--scenarios", "random,nominal", "--episodes", "2", "--difficulties", "1", "--no-progress", "--json-only", "--num-cpus", "2"]
    assert main(["bench", "--agents", "fsmc,fbtc", *small, "--out", str(tmp_path / "alone")]) == 0
    assert main(["bench", "--agents", "fsmc,fbtc,ender", "--agent", f"ender={agents}:Ender", *small, "--out", str(tmp_path / "with")]) == 3
    results = json.loads((tmp_path / "with" / "results.json").read_text())
    assert {(f["agent"], f["condition"]) for f in results["failures"]} == {("ender", "random"), ("ender", "nominal")}
    assert all("process ended" in f["reason"] for f in results["failures"])
    alone = json.loads((tmp_path / "alone" / "results.json").read_text())
    strip = lambda rows: [{k: v for k, v in row.items() if k != "compute_time_us"} for row in rows]  # noqa: E731
    assert strip(results["episodes"]) == strip(alone["episodes"])


def test_the_checks_refuse_what_the_env_cannot_take_and_pass_what_it_can():
    live = np.array([True, False])
    good = np.array([[0.5, 0.0], [np.nan, 1.0]])  # a NaN on an ended robot's row is its next, ignored episode
    assert checked_actions((good, None), 2, live)[0].dtype == np.float64
    assert checked_actions((np.zeros((2, 2), dtype=np.int64), "state"), 2, live)[1] == "state"
    cases = (((np.zeros(2), None), "shape"), ((np.zeros((2, 2)) + 0j, None), "complex"), (np.zeros((2, 2)), r"not \(actions"),
             ((np.array([[None, 1.0], [1.0, 1.0]]), None), "dtype object"), ((np.full((2, 2), np.inf), None), "NaN or infinite"),
             (([["a", "b"], ["c", "d"]], None), "dtype <U"))  # fmt: skip
    for result, said in cases:
        with pytest.raises(AgentFailed, match=said):
            checked_actions(result, 2, live)


def test_a_call_that_swallows_exceptions_still_times_out_and_a_fast_one_is_untouched():
    import time

    class Stubborn:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            try:
                time.sleep(30)
            except Exception:  # an agent that catches everything cannot keep the run waiting
                time.sleep(30)
            return np.zeros((len(observation), 2)), None

    class Fast:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.ones((len(observation), 2)), None

    started = time.perf_counter()
    with pytest.raises(AgentFailed, match="timeout of 0.2 s"):
        guarded_predict(Stubborn(), np.zeros((1, 16)), None, np.ones(1, bool), np.ones(1, bool), timeout_s=0.2)
    assert time.perf_counter() - started < 5
    actions, _ = guarded_predict(Fast(), np.zeros((3, 16)), None, np.ones(3, bool), np.ones(3, bool), timeout_s=0.2)
    assert (actions == 1).all() and os.getpid() > 0
