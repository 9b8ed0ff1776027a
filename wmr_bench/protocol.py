"""The protocol of a result set: everything two ``results.json`` files must share for their agents to be ranked together.

A results.json (schema 3 and later) carries it as its ``protocol`` block:

==================== ==========================================================================================
field                what
==================== ==========================================================================================
``version``          of this block (:data:`VERSION`)
``env_id``           the registered env every condition ran on
``env_fingerprint``  SHA-256 of the env's whole configuration and observation layout (``wmr_gym.fingerprint.fingerprint``
                     of the env id's registered kwargs): a changed default, stressor or layout changes it
``scenarios``        the scenarios ranked (the main tables)
``conditions``       every condition's name, in run order (scenario, difficulty sweep, stressor sweeps)
``seeds``            the held-out seeds of the random scenario's conditions (deterministic scenarios: one episode)
``dt``, ``horizon_steps`` the control period [s] and the periods of a full episode
``metrics``          the per-episode numbers ranked (``wmr_gym.metrics.METRICS``, compute time)
``divergence``       the rule for an episode that ended before its horizon
``intervals``        confidence, method and resamples of every interval (``wmr_gym.metrics.mean_ci``)
``metrics_version``  the wmr-gym version that computed the metrics and intervals
==================== ==========================================================================================

:func:`mismatch` names the first field in which two protocols differ. The compute time per step is
measured, not computed: it is the one ranked number two equal protocols do not make equal.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

VERSION = 1
DIVERGENCE = ("an episode terminated before the horizon (|e| > max_position_error) is flagged diverged and each |e_i| is held at its "
              "last value to t_f before integrating (wmr_gym.metrics.hold_to_horizon)")  # fmt: skip


def protocol(settings: dict[str, Any], env_id: str, conditions: Sequence[str]) -> dict[str, Any]:
    """The ``protocol`` block of a run from its results.json ``settings`` block and its conditions' names."""
    import gymnasium

    from wmr_bench.ranking import RANKED
    from wmr_files import provenance
    from wmr_gym.fingerprint import fingerprint

    return {
        "version": VERSION,
        "env_id": env_id,
        "env_fingerprint": fingerprint(dict(gymnasium.spec(env_id).kwargs)),
        "scenarios": list(settings["scenarios"]),
        "conditions": list(conditions),
        "seeds": list(settings["seeds"]),
        "dt": settings["dt"],
        "horizon_steps": settings["horizon_steps"],
        "metrics": list(RANKED),
        "divergence": DIVERGENCE,
        "intervals": {"confidence": settings["confidence"], "method": settings["ci_method"]},
        "metrics_version": provenance.package_version("wmr-gym"),
    }


def mismatch(first: dict[str, Any], second: dict[str, Any]) -> str | None:
    """The first protocol field whose values differ, with both values shortened, or None when the protocols are equal."""
    for key in dict.fromkeys([*first, *second]):
        if first.get(key) != second.get(key):
            return f"protocol field {key!r} differs: {_short(first.get(key))} vs {_short(second.get(key))}"
    return None


def _short(value: Any, limit: int = 60) -> str:
    if isinstance(value, list) and len(value) > 3 and all(isinstance(item, int) for item in value):
        contiguous = value == list(range(value[0], value[0] + len(value)))
        text = f"{value[0]}..{value[-1]} ({len(value)})" if contiguous else repr(value)
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
