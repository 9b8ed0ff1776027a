"""The WMRSlip-v0 benchmark: the ``wmr`` command (``bench``, ``paper``, ``train``).

Modules: :mod:`~wmr_bench.choices` (validated agent and scenario names),
:mod:`~wmr_bench.episodes` (runs many episodes at once on the native vector env),
:mod:`~wmr_bench.ranking` (per-condition statistics, ranking and Pareto front),
:mod:`~wmr_bench.report` (terminal table, CSV, Markdown), :mod:`~wmr_bench.plots` (figures),
:mod:`~wmr_bench.bench` and
:mod:`~wmr_bench.paper` (the two commands), :mod:`~wmr_bench.cli` (argument parsing).
The metrics themselves are defined once, in :mod:`wmr_gym.metrics`; files are written whole or not
at all by :mod:`wmr_gym.atomic`.
"""
