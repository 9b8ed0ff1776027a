"""``wmr compare A/results.json B/results.json ...``: its command line (the work is :mod:`wmr_bench.compare`)."""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path
from typing import TextIO

from wmr_bench.choices import check_result_set_folder
from wmr_bench.compare import merge, read
from wmr_bench.usage import UsageError
from wmr_cli.arguments import Parser


def parser() -> Parser:
    p = Parser(prog="wmr compare", description="Rank the agents of several wmr bench result files together: files of one protocol "
               "(env and fingerprint, conditions, seeds, horizon, metrics, intervals, version) merge into the ranking a joint run "
               "would give; a mismatch is refused naming the field.")  # fmt: skip
    p.add_argument("files", nargs="+", help="results.json files of wmr bench runs (or their folders)")
    p.add_argument("--out", type=Path, help="write the merged results.json and results.csv into this folder (replaced whole)")
    return p


def main(argv: list[str] | None = None, stream: TextIO | None = None) -> int:
    from wmr_bench import report
    from wmr_files.atomic import replace_directory_atomically, write_text
    from wmr_files.output_manifest import RESULT_SET, OutputFolderError, exclusive, write_manifest

    stream = stream or sys.stdout
    args = parser().parse_args(sys.argv[1:] if argv is None else argv)
    paths = [str(Path(name) / "results.json") if Path(name).is_dir() else name for name in args.files]
    try:
        if args.out is not None:
            check_result_set_folder(args.out)
        merged = merge([(path, read(path)) for path in paths])
    except UsageError as error:
        print(f"wmr compare: error: {error}", file=sys.stderr)
        return 2
    for entry in merged["merged_from"]:
        print(report.printable(f"{entry['path']}: {', '.join(map(str, entry['agents']))}"), file=stream)
    main_conditions = [c for c in merged["protocol"]["conditions"] if c in merged["protocol"]["scenarios"]]
    print(report.terminal_ranking(merged["ranking"], main_conditions), file=stream)
    if args.out is not None:
        def write_set(folder: Path) -> None:
            write_text(folder / "results.csv", report.episodes_csv(merged["episodes"]))
            write_text(folder / "results.json", json.dumps(merged, indent=1, allow_nan=False) + "\n")
            write_manifest(folder, RESULT_SET, "wmr compare " + shlex.join(sys.argv[1:] if argv is None else argv))

        try:
            with exclusive(args.out):
                check_result_set_folder(args.out)  # the user may have added a file meanwhile
                replace_directory_atomically(args.out, write_set, check=lambda: check_result_set_folder(args.out))
        except (UsageError, OutputFolderError) as error:
            print(f"wmr compare: error: {error}", file=sys.stderr)
            return 2
        print(f"\nwrote results.json and results.csv to {args.out}/", file=stream)
    return 0
