"""``hil export mcap RUN_DIR``: a run directory as an MCAP file for Foxglove and PlotJuggler.

The channels are those a run writes with ``log.format = ["blf", "mcap"]`` (README, "Looking at
a run"), built from the run's frame log, its ``trace.csv`` (or ``truth.csv``) and its
``scenario.toml``; ``RUN_DIR/run.mcap`` by default. An existing file is kept unless ``--force``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hil.cli.options import (
    add_log_scenario_options,
    description,
    log_scenario,
    output_path,
    warning_printer,
)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "export", help="convert a run directory for other tools (mcap: Foxglove, PlotJuggler)",
        description=description(__doc__),
    )  # fmt: skip
    p.add_argument("format", choices=["mcap"], help="the file format")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a directory hil run wrote")
    p.add_argument("-o", "--out", type=output_path, metavar="FILE",
                   help="the file to write (default: RUN_DIR/run.mcap)")  # fmt: skip
    p.add_argument("--force", action="store_true", help="replace an existing file")
    add_log_scenario_options(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import time

    from hil.errors import LogFormatError
    from hil.export.mcap import export_mcap, frame_log

    if not args.run_dir.is_dir():
        raise LogFormatError(f"{args.run_dir}: not a run directory")
    out = args.out or args.run_dir / "run.mcap"
    if out.exists() and not args.force:
        raise LogFormatError(f"{out} exists: give --force to replace it")
    began = time.perf_counter()
    scenario = log_scenario(args, frame_log(args.run_dir))
    messages = export_mcap(args.run_dir, scenario, out, warning_printer("export"))
    print(f"{out}: {messages} messages in {time.perf_counter() - began:.2f} s", file=sys.stderr)
    return 0
