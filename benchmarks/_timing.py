"""Interleaved timing: ratios against a reference measured in the same process, robust to noise."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def seconds_per_call(fn: Callable[[], object], calls: int) -> float:
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - start) / calls


def interleaved(
    candidate: Callable[[], object], reference: Callable[[], object], calls: int, rounds: int = 7
) -> tuple[float, float, float]:
    """(candidate s/call, reference s/call, median ratio) over ``rounds`` alternating rounds; each
    round's times are the best of two runs, so a burst of load on this shared machine hits both."""
    cand, ref, ratios = [], [], []
    for _ in range(rounds):
        c = min(seconds_per_call(candidate, calls) for _ in range(2))
        r = min(seconds_per_call(reference, calls) for _ in range(2))
        cand.append(c)
        ref.append(r)
        ratios.append(c / r)
    return statistics.median(cand), statistics.median(ref), statistics.median(ratios)
