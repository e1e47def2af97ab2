"""``hil decode LOG``: every frame's signals decoded with the DBC, printed or written as CSV.

One line per frame on stdout (time [s], message, ``Signal=value unit``), or with ``--csv OUT`` one
row per frame and one column per selected signal (an existing OUT is kept unless ``--force``;
the LOG is never overwritten). ``--signals`` selects ``Message.Signal`` names
by glob (``WheelFeedback.*``, ``*.Speed*``; repeatable or comma-separated). Frames are decoded as
the ECUs receive them: one the ECUs reject by its E2E protection is marked ``-- rejected: E2E
REASON`` (and left out of the CSV); a frame that is not a message of the DBC (FD, remote, error,
extended, an id not in the DBC, the wrong length) is printed as it is, its id, flags, DLC and data,
when every signal is selected or it is on a selected message's id. A summary line on stderr
counts the frames by kind. A damaged log is decoded up to the damage, then reported on one line
(exit 2).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from hil.cli.options import (
    add_log_scenario_options,
    description,
    log_scenario,
    output_path,
    warning_printer,
)
from hil.cli.outputs import add_force_option, new_log_file, not_the_input

LOG_HELP = "a frame log, in any format python-can reads by suffix (.blf, .asc, .log, .csv, ...)"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "decode",
        help="print or write as CSV every frame's signals, decoded with the DBC",
        description=description(__doc__),
    )
    p.add_argument("log", type=Path, metavar="LOG", help=LOG_HELP)
    add_signals_option(p, required=False)
    p.add_argument(
        "--csv", type=output_path, metavar="OUT", help="write a CSV file instead of printing"
    )
    add_force_option(p, "the --csv OUT")
    add_log_scenario_options(p)
    p.set_defaults(run=run)


def add_signals_option(p: argparse.ArgumentParser, required: bool) -> None:
    """``--signals GLOB`` (repeatable, comma-separated globs allowed), shared with ``hil plot``."""
    p.add_argument(
        "--signals", action="append", default=[], required=required, metavar="GLOB",
        help="Message.Signal names to keep, fnmatch globs, e.g. 'WheelFeedback.*' or '*.E?' "
        "(repeatable or comma-separated" + ("" if required else "; default: every signal") + ")",
    )  # fmt: skip


def signal_patterns(args: argparse.Namespace) -> list[str]:
    """The globs of ``--signals``, every signal when none is given."""
    return [p.strip() for arg in args.signals for p in arg.split(",") if p.strip()] or ["*"]


def run(args: argparse.Namespace) -> int:
    from hil.errors import LogFormatError
    from hil.logs.decode import Decoder, SignalSelection, format_frame, valid, write_csv
    from hil.logs.reader import check_format, read_log
    from hil.sim.node import bus_contract

    check_format(args.log)
    if args.csv is not None:
        not_the_input(args.csv, args.log, "--csv")
        new_log_file(args.csv, args.force, "CSV")
    codec = bus_contract(log_scenario(args, args.log))
    selection = SignalSelection(codec, signal_patterns(args))
    decoder = Decoder(codec, selection)
    frames = decoder.decode(read_log(args.log, warning_printer("decode")))
    rows = None
    try:
        if args.csv is not None:
            with open(args.csv, "w", encoding="utf-8", newline="") as out:
                rows = write_csv(valid(frames), selection.columns, out)
        else:
            for frame in frames:
                print(format_frame(frame))
    except LogFormatError as exc:
        sys.stdout.flush()
        raise LogFormatError(f"{exc}; {decoder.counts()}") from None
    except BrokenPipeError:
        # the reader of stdout went away (``| head``): stop quietly, as other filters do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    written = "" if rows is None else f"; {rows} rows written to {args.csv}"
    print(decoder.counts() + written, file=sys.stderr)
    return 0
