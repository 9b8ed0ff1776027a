"""Every call of an agent's ``predict`` during a run, checked and bounded: what it returns, how long it takes, and what
it does to the process.

:func:`guarded_predict` calls ``predict`` on an agent's rows and returns its actions only if they are what the env
takes: a pair ``(actions, state)``, the actions real numbers (no string, no complex number, no object), of shape (n,
2) for the n rows given (never one row broadcast to all), finite on the rows whose episode goes on. Anything else, an
exception (``SystemExit`` included), a call longer than the timeout (``SIGALRM`` in the calling thread, where it is
the main one: a forked worker's or the command's own), or a ``fork`` inside the call, is an :class:`AgentFailed` whose
one-line reason names it. A process the agent forks is killed as soon as the call returns (and, should it outlive
that, when the calling process ends: Linux's parent-death signal), and ends at once if it returns into the run. What
the bench then does with a failed agent (:mod:`wmr_bench.episodes`): it stops driving that agent's robots, keeps every
other agent's episodes, and reports the failure with its condition, step and seeds.

The checks cost a few microseconds per call (one ``numpy.asarray``, a dtype and shape test, a finite sum of the
rows, two ``setitimer`` calls), against tens to thousands for a ``predict``: ``benchmarks/guard_cost.py`` measures
their share of a run.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

DEFAULT_TIMEOUT_S = 120.0
"""Longest ``predict`` call allowed by default: an MPC's cold first solve of a chunk of 1024 robots takes tens of
seconds; a classical law's call takes microseconds."""
_CALL: dict[str, Any] = {"active": False, "forked": False, "pid": 0, "children": None}
"""The call under way in this process: whether one is, whether it forked, the calling process's id and its children
before the call's first fork."""


class AgentFailed(RuntimeError):
    """An agent's call that the run cannot use; its message is the reason, one line."""


class _TimedOut(BaseException):
    """Raised by SIGALRM inside a call (a BaseException, so an agent's own ``except Exception`` cannot swallow it)."""


def _children() -> set[int]:
    """The ids of this process's live children (Linux's /proc; an empty set elsewhere)."""
    from pathlib import Path

    found, me = set(), os.getpid()
    for folder in Path("/proc").glob("[0-9]*"):
        with contextlib.suppress(OSError, ValueError, IndexError):
            fields = (folder / "stat").read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == me and fields[0] != "Z":
                found.add(int(folder.name))
    return found


def _before_fork() -> None:
    if _CALL["active"] and not _CALL["forked"]:
        _CALL["forked"], _CALL["children"] = True, _children()


def _end_forked_children() -> None:
    """Kill and reap the children the call forked (those that were not this process's children before it)."""
    for pid in _children() - (_CALL["children"] or set()):
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)


def _after_fork_in_child() -> None:
    if _CALL["active"]:
        _die_with_parent()


def _die_with_parent() -> None:
    """Linux: this process gets SIGKILL when its parent ends (prctl PR_SET_PDEATHSIG); elsewhere nothing."""
    with contextlib.suppress(OSError, AttributeError):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG = 1


_HOOKED = {"done": False}


def _hook_fork() -> None:
    if not _HOOKED["done"] and hasattr(os, "register_at_fork"):
        os.register_at_fork(before=_before_fork, after_in_child=_after_fork_in_child)
        _HOOKED["done"] = True


_ALARM: dict[str, Any] = {"installed": False, "previous": None}


def _on_alarm(signum: int, frame: Any) -> None:
    """SIGALRM: inside a call, its timeout (installed once per process; outside a call, the handler it replaced)."""
    if _CALL["active"]:
        raise _TimedOut
    previous = _ALARM["previous"]
    if callable(previous):
        previous(signum, frame)


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text[:200]}" if text else type(error).__name__


def checked_actions(result: Any, rows: int, live: np.ndarray) -> tuple[np.ndarray, Any]:
    """(actions (rows, 2) float64, state) from what ``predict`` returned; AgentFailed naming what is wrong."""
    if not (isinstance(result, tuple) and len(result) == 2):
        raise AgentFailed(f"predict returned {type(result).__name__}, not (actions, state) as stable-baselines3 does")
    try:
        actions = np.asarray(result[0])
    except Exception as error:  # an object numpy cannot read
        raise AgentFailed(f"predict returned actions numpy cannot read ({_one_line(error)})") from None
    if actions.dtype.kind not in "iuf":
        raise AgentFailed(f"predict returned actions of dtype {actions.dtype} (complex, strings or objects); expected real numbers")
    if actions.shape != (rows, 2):
        raise AgentFailed(f"predict returned actions of shape {actions.shape} for {rows} observations; expected ({rows}, 2)")
    if not math.isfinite(actions.sum()) and not np.isfinite(actions[live]).all():  # an ended robot's row may hold anything
        raise AgentFailed("predict returned a NaN or infinite action")
    return actions, result[1]


def guarded_predict(agent: Any, observation: np.ndarray, state: Any, episode_start: np.ndarray, live: np.ndarray,
                    timeout_s: float | None = DEFAULT_TIMEOUT_S, **extra: Any) -> tuple[np.ndarray, Any]:  # fmt: skip
    """``agent.predict(observation, state, episode_start, deterministic=True, **extra)`` checked (module docstring):
    (actions (n, 2), state), or AgentFailed with the reason. ``live``: (n,) the rows whose episode goes on."""
    if not _HOOKED["done"]:
        _hook_fork()
    timed = bool(timeout_s) and threading.current_thread() is threading.main_thread()  # signals: the main thread only
    if timed and not _ALARM["installed"]:
        _ALARM.update(installed=True, previous=signal.signal(signal.SIGALRM, _on_alarm))
    pid = os.getpid()
    _CALL["active"], _CALL["forked"], _CALL["pid"] = True, False, pid
    try:
        if timed:
            signal.setitimer(signal.ITIMER_REAL, timeout_s)
        result = agent.predict(observation, state=state, episode_start=episode_start, deterministic=True, **extra)
    except _TimedOut:
        raise AgentFailed(f"predict took longer than the timeout of {timeout_s:g} s (--agent-timeout)") from None
    except (Exception, SystemExit) as error:
        raise AgentFailed(f"predict raised {_one_line(error)}") from None
    finally:
        if timed:
            signal.setitimer(signal.ITIMER_REAL, 0)
        if _CALL["forked"] and os.getpid() != pid:  # a process the agent forked, returning into the run: it ends here
            os._exit(0)
        _CALL["active"] = False
    if _CALL["forked"]:
        _end_forked_children()
        raise AgentFailed("predict forked a process (killed); an agent must not fork")
    return checked_actions(result, len(observation), live)


@dataclass(frozen=True)
class Failure:
    """An agent that failed on a condition: where (the step, the chunk's seeds) and why (:class:`AgentFailed`'s reason)."""

    agent: str
    condition: str
    step: int
    seeds: tuple[int | None, ...]
    reason: str

    def row(self) -> dict[str, Any]:
        """As results.json's ``failures`` lists it."""
        return {"agent": self.agent, "condition": self.condition, "step": self.step, "seeds": list(self.seeds), "reason": self.reason}
