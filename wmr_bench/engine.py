"""Where the heavy work runs: a pool of local processes (the default), Ray when asked, or this process.

``wmr tune`` trials, ``wmr train --seeds`` training seeds and, when asked, ``wmr bench`` conditions
are submitted through an engine whose ``submit`` returns a :class:`concurrent.futures.Future`, so
callers wait on them with the standard library:

- :class:`ProcessPoolEngine` (default): the standard library's ``ProcessPoolExecutor``, one worker
  process per CPU (``--num-cpus``), started by ``spawn``. It opens no network socket: workers talk to
  the parent through pipes.
- :class:`RayEngine` (``--ray``: a local Ray instance; ``--ray-address HOST:PORT`` or ``auto``: a
  running cluster, whose workers must have this project installed). Ray is imported only then.
- :class:`SerialEngine` runs each task at once in this process (``--serial``).

Network, with Ray: a local instance runs with token authentication (``RAY_AUTH_MODE=token``, Ray's
default since 2.59 for local clusters, set here too) and is asked to use 127.0.0.1 as its node address,
but Ray's GCS server, raylet and object manager still bind every interface (0.0.0.0) on their ports:
on machines that must not listen outside loopback run ``--ray`` commands inside a loopback-only network
namespace, ``unshare -n sh -c 'ip link set lo up; wmr tune --ray ...'`` (docs: security). An address is
checked (``HOST:PORT``, a port in 1..65535) and must accept a TCP connection within
:data:`CONNECT_TIMEOUT_S` before Ray is asked to join it, so a wrong address fails in seconds, not never.
"""

from __future__ import annotations

import os
import re
import socket
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

CONNECT_TIMEOUT_S = 5.0
"""How long a ``--ray-address`` may take to accept a TCP connection."""
MAX_WORKERS = 256
"""Most local worker processes (``--num-cpus``)."""


class SerialEngine:
    """Runs every task immediately in this process; one slot."""

    slots = 1

    def submit(self, function: Callable[..., Any], *args: Any, **kwargs: Any) -> Future:
        future: Future = Future()
        try:
            future.set_result(function(*args, **kwargs))
        except Exception as error:  # handed to the caller by future.result()
            future.set_exception(error)
        return future

    def describe(self) -> dict[str, Any]:
        return {"engine": "serial", "cpus": 1}

    def close(self) -> None:
        pass


class ProcessPoolEngine:
    """Tasks on ``workers`` local processes (default: every CPU), the standard library's process pool."""

    def __init__(self, workers: int | None = None) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.slots = workers or os.cpu_count() or 1
        self._pool = ProcessPoolExecutor(max_workers=self.slots, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_one_thread, initargs=(os.getpid(),))  # fmt: skip

    def submit(self, function: Callable[..., Any], *args: Any, **kwargs: Any) -> Future:
        return self._pool.submit(function, *args, **kwargs)

    def describe(self) -> dict[str, Any]:
        return {"engine": "process pool", "cpus": self.slots}

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


def _one_thread(parent: int) -> None:
    """A worker's BLAS and torch use one thread: the pool already uses every CPU (Ray does the same in its workers);
    it ends with ``parent`` (:func:`end_with_parent`)."""
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[name] = "1"
    end_with_parent(parent)


PARENT_POLL_S = 0.5
"""How often a local worker process looks whether the process that started it is still there."""


def end_with_parent(parent: int) -> None:
    """In a worker process started by process ``parent``: end this process (``os._exit``) once ``parent`` is gone.

    A parent killed outright (SIGKILL, the out-of-memory killer) cannot stop its pool, and its workers would
    otherwise run on, or block for ever on a result queue nobody reads. A daemon thread compares this process's
    parent with ``parent`` every :data:`PARENT_POLL_S` (``os.getppid`` changes when the parent dies, on every
    POSIX system; no Linux-only ``prctl``). Called in a pool's initializer, with the parent's pid as its argument
    (taken in the parent, so a parent that dies before the worker starts is seen too)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="end-with-parent", daemon=True).start()


def check_address(address: str) -> str:
    """``address`` if it is ``auto`` or ``HOST:PORT`` accepting a TCP connection within :data:`CONNECT_TIMEOUT_S`;
    ValueError naming ``--ray-address`` otherwise."""
    if address == "auto":
        return address
    match = re.fullmatch(r"([A-Za-z0-9.\-]{1,253}|\[[0-9A-Fa-f:]+\]):(\d{1,5})", address)
    if match is None or not 1 <= int(match[2]) <= 65535:
        raise ValueError(f"--ray-address must be HOST:PORT (a port in 1..65535) or 'auto', got {address[:80]!r}")
    try:
        socket.create_connection((match[1].strip("[]"), int(match[2])), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as error:
        reason = "no answer" if isinstance(error, TimeoutError) else error.strerror or type(error).__name__
        raise ValueError(f"--ray-address {address}: cannot connect within {CONNECT_TIMEOUT_S:g} s ({reason}); is the cluster's "
                         "head running there?") from None  # fmt: skip
    return address


class RayEngine:
    """Ray tasks of one CPU each on a local Ray instance (``address=None``) or the cluster at ``address``.

    :param num_cpus: CPUs of a local instance (default: every CPU of the machine); ignored with an address.
    """

    def __init__(self, address: str | None = None, num_cpus: int | None = None) -> None:
        import logging

        import ray

        self.address = address
        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            options: dict[str, Any] = {"address": address, "logging_level": logging.WARNING, "log_to_driver": True}
            if address is None:
                os.environ.setdefault("RAY_AUTH_MODE", "token")
                options.update(num_cpus=num_cpus, include_dashboard=False, _node_ip_address="127.0.0.1")
            ray.init(**options)
        self._task = ray.remote(num_cpus=1, max_retries=0)(_call)
        self.slots = max(int(ray.cluster_resources().get("CPU", 1)), 1)

    def submit(self, function: Callable[..., Any], *args: Any, **kwargs: Any) -> Future:
        return self._task.remote(function, *args, **kwargs).future()

    def describe(self) -> dict[str, Any]:
        nodes = [node for node in self._ray.nodes() if node.get("Alive")]
        return {"engine": "ray", "ray": self._ray.__version__, "address": self.address or "local",
                "nodes": len(nodes), "cpus": self.slots}  # fmt: skip

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()


def _call(function: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """The Ray task body (Ray sets OMP_NUM_THREADS to the task's one CPU in its workers)."""
    return function(*args, **kwargs)


def seed_groups(seeds: list[int], workers: int) -> list[list[int]]:
    """``seeds`` in consecutive groups, two per worker (so a slow group leaves no worker idle for long), at most one
    group per seed."""
    count = max(1, min(len(seeds), 2 * workers if workers > 1 else 1))
    size = -(-len(seeds) // count)
    return [seeds[first : first + size] for first in range(0, len(seeds), size)]


def make_engine(serial: bool, address: str | None, num_cpus: int | None = None, ray: bool = False) -> Any:
    """``--serial``: this process; ``--ray``: a local Ray instance; ``--ray-address``: that Ray cluster; otherwise a
    local process pool (``--num-cpus`` workers, default every CPU)."""
    if serial and (address is not None or ray):
        raise ValueError("--serial excludes --ray and --ray-address")
    if num_cpus is not None and (not 1 <= num_cpus <= MAX_WORKERS or address is not None):
        raise ValueError(f"--num-cpus must be an integer in [1, {MAX_WORKERS}], and applies to local workers only (no --ray-address)")
    if serial:
        return SerialEngine()
    if address is not None:
        return RayEngine(check_address(address))
    if ray:
        return RayEngine(None, num_cpus)
    return ProcessPoolEngine(num_cpus)
