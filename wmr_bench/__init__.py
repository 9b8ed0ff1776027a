"""The WMRSlip-v0 benchmark, floor 3 (docs: development, "The map"): what ``wmr bench``, ``wmr paper``, ``wmr tune``,
``wmr compare``, ``wmr front`` and ``wmr pareto`` do; their command lines are in :mod:`wmr_cli`.

Modules: :mod:`~wmr_bench.choices` (validated agent and scenario names; :mod:`~wmr_bench.usage` its UsageError),
:mod:`~wmr_bench.episodes` (runs many episodes at once on the native vector env),
:mod:`~wmr_bench.ranking` (per-condition statistics, ranking and Pareto front), :mod:`~wmr_bench.statistics` (rliable),
:mod:`~wmr_bench.report` (terminal table, CSV, Markdown), :mod:`~wmr_bench.plots` (figures),
:mod:`~wmr_bench.bench` and :mod:`~wmr_bench.paper` (the two runs), :mod:`~wmr_bench.engine` (where the work runs),
:mod:`~wmr_bench.tuning` (``wmr tune``: Optuna), :mod:`~wmr_bench.seeds` (``wmr train --seeds`` on the engine),
:mod:`~wmr_bench.agent_spec` (your own agents: specs, plug-ins, objects), :mod:`~wmr_bench.evaluation`
(``wmr_bench.evaluate``: one agent, one call), :mod:`~wmr_bench.protocol` and :mod:`~wmr_bench.compare`
(result files that merge).
The metrics themselves are defined once, in :mod:`wmr_gym.metrics`; files are written whole or not
at all by :mod:`wmr_files.atomic`.
"""


def __getattr__(name: str):
    if name == "evaluate":  # lazy: importing wmr_bench stays light
        from wmr_bench.evaluation import evaluate

        return evaluate
    raise AttributeError(f"module 'wmr_bench' has no attribute {name!r}")
