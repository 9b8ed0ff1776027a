"""The files wmr-gym's commands write and read: written whole or not at all (:mod:`wmr_files.atomic`), the
manifest of a command's output folder (:mod:`wmr_files.output_manifest`), strict JSON and digests
(:mod:`wmr_files.data_files`), and the versions, machine and git commit a result records (:mod:`wmr_files.provenance`).

Floor 0 beside :mod:`wmr_gym` (docs: development, "The map"): it imports nothing of this project, and the
environment never imports it.
"""
