"""The engines: a local process pool by default (no Ray, no socket), Ray only when asked, addresses checked
and timed out in seconds, and every bad engine option one line with status 2."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import alive

from wmr_bench import engine as engines
from wmr_cli.wmr import main


def listening_inodes() -> set[str]:
    """Inodes of the machine's listening TCP sockets (state 0A in /proc/net/tcp and tcp6)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if os.path.exists(table):
            for line in Path(table).read_text().splitlines()[1:]:
                fields = line.split()
                if fields[3] == "0A":
                    found.add(fields[9])
    return found


def socket_inodes(pid: int) -> set[str]:
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    return inodes


def worker_listens() -> bool:
    """Whether this (worker) process or its parent holds a listening TCP socket."""
    listening = listening_inodes()
    return bool((socket_inodes(os.getpid()) | socket_inodes(os.getppid())) & listening)


def test_the_default_engine_is_a_local_process_pool_without_ray_or_a_listening_socket() -> None:
    engine = engines.make_engine(False, None, 2)
    try:
        assert isinstance(engine, engines.ProcessPoolEngine) and engine.describe() == {"engine": "process pool", "cpus": 2}
        assert [future.result() for future in [engine.submit(worker_listens) for _ in range(4)]] == [False] * 4
        assert engine.submit(pow, 2, 10).result() == 1024
    finally:
        engine.close()
    assert "ray" not in sys.modules
    assert isinstance(engines.make_engine(True, None), engines.SerialEngine)


def test_tune_and_train_seeds_do_not_start_ray_unasked(tmp_path: Path) -> None:
    code = ("import sys; from wmr_cli.wmr import main; status = main(['tune', 'fbtc', '--trials', '2', '--episodes', '1', "
            f"'--num-cpus', '1', '--out', {str(tmp_path / 'tune')!r}]); print('ray' in sys.modules); sys.exit(status)")  # fmt: skip
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip().splitlines()[-1] == "False"
    assert "process pool" in (tmp_path / "tune" / "fbtc" / "fbtc-tuned.json").read_text()


@pytest.mark.parametrize(("argv", "message"), [
    (["--ray-address", "bogus"], "--ray-address must be HOST:PORT"),
    (["--ray-address", "127.0.0.1:99999"], "--ray-address must be HOST:PORT"),
    (["--ray-address", "127.0.0.1:1"], "cannot connect within"),
    (["--serial", "--ray"], "--serial excludes"),
    (["--num-cpus", "100000"], "--num-cpus must be an integer in"),
    (["--objective", "return", "--lambdas", "0.1"], "the return objective has no lambda"),
    (["--trials", "10000000"], "trials must be an integer in"),
])  # fmt: skip
def test_bad_engine_and_tune_options_fail_in_one_line(tmp_path: Path, capsys, argv: list[str], message: str) -> None:
    started = time.perf_counter()
    assert main(["tune", "fbtc", "--trials", "1", "--episodes", "1", "--out", str(tmp_path / "t"), *argv]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and message in error, error
    assert time.perf_counter() - started < engines.CONNECT_TIMEOUT_S + 20


def test_an_address_that_does_not_answer_times_out(monkeypatch) -> None:
    import socket

    def silent(address, timeout):
        assert timeout == engines.CONNECT_TIMEOUT_S  # the timeout is passed on, so the call cannot hang
        raise TimeoutError

    monkeypatch.setattr(socket, "create_connection", silent)
    with pytest.raises(ValueError, match="cannot connect within 5 s \\(no answer\\)"):
        engines.check_address("10.255.255.1:6379")
    assert engines.check_address("auto") == "auto"


def test_bench_ray_address_is_checked_before_any_episode(tmp_path: Path, capsys) -> None:
    assert main(["bench", "--agents", "fbtc", "--scenarios", "paper", "--ray-address", "x:y", "--out", str(tmp_path / "r")]) == 2
    assert "--ray-address must be HOST:PORT" in capsys.readouterr().err


POOL_OF_A_KILLED_PARENT = """
import os, sys, time
from wmr_bench.engine import ProcessPoolEngine
pool = ProcessPoolEngine(2)
futures = [pool.submit(os.getpid) for _ in range(8)]
print(*sorted({future.result() for future in futures}), flush=True)
pool.submit(time.sleep, 600)
time.sleep(600)
"""


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc (Linux)")
def test_the_pool_workers_end_when_their_parent_is_killed() -> None:
    """``wmr tune``'s and ``wmr front``'s workers (spawned) end by themselves within about a second of a SIGKILL of the
    command that started them, one of them in the middle of a task (end_with_parent)."""
    process = subprocess.Popen([sys.executable, "-c", POOL_OF_A_KILLED_PARENT], stdout=subprocess.PIPE, text=True)
    workers = [int(pid) for pid in process.stdout.readline().split()]
    assert workers and process.pid not in workers
    time.sleep(0.5)  # the sleeping task has started
    process.kill()
    process.wait()

    deadline = time.monotonic() + 10
    while any(map(alive, workers)) and time.monotonic() < deadline:
        time.sleep(0.1)
    survivors = [pid for pid in workers if alive(pid)]
    for pid in survivors:  # not left behind by a failing run of this test
        os.kill(pid, 9)
    assert survivors == []
