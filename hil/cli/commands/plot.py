"""``hil plot LOG --signals GLOB``: decoded signals of a frame log over time, one subplot per unit.

``--signals`` selects ``Message.Signal`` names by glob as in ``hil decode``; the PNG goes to
``--out`` (default: the log's path with the suffix ``.png``). Only frames the ECUs accept are
drawn. A damaged log is plotted up to the damage, then reported on one line (exit 2). Nothing to
draw (no frame of the selected signals), or more units than subplots fit, is one line and exit
2, and no file is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hil.cli.commands.decode import LOG_HELP, add_signals_option, signal_patterns
from hil.cli.options import (
    add_log_scenario_options,
    description,
    figure_path,
    log_scenario,
    warning_printer,
)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "plot",
        help="plot signals of a frame log over time (PNG)",
        description=description(__doc__),
    )
    p.add_argument("log", type=Path, metavar="LOG", help=LOG_HELP)
    add_signals_option(p, required=True)
    p.add_argument(
        "--out",
        type=figure_path,
        metavar="PNG",
        help="output image (default: LOG with the suffix .png)",
    )
    add_log_scenario_options(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hil.errors import LogFormatError
    from hil.logs.decode import DecodedFrame, Decoder, SignalSelection, valid
    from hil.logs.errors import PlotError
    from hil.logs.reader import check_format, read_log
    from hil.logs.signal_plots import collect, plot_signals
    from hil.sim.node import bus_contract

    check_format(args.log)
    codec = bus_contract(log_scenario(args, args.log))
    selection = SignalSelection(codec, signal_patterns(args))
    decoder = Decoder(codec, selection)
    frames: list[DecodedFrame] = []
    damage = None
    try:
        frames.extend(valid(decoder.decode(read_log(args.log, warning_printer("plot")))))
    except LogFormatError as exc:
        damage = LogFormatError(f"{exc}; {decoder.counts()}")
    out = args.out or args.log.with_suffix(".png")
    series = collect(frames)
    if not series:
        if damage is not None:
            raise damage
        raise PlotError(f"{args.log}: no frame of the selected signals, nothing plotted "
                        f"({decoder.counts()})")  # fmt: skip
    plot_signals(series, selection.columns, out, title=str(args.log))
    print(f"{len(series)} signals from {len(frames)} frames plotted to {out}; {decoder.counts()}")
    if damage is not None:
        raise damage
    return 0
