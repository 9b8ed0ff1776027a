"""The ``wmr`` command, the top floor (docs: development, "The map"): the dispatcher (:mod:`wmr_cli.wmr`, the console
script), the parser helpers every subcommand shares (:mod:`wmr_cli.arguments`), and the command lines of ``wmr
compare``, ``wmr distill``, ``wmr front`` and ``wmr pareto``. It imports every package below it; none imports it.
"""
