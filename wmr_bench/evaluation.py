"""One call to benchmark one agent: ``wmr_bench.evaluate(agent, scenario="random", episodes=100)``.

It runs exactly what ``wmr bench --agent NAME=... --scenarios SCENARIO --episodes N --difficulties 1`` runs for
that agent (:func:`wmr_bench.bench.run_bench`, with nothing written): the held-out seeds from 100000, the env's
horizon, the divergence rule and the 95% BCa intervals, so its episode rows equal the command line's bit for
bit (the measured compute time aside). It returns the results.json document: ``episodes`` (the rows),
``ranking`` (per condition, the agent's entry: means and intervals of every metric), ``protocol``; saved with
``json.dump`` it is a results.json that ``wmr compare`` ranks beside the shipped agents' results.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import Any

from wmr_bench.bench import DEFAULT_EPISODES, DEFAULT_SEED, BenchSettings, run_bench
from wmr_bench.choices import check_scenarios
from wmr_gym import ENV_ID


def evaluate(agent: Any, scenario: str | Sequence[str] = "random", episodes: int = DEFAULT_EPISODES, seed: int = DEFAULT_SEED, *,
             name: str = "mine", env_id: str = ENV_ID) -> dict[str, Any]:  # fmt: skip
    """``agent`` (any target of :mod:`wmr_bench.agent_spec`: a controller class or instance, a function, a torch module,
    or a ``module:attr`` spec) on ``scenario`` (one name or several), ``episodes`` held-out seeds from ``seed``.

    :return: the results.json document (see the module docstring); ``document["ranking"][condition][0]`` is the entry.
    :raises wmr_bench.usage.UsageError: a bad agent (checked before any episode) or setting, with a one-line message.
    """
    scenarios = check_scenarios([scenario] if isinstance(scenario, str) else list(scenario))
    settings = BenchSettings(agents={name: agent}, scenarios=scenarios, episodes=episodes, seed=seed, difficulties=[1.0],
                             env_id=env_id, out=None, progress=False, command=f"wmr_bench.evaluate({name!r})")  # fmt: skip
    return run_bench(settings, stream=io.StringIO())
