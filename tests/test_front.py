"""``wmr front`` (wmr_bench.front): a tiny front written as data and read back; bad options exit 2."""

from __future__ import annotations

import json
import textwrap

from wmr_bench.engine import SerialEngine
from wmr_bench.front import DEFAULT_OUT, FORMAT, SHIPPED, measure, read_front, seed_groups
from wmr_cli.wmr import main


def test_a_tiny_front_is_written_as_data_with_intervals_and_read_back(tmp_path):
    out = tmp_path / "front.json"
    assert main(["front", "--episodes", "2", "--lambdas", "1e-5,1e-2", "--fronts", "oracle", "--out", str(out)]) == 0
    document = read_front(out)
    assert document["format"] == FORMAT and document["privileged"] == {"oracle": True} and document["seeds"] == [100000, 100001]
    points = document["fronts"]["oracle"]
    assert [p["lam"] for p in points] == [1e-5, 1e-2]
    for p in points:
        assert p["iae_ci_low"] <= p["iae_mean"] <= p["iae_ci_high"] and p["n"] == 2 and p["fallbacks"] >= 0
    assert points[1]["p_avg_mean"] < points[0]["p_avg_mean"]  # more weight on effort, less effort
    assert json.loads(out.read_text())["settings"]["horizon"] > 0


def test_a_front_around_a_tuned_mpcs_gains_runs_with_them_and_records_them(tmp_path):
    from wmr_baselines.tuned import tuned_gains

    out = tmp_path / "front.json"
    argv = ["front", "--episodes", "1", "--lambdas", "1e-5,1e-2", "--fronts", "realistic", "--gains-of", "mpc-tuned"]
    assert main([*argv, "--out", str(out)]) == 0
    document = read_front(out)
    gains = tuned_gains("mpc-tuned").gains
    assert document["gains_of"] == "mpc-tuned" and [p["lam"] for p in document["fronts"]["realistic"]] == [1e-5, 1e-2]
    assert {key: document["settings"][key] for key in gains if key != "lam"} == {k: v for k, v in gains.items() if k != "lam"}
    assert measure(["realistic"], [1e-5], [100000], {k: v for k, v in gains.items() if k != "lam"})["realistic"][0]["iae_mean"] == \
        document["fronts"]["realistic"][0]["iae_mean"]  # the same episode as measured with those gains
    assert main(["front", "--gains-of", "fsmc-tuned", "--out", str(tmp_path / "y.json")]) == 2  # not an MPC's gains
    assert not (tmp_path / "y.json").exists()


def test_bad_options_exit_2_with_one_line(tmp_path, capsys):
    for argv in (["--fronts", "nope"], ["--episodes", "0"], ["--lambdas", "1e-3"]):
        assert main(["front", *argv, "--out", str(tmp_path / "x.json")]) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not (tmp_path / "x.json").exists()


def test_no_front_is_written_into_the_package_nor_over_a_users_file(tmp_path, capsys, monkeypatch):
    before = SHIPPED.read_bytes()
    argv = ["front", "--episodes", "1", "--lambdas", "1e-5,1e-2", "--fronts", "oracle", "--serial"]
    inside = SHIPPED.parent / "mine.json"
    assert main([*argv, "--out", str(inside)]) == 2 and not inside.exists()
    assert "inside the installed package wmr_bench" in capsys.readouterr().err
    notes = tmp_path / "notes.json"
    notes.write_text('{"a user\'s": "file"}\n')
    assert main([*argv, "--out", str(notes)]) == 2 and notes.read_text() == '{"a user\'s": "file"}\n'
    assert "not a wmr front file" in capsys.readouterr().err
    assert main([*argv, "--replace-shipped", "--out", str(tmp_path / "x.json")]) == 2
    monkeypatch.chdir(tmp_path)  # the default --out: under the working folder
    assert main(argv) == 0 and read_front(tmp_path / DEFAULT_OUT) is not None
    assert main(argv) == 0  # its own file is replaced
    assert SHIPPED.read_bytes() == before


def test_the_shipped_front_holds_the_bound_and_both_mpc_fronts_at_eight_lambdas_or_more():
    document = read_front(SHIPPED)
    assert document is not None and set(document["fronts"]) == {"realistic", "oracle", "bound"}
    assert all(len(document["lambdas"][name]) >= 8 for name in document["fronts"])  # per front since version 2
    assert document["privileged"] == {"realistic": False, "oracle": True, "bound": True}
    assert document["seeds"] == [100000, 100099] and document["protocol"] is not None
    from wmr_baselines.tuned import tuned_gains

    assert document["gains_of"] == "mpc-tuned"  # swept around the tuned MPC's other gains (docs/mpc.md)
    assert all(document["settings"][key] == value for key, value in tuned_gains("mpc-tuned").gains.items() if key != "lam")


class TwoSlotEngine(SerialEngine):
    """This process, describing itself as two workers: the seeds are split as a two-CPU pool would split them."""

    def describe(self):
        return {"engine": "test", "cpus": 2}


def test_seeds_split_over_workers_give_the_figures_of_one_run():
    assert seed_groups(list(range(10)), 2) == [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9]]
    assert seed_groups([5], 8) == [[5]] and seed_groups(list(range(4)), 1) == [[0, 1, 2, 3]]
    together = measure(["oracle"], [1e-5], [100000, 100001, 100002])
    split = measure(["oracle"], [1e-5], [100000, 100001, 100002], engine=TwoSlotEngine())
    timing = ("solve_time_median_us", "solve_time_p99_us", "compute")
    strip = lambda entry: {k: v for k, v in entry.items() if not k.startswith(timing)}  # noqa: E731
    assert [strip(e) for e in split["oracle"]] == [strip(e) for e in together["oracle"]]


def test_every_broken_front_file_is_refused_in_one_line_before_any_episode(tmp_path, capsys, monkeypatch):
    """Front files broken in each way a hand or a disk breaks them, and the shipped file changed under its seal: each
    gives status 2 and one line before the first episode (the agent would raise if it ever acted)."""
    import os

    good = json.loads(SHIPPED.read_text())
    first = next(iter(good["fronts"]))

    def edited(change):
        document = json.loads(json.dumps(good))
        change(document)
        return json.dumps(document)

    variants = {
        "truncated": SHIPPED.read_text()[:500], "not UTF-8": b"\xff\xfe{}", "a string": '"front"', "empty": "",
        "NaN": edited(lambda d: d["fronts"][first][0].update(iae_mean=float("nan"))),
        "IAE x100": edited(lambda d: d["fronts"][first][0].update(iae_mean=100 * d["fronts"][first][0]["iae_mean"])),
        "string IAE": edited(lambda d: d["fronts"][first][0].update(iae_mean="0.01")),
        "negative lam": edited(lambda d: d["fronts"][first][0].update(lam=-1e-5)),
        "no fronts": edited(lambda d: d.pop("fronts")), "no seeds": edited(lambda d: d.pop("seeds")),
        "empty front": edited(lambda d: d["fronts"].update({first: []})),
        "another format": edited(lambda d: d.update(format="wmr-results")), "deep": "[" * 100_000 + "]" * 100_000,
        "repeated key": '{"format": "wmr-front", "format": "wmr-front"}',
    }  # fmt: skip
    paths = []
    for name, text in variants.items():
        path = tmp_path / f"{name.replace(' ', '_')}.json"
        path.write_bytes(text if isinstance(text, bytes) else text.encode())
        paths.append(path)
    os.mkfifo(tmp_path / "fifo.json")
    (tmp_path / "zero.json").symlink_to("/dev/zero")
    paths += [tmp_path / "fifo.json", tmp_path / "zero.json", tmp_path / "folder.json"]
    (tmp_path / "folder.json").mkdir()
    agent = tmp_path / "never.py"
    agent.write_text(textwrap.dedent("""
        import numpy as np


        class Never:
            calls = 0

            def predict(self, observation, state=None, episode_start=None, deterministic=True):
                self.calls += 1
                if self.calls > 1:  # the probe's call is the only one allowed
                    raise SystemExit("an episode ran")
                return np.zeros((len(observation), 2)), None
    """))
    small = ["--agent", f"never={agent}:Never", "--agents", "never", "--scenarios", "random", "--episodes", "1", "--difficulties", "1",
             "--no-progress", "--json-only", "--out", str(tmp_path / "res")]  # fmt: skip
    for path in paths:
        assert main(["bench", *small, "--front", str(path)]) == 2, path.name
        error = capsys.readouterr().err
        assert len(error.strip().splitlines()) == 1 and "front" in error, (path.name, error)
    assert not (tmp_path / "res").exists()
    from wmr_bench import front

    shipped = tmp_path / "package" / "front.json"  # a copy of the shipped file and its seal, as the package holds them
    shipped.parent.mkdir()
    shipped.write_bytes(SHIPPED.read_bytes())
    monkeypatch.setattr(front, "SHIPPED", shipped)
    monkeypatch.setattr(front, "SEAL", shipped.with_name(front.SEAL.name))
    front.seal_shipped()
    assert front.read_front(shipped) is not None
    shipped.write_text(variants["IAE x100"])
    assert main(["bench", *small]) == 2 and "does not match its seal" in capsys.readouterr().err
