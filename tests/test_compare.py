"""``wmr compare``: result files of one protocol merge into the ranking a joint run gives; a mismatch is refused naming the field."""

import json

import pytest

from wmr_bench.protocol import mismatch
from wmr_cli.wmr import main

LAW = '''
import numpy as np

def damped(observation):
    """Drive along the reference velocity corrected by the position error; turn toward it."""
    o = np.asarray(observation)
    wx, wy = o[:, 6] - 2.0 * o[:, 0], o[:, 7] - 2.0 * o[:, 1]
    c, s = o[:, 4], o[:, 5]
    return np.stack((c * wx + s * wy, 5.0 * np.arctan2(c * wy - s * wx, c * wx + s * wy)), axis=1)

def other(observation):
    return 0.5 * damped(observation)
'''

SMALL = ["--scenarios", "paper,random", "--episodes", "3", "--difficulties", "1", "--json-only", "--no-progress"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A: fsmc and the lab's law; B: fbtc and fsmc; joint: all three; C: A's agents on other seeds; all on the same seeds but C."""
    folder = tmp_path_factory.mktemp("compare")
    law = folder / "law.py"
    law.write_text(LAW)
    made = {}
    for key, agents, extra in (("a", ["--agents", "fsmc", "--agent", f"mine={law}:damped"], []), ("b", ["--agents", "fbtc,fsmc"], []),
                               ("joint", ["--agents", "fsmc,fbtc", "--agent", f"mine={law}:damped"], []),
                               ("c", ["--agents", "fbtc"], ["--seed", "7"]),
                               ("d", ["--agents", "fbtc", "--agent", f"mine={law}:other"], [])):  # fmt: skip
        assert main(["bench", *agents, *SMALL, *extra, "--out", str(folder / key)]) == 0
        made[key] = folder / key / "results.json"
    return made


def without_timing(ranking):
    return {condition: [{key: value for key, value in entry.items() if not key.startswith("compute_time_us")} for entry in entries]
            for condition, entries in ranking.items()}  # fmt: skip


def test_a_merge_of_two_runs_ranks_like_one_joint_run(runs, tmp_path, capsys):
    assert main(["compare", str(runs["a"]), str(runs["b"].parent), "--out", str(tmp_path / "merged")]) == 0
    merged = json.loads((tmp_path / "merged" / "results.json").read_text())
    joint = json.loads(runs["joint"].read_text())
    assert without_timing(merged["ranking"]) == without_timing(joint["ranking"])  # means, intervals, ranks, Pareto front
    assert sorted(merged["settings"]["agents"]) == ["fbtc", "fsmc", "mine"]  # fsmc, in both, kept once
    assert merged["protocol"] == joint["protocol"]
    assert [source["agents"] for source in merged["merged_from"]] == [["fsmc", "mine"], ["fbtc", "fsmc"]]
    printed = capsys.readouterr().out
    assert "== random" in printed and "mine" in printed and "Pareto" in printed
    assert (tmp_path / "merged" / "results.csv").is_file()


def test_a_protocol_mismatch_is_refused_naming_the_field(runs, capsys):
    assert main(["compare", str(runs["a"]), str(runs["c"])]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1, error
    assert "protocol field 'seeds' differs: [100000, 100001, 100002] vs [7, 8, 9]" in error, error


def test_an_agent_with_other_episodes_in_another_file_is_refused(runs, capsys):
    assert main(["compare", str(runs["a"]), str(runs["d"])]) == 2
    assert "agent 'mine' is in" in capsys.readouterr().err


def test_a_file_without_a_protocol_is_refused_with_its_command(runs, tmp_path, capsys):
    old = json.loads(runs["b"].read_text())
    old["schema"] = 2
    del old["protocol"]
    (tmp_path / "old.json").write_text(json.dumps(old))
    assert main(["compare", str(runs["a"]), str(tmp_path / "old.json")]) == 2
    error = capsys.readouterr().err
    assert "no protocol block" in error and "wmr bench --agents fbtc,fsmc" in error


def test_mismatch_names_the_first_differing_field_and_none_for_equal_protocols():
    first = {"env_id": "WMRSlip-v0", "seeds": [1, 2], "horizon_steps": 1000}
    assert mismatch(first, dict(first)) is None
    assert mismatch(first, {**first, "horizon_steps": 500}) == "protocol field 'horizon_steps' differs: 1000 vs 500"
    assert "'metrics_version'" in mismatch(first, {**first, "metrics_version": "0.3.0"})


def test_a_document_of_the_python_api_merges_with_a_command_line_run(runs, tmp_path, capsys):
    import wmr_bench
    from wmr_bench.agent_spec import load_target

    law = load_target(f"{runs['a'].parent.parent / 'law.py'}:damped")
    document = wmr_bench.evaluate(law, scenario=["paper", "random"], episodes=3, name="api")
    (tmp_path / "api.json").write_text(json.dumps(document))
    assert main(["compare", str(runs["b"]), str(tmp_path / "api.json"), "--out", str(tmp_path / "merged")]) == 0
    merged = json.loads((tmp_path / "merged" / "results.json").read_text())
    joint = json.loads(runs["joint"].read_text())
    mine = {c: next(e for e in entries if e["agent"] == "mine") for c, entries in without_timing(joint["ranking"]).items()}
    api = {c: next(e for e in entries if e["agent"] == "api") for c, entries in without_timing(merged["ranking"]).items()}
    assert {c: {**e, "agent": "mine"} for c, e in api.items()} == mine  # the same law, the same figures and places


def test_every_malformed_results_file_is_refused_in_one_line(runs, tmp_path, capsys):
    """Results files broken in each way the hostile audit found (27 kinds gave tracebacks, hangs or wrong rankings):
    each is refused by ``wmr compare`` with status 2 and one line, and nothing is written."""
    import os

    good = json.loads(runs["b"].read_text())

    def edited(change):
        document = json.loads(json.dumps(good))
        change(document)
        return json.dumps(document)

    def row(**values):
        return lambda d: d["episodes"][0].update(values)

    variants = {
        "NaN IAE": edited(row(iae=0)).replace('"iae": 0,', '"iae": NaN,'),
        "Infinity": edited(row(iae=0)).replace('"iae": 0,', '"iae": 1e999,'),
        "null IAE": edited(row(iae=None)), "string IAE": edited(row(iae="0.1")), "negative IAE": edited(row(iae=-1.0)),
        "IAE 1e308": edited(row(iae=1e308)), "bool IAE": edited(row(iae=True)), "numeric name": edited(row(agent=5)),
        "empty name": edited(row(agent="")), "list name": edited(row(agent=["fsmc"])), "lone surrogate": edited(row(agent="x")).replace(
            '"agent": "x"', '"agent": "\\ud800"'),
        "unknown condition": edited(row(condition="elsewhere")), "string seed": edited(row(seed="1")),
        "no diverged": edited(lambda d: d["episodes"][0].pop("diverged")), "no iae": edited(lambda d: d["episodes"][0].pop("iae")),
        "row a list": edited(lambda d: d["episodes"].__setitem__(0, [1, 2])), "episodes a string": edited(lambda d: d.update(episodes="x")),
        "no episodes": edited(lambda d: d.pop("episodes")), "empty episodes": edited(lambda d: d.update(episodes=[])),
        "settings a list": edited(lambda d: d.update(settings=[])), "protocol a string": edited(lambda d: d.update(protocol="p")),
        "protocol without conditions": edited(lambda d: d["protocol"].pop("conditions")),
        "schema a string": edited(lambda d: d.update(schema="4")), "no schema": edited(lambda d: d.pop("schema")),
        "a list": "[1, 2]", "truncated": runs["b"].read_text()[:300], "not UTF-8": b"\xff\xfe", "deep": "[" * 100_000 + "]" * 100_000,
        "repeated key": '{"schema": 4, "schema": 4}',
    }  # fmt: skip
    paths = []
    for name, text in variants.items():
        path = tmp_path / f"{name.replace(' ', '_')}.json"
        path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
        paths.append(path)
    os.mkfifo(tmp_path / "fifo.json")
    (tmp_path / "zero.json").symlink_to("/dev/zero")
    with open(tmp_path / "huge.json", "wb") as huge:
        huge.truncate(300 << 20)  # sparse: 300 MiB that is never read
    paths += [tmp_path / "fifo.json", tmp_path / "zero.json", tmp_path / "huge.json", tmp_path / "absent.json"]
    for path in paths:
        assert main(["compare", str(runs["a"]), str(path), "--out", str(tmp_path / "merged")]) == 2, path.name
        error = capsys.readouterr().err
        assert len(error.strip().splitlines()) == 1 and "Traceback" not in error, (path.name, error)
    assert not (tmp_path / "merged").exists() and len(paths) >= 30
