"""The bound's front (wmr_bench.bound_front) and its file: the supporting-line envelope on a known front, dominated points
kept off it, regret_bound >= 1 on episodes nobody chose, ``wmr front --fronts bound``, and foreign front files refused."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from wmr_bench import bound_front
from wmr_bench.front import FORMAT, SHIPPED, check_front, merge, read_front
from wmr_cli.wmr import main

T_F = 10.0


def known_front(lams, c=0.5):
    """The points of the front IAE = c / P: at lam the optimum of c / P + lam t_f P is P = sqrt(c / (lam t_f))."""
    entries = []
    for lam in lams:
        p = math.sqrt(c / (lam * T_F))
        entries.append({"lam": lam, "t_f": T_F, "p_avg_mean": p, "iae_mean": c / p, "j_mean": 2 * math.sqrt(c * lam * T_F)})
    return entries


def test_the_supporting_line_envelope_passes_through_each_point_and_never_above_the_true_front():
    entries = known_front([1e-2, 1e-3, 1e-4])
    for e in entries:
        assert bound_front.supporting_iae(entries, e["p_avg_mean"]) == pytest.approx(e["iae_mean"], rel=1e-12)
        assert bound_front.bound_regret(e["iae_mean"], e["p_avg_mean"], entries) == pytest.approx(1.0, rel=1e-12)
    for p in np.geomspace(1.0, 40.0, 50):  # anywhere on the true front: regret at least 1
        assert bound_front.bound_regret(0.5 / p, p, entries) >= 1.0 - 1e-12
    assert bound_front.bound_regret(1e-3, 1e3, entries) is None  # far beyond the sweep every supporting line is below 0
    coarse, dense = bound_front.tightness(known_front([1e-2, 1e-4])), bound_front.tightness(known_front(np.geomspace(1e-2, 1e-4, 9)))
    assert 0.0 < dense < coarse and dense < 0.05  # a denser sweep, a tighter envelope
    assert bound_front.bound_regret(0.1, 10.0, []) is None


def test_a_dominated_lambda_point_is_listed_but_not_on_the_front():
    from wmr_bench.bound import Point

    points = [Point(s, lam, 0.0, {"iae": iae, "p_avg": p, "diverged": False}, "bound") for s, lam, iae, p in
              [(0, 1e-3, 0.05, 10.0), (0, 1e-5, 0.02, 30.0), (0, 1e-7, 0.03, 300.0)]]  # fmt: skip
    for point in points:
        point.j = point.metrics["iae"] + point.lam * T_F * point.metrics["p_avg"]
    entries = bound_front.summarise_points(points, [1e-3, 1e-5, 1e-7], T_F)
    assert [e["dominated"] for e in entries] == [False, False, True]  # more effort, more error than lam 1e-5
    assert [e["lam"] for e in bound_front.front_points(entries)] == [1e-3, 1e-5]


def test_every_agent_has_a_regret_to_the_bound_of_at_least_one_on_seeds_nobody_chose():
    """The bound warm-started from two agents; four others, never its warm starts, stay above it too."""
    from wmr_baselines import make_agent
    from wmr_bench.bound import bound_group
    from wmr_bench.episodes import Condition, run_condition
    from wmr_bench.ranking import episode_row, summarise

    seeds = [int(s) for s in np.random.default_rng(3535).integers(0, 2**31 - 2, size=2)]  # fixed RNG: not picked by looking
    lams = [1e-3, 1e-5, 1e-7]
    points = bound_group(seeds, lams, ("fsmc", "stsmc"), solves_per_point=1)
    entries = bound_front.summarise_points(points, lams, T_F)
    others = ("bsmc", "kanayama", "fsmc-tuned", "stsmc-tuned")
    rows = [episode_row(e) for e in run_condition({n: make_agent(n) for n in others}, Condition("random"), seeds, keep_series=0)]
    for name in others:
        summary = summarise([row for row in rows if row["agent"] == name])
        value = bound_front.bound_regret(summary["iae_mean"], summary["p_avg_mean"], entries)
        assert value >= 1.0 - bound_front.REGRET_TOLERANCE, (name, value)


def test_wmr_front_computes_the_bound_into_a_version_2_file_that_wmr_bench_reads(tmp_path):
    out = tmp_path / "front.json"
    argv = ["front", "--fronts", "bound", "--episodes", "1", "--lambdas", "1e-3,1e-6", "--warm-starts", "fsmc,stsmc", "--serial"]
    assert main([*argv, "--out", str(out)]) == 0
    document = read_front(out)
    assert document["format"] == FORMAT and document["version"] == 2 and document["privileged"] == {"bound": True}
    assert [e["lam"] for e in document["fronts"]["bound"]] == [1e-6, 1e-3] and document["lambdas"] == {"bound": [1e-6, 1e-3]}
    assert document["bound"]["warm_starts"] == ["fsmc", "stsmc"] and len(document["runs"]) == 1
    for record in document["bound_episodes"]:
        assert record["j"] <= min(record["agents_j"].values()) and record["failed_solves"] == 0
    assert check_front(out) is not None
    assert main(["front", "--fronts", "bound", "--lambdas", "0,1e-3", "--out", str(tmp_path / "z.json")]) == 2


def test_a_version_1_front_is_still_read_with_its_lambdas_per_front(tmp_path):
    old = {key: value for key, value in json.loads(SHIPPED.read_text()).items()
           if key not in ("protocol", "runs", "bound", "bound_episodes")}  # fmt: skip
    old["fronts"] = {name: old["fronts"][name] for name in ("realistic", "oracle")}
    old.update(version=1, lambdas=sorted({p["lam"] for p in old["fronts"]["realistic"]}), privileged={"realistic": False, "oracle": True})
    (tmp_path / "old.json").write_text(json.dumps(old))
    document = read_front(tmp_path / "old.json")
    assert document is not None and document["lambdas"]["realistic"] == document["lambdas"]["oracle"] == old["lambdas"]
    assert document["protocol"] is None and document["runs"][0]["command"] == document["command"]


def test_the_shipped_bound_is_never_above_a_warm_start_agent_on_any_held_out_episode_and_lambda():
    document = read_front(SHIPPED)
    records = document["bound_episodes"]
    assert len(records) == document["episodes"] * len(document["lambdas"]["bound"]) == 100 * 17
    assert all(record["j"] <= min(record["agents_j"].values()) for record in records)
    assert sum(record["failed_solves"] for record in records) == sum(e["failed_solves"] for e in document["fronts"]["bound"]) <= 5


def test_a_front_file_of_another_protocol_is_refused_in_one_line_before_any_episode(tmp_path, capsys):
    foreign = tmp_path / "foreign.json"
    shipped = json.loads(SHIPPED.read_text())
    protocol = {"env_id": "WMRSlip-v0", "env_fingerprint": "0" * 64, "scenario": "random", "difficulty": 1.0, "dt": 0.01,
                "horizon_steps": 1000}  # fmt: skip
    foreign.write_text(json.dumps({**shipped, "version": 2, "protocol": protocol, "lambdas": {}, "runs": []}))
    assert main(["bench", "--agents", "fsmc", "--scenarios", "random", "--episodes", "1", "--front", str(foreign),
                 "--out", str(tmp_path / "out")]) == 2  # fmt: skip
    error = capsys.readouterr().err.strip()
    assert "another protocol" in error and "env_fingerprint" in error and "\n" not in error
    assert not (tmp_path / "out").exists()
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": FORMAT, "version": 99}))
    with pytest.raises(ValueError, match="is not a wmr-front file of version 1 or 2"):
        read_front(other)


def test_merging_keeps_the_fronts_a_run_did_not_compute_and_every_run():
    kept = read_front(SHIPPED)
    new = {"fronts": {"bound": [{"lam": 1e-3}]}, "lambdas": {"bound": [1e-3]}, "privileged": {"bound": True},
           "runs": [{"command": "wmr front --fronts bound"}], "command": "wmr front --fronts bound", "settings": {},
           "gains_of": None}  # fmt: skip
    merged = merge(kept, new)
    assert set(merged["fronts"]) == {"realistic", "oracle", "bound"} and merged["settings"] == kept["settings"]
    assert [run["command"] for run in merged["runs"]] == [*(run["command"] for run in kept["runs"]), "wmr front --fronts bound"]
    assert merged["fronts"]["bound"] == [{"lam": 1e-3}]  # the run's own front replaces the file's
