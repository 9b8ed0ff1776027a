"""A command writes only what it can prove it wrote: a folder of the user's files given as --out to any
writing command keeps every file byte for byte; a result set is replaced only when its manifest vouches for
every file; two runs on one folder are refused by a lock; a full disk fails in one line and leaves the
previous set whole."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from wmr_cli.wmr import main
from wmr_files.output_manifest import MANIFEST, OutputFolderError, check_replaceable, claim_run_folder, exclusive
from wmr_train.agent import SHIPPED_MODEL

USER_FILES = {"results.json": b'{"mine": 1}', "report.md": b"# my notes", "figure.png": b"\x89PNG mine", "figure.pdf": b"%PDF mine",
              "paper.md": b"draft", "seeds.json": b"[]", "notes.txt": b"x", "ppo/card.json": b"{}", "logs/run.csv": b"a,b",
              ".hidden": b"h", "study.journal": b"j"}  # fmt: skip
PAPER = ["paper", "--no-plots"]
BENCH = ["bench", "--agents", "fbtc", "--scenarios", "paper", "--json-only", "--no-progress"]


def user_folder(path: Path) -> dict[str, str]:
    for name, data in USER_FILES.items():
        (path / name).parent.mkdir(parents=True, exist_ok=True)
        (path / name).write_bytes(data)
    return snapshot(path)


def snapshot(path: Path) -> dict[str, str]:
    return {str(p.relative_to(path)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(path.rglob("*")) if p.is_file()}


def commands(out: Path, tmp_path: Path) -> list[list[str]]:
    zip_file = tmp_path / "model.zip"
    zip_file.write_bytes(b"PK")
    return [
        [*BENCH, "--out", str(out)],
        [*PAPER, "--out", str(out)],
        ["tune", "fbtc", "--trials", "1", "--episodes", "1", "--serial", "--out", str(out)],
        ["train", "--total-steps", "256", "--n-envs", "2", "--eval-freq", "0", "--checkpoint-freq", "0", "--out", str(out)],
        ["train", "--seeds", "0-1", "--total-steps", "256", "--serial", "--out", str(out)],
        ["pareto", "--conf-file", str(SHIPPED_MODEL.parents[1] / "ppo.yml"), "--weights", "0.1", "--total-steps", "256",
         "--out", str(out)],
        ["distill", "--expert", "fbtc-tuned", "--n-envs", "2", "--total-steps", "0", "--out", str(out)],
        ["import-model", str(SHIPPED_MODEL), str(out)],
        ["import-model", str(zip_file), str(out), "--trusted", "--algo", "PPO"],
        ["snapshot-ensemble", str(tmp_path / "a-run"), str(out), "--members", "2"],
    ]


def test_a_folder_of_user_files_survives_every_writing_command(tmp_path: Path, capsys) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    before = user_folder(out)
    for argv in commands(out, tmp_path):
        assert main(argv) == 2, argv
        error = capsys.readouterr().err
        assert error.count("\n") == 1 and "error" in error and str(out) in error, (argv, error)
        assert snapshot(out) == before, argv
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "model.zip"]  # no lock, temporary or probe left


def test_a_user_file_given_as_out_is_never_replaced(tmp_path: Path, capsys) -> None:
    out = tmp_path / "passwd"
    out.write_bytes(b"root:x:0:0")
    for argv in commands(out, tmp_path):
        assert main(argv) == 2, argv
        assert capsys.readouterr().err.count("\n") == 1
        assert out.read_bytes() == b"root:x:0:0", argv


def test_a_user_file_given_as_the_pareto_plot_is_never_replaced(tmp_path: Path, capsys) -> None:
    plot = tmp_path / "figure.png"
    plot.write_bytes(b"my figure")
    argv = ["pareto", "--conf-file", str(SHIPPED_MODEL.parents[1] / "ppo.yml"), "--weights", "0.1", "--total-steps", "256",
            "--out", str(tmp_path / "sweep"), "--plot", str(plot)]  # fmt: skip
    assert main(argv) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and f"--plot {plot} exists" in error, error
    assert plot.read_bytes() == b"my figure" and not (tmp_path / "sweep").exists()  # refused before anything is written


def test_only_an_unchanged_previous_set_is_replaced(tmp_path: Path, capsys) -> None:
    out = tmp_path / "results"
    assert main([*BENCH, "--out", str(out)]) == 0
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["kind"] == "result-set" and set(manifest["files"]) == {"results.json"}
    assert main([*BENCH, "--out", str(out)]) == 0  # its own previous set: replaced
    for change, named in ((lambda: (out / "mine.png").write_bytes(b"x"), "mine.png"),
                          (lambda: (out / "results.json").write_text("{}"), "results.json")):  # fmt: skip
        keep = tmp_path / "keep"
        shutil.copytree(out, keep)
        change()
        kept = snapshot(out)
        assert main([*BENCH, "--out", str(out)]) == 2
        error = capsys.readouterr().err
        assert named in error and error.count("\n") == 1
        assert snapshot(out) == kept
        shutil.rmtree(out)
        keep.rename(out)


def test_a_second_run_on_a_locked_folder_is_refused(tmp_path: Path, capsys) -> None:
    out = tmp_path / "results"
    with exclusive(out):
        for argv in ([*BENCH, "--out", str(out)], [*PAPER, "--out", str(out)]):
            assert main(argv) == 2
            assert "being written by another wmr command" in capsys.readouterr().err
        with pytest.raises(OutputFolderError, match="being written"), exclusive(out):
            pass
    assert not out.exists() and list(tmp_path.iterdir()) == []  # the lock file goes with its holder
    assert main([*BENCH, "--out", str(out)]) == 0


HOLDER_WITH_A_FORKED_CHILD = """
import os, sys, time
from pathlib import Path
from wmr_files.output_manifest import exclusive
with exclusive(Path(sys.argv[1])):
    child = os.fork()
    if child == 0:
        print("started", file=sys.stderr, flush=True)  # past the fork's hooks
        time.sleep(60)
        os._exit(0)
    print(child, flush=True)
    time.sleep(60)
"""


@pytest.mark.skipif(not hasattr(os, "fork"), reason="POSIX fork")
def test_a_killed_holders_forked_child_does_not_keep_the_lock(tmp_path: Path) -> None:
    """A command killed outright (SIGKILL) leaves its lock file; a worker it forked, still alive, must not hold the
    lock, or every later run on the folder is refused as long as the worker lives."""
    out = tmp_path / "results"
    holder = subprocess.Popen([sys.executable, "-c", HOLDER_WITH_A_FORKED_CHILD, str(out)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)  # fmt: skip
    child = int(holder.stdout.readline())
    assert holder.stderr.readline() == "started\n"
    holder.kill()
    holder.wait()
    try:
        os.kill(child, 0)  # the child lives on
        with exclusive(out):
            pass
    finally:
        os.kill(child, signal.SIGKILL)


@pytest.mark.parametrize("command", ["bench", "paper"])
def test_a_full_disk_fails_in_one_line_and_leaves_the_previous_set(tmp_path: Path, capsys, monkeypatch, command: str) -> None:
    out = tmp_path / "results"
    argv = [*(BENCH if command == "bench" else PAPER), "--out", str(out)]
    fresh = tmp_path / "fresh"

    def full(path, text):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    assert main(argv) == 0
    before = snapshot(out)
    monkeypatch.setattr(f"wmr_bench.{command}.write_text", full)
    assert main(argv) == 1
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "No space left on device" in error[0] and f"{out} left as it was" in error[0]
    assert snapshot(out) == before and sorted(p.name for p in tmp_path.iterdir()) == ["results"]
    assert main([*argv[:-1], str(fresh)]) == 1 and not fresh.exists()  # no empty folder left


def test_import_model_replaces_only_a_model_directory(tmp_path: Path) -> None:
    out = tmp_path / "model"
    assert main(["import-model", str(SHIPPED_MODEL), str(out)]) == 0
    assert (out / "card.sha256").is_file()
    assert main(["import-model", str(SHIPPED_MODEL), str(out)]) == 0  # a model directory: replaced
    assert snapshot(out) == snapshot(SHIPPED_MODEL)  # byte for byte


def test_the_folder_rules(tmp_path: Path) -> None:
    assert check_replaceable(tmp_path / "absent") == tmp_path / "absent"
    run = claim_run_folder(tmp_path / "run", "wmr train")
    assert json.loads((run / MANIFEST).read_text())["kind"] == "run"
    (run / "logs").mkdir()
    assert claim_run_folder(run, "wmr train") == run  # its own run folder
    with pytest.raises(OutputFolderError, match="is the run folder of `wmr train`, not a result set"):
        check_replaceable(run)  # a run folder is not a result set
    (tmp_path / "target").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "target")
    for folder in (tmp_path / "link",):
        with pytest.raises(OutputFolderError, match="symbolic link"):
            check_replaceable(folder)
        with pytest.raises(OutputFolderError, match="symbolic link"):
            claim_run_folder(folder, "wmr train")


def test_the_packages_no_command_writes_into_are_the_distributions_and_are_found_under_links(tmp_path):
    import tomllib

    import wmr_bench
    from wmr_files.output_manifest import PACKAGES, check_outside_packages, package_holding

    project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    assert set(PACKAGES) == set(project["tool"]["setuptools"]["packages"])
    package_folder = Path(wmr_bench.__file__).parent
    (tmp_path / "link").symlink_to(package_folder)
    assert package_holding(package_folder / "new" / "results") == "wmr_bench"
    assert package_holding(tmp_path / "link" / "out") == "wmr_bench" and package_holding(tmp_path / "out") is None
    with pytest.raises(OutputFolderError, match="inside the installed package wmr_bench"):
        check_outside_packages(tmp_path / "link" / "results")
    with pytest.raises(OutputFolderError, match="installed package"):
        claim_run_folder(package_folder / "runs", "wmr train")
    assert not (package_folder / "runs").exists()
