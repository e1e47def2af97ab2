"""``hil run``: run a scenario in lockstep on a virtual CAN bus and write its outputs.

With ``--realtime`` the same run follows the wall clock instead of a simulated one.

Outputs go to ``--out DIR`` (default ``runs/<scenario>-<timestamp>/``): ``frames.<fmt>``,
``trace.csv``, ``summary.json`` and the plots ``path.png``, ``errors.png``, ``inputs.png``,
``wheels.png`` (not with ``--no-plots``). A DIR that is not empty is refused unless ``--force``
(see :mod:`hil.cli.outputs`).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from hil.cli.options import (
    RUN_OPTIONS,
    add_live_option,
    add_overrides,
    add_plan_cache_option,
    add_run_options,
    add_scenario_argument,
    description,
    open_live,
    output_path,
    scenario_overrides,
    warn_ignored,
)
from hil.cli.outputs import (
    add_force_option,
    dropped_if_left_empty,
    made_for_the_run,
    run_directory,
)

if TYPE_CHECKING:
    from hil.report.plot_workers import PlotWorkers

#: The keys ``hil run`` ignores, and why.
LOCKSTEP_IGNORES = {
    key: "hil run runs on a private virtual bus (use hil node for a CAN interface)"
    for key in ("bus.interface", "bus.channel")
}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "run",
        help="run a scenario in lockstep (default: the built-in 'default')",
        description=description(__doc__),
    )
    add_scenario_argument(p)
    p.add_argument("--out", type=output_path, metavar="DIR", help="output directory")
    add_force_option(p, "the outputs of a previous run in --out DIR")
    add_overrides(p, "override a scenario key with a TOML value (repeatable), e.g. run.duration=20")
    add_run_options(p)
    add_plan_cache_option(p)
    p.add_argument(
        "--realtime", action="store_true",
        help="run against the wall clock (ECUs sleep to absolute deadlines); summary.json "
        "gains per-task timing",
    )  # fmt: skip
    add_live_option(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary line")
    p.add_argument(
        "--no-plots",
        action="store_true",
        help="write no plots (a CI job that reads summary.json needs none)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hil.report.plot_workers import PlotWorkers

    # the plot workers first, so that they import matplotlib while this process imports the rest
    plots = not args.no_plots
    with PlotWorkers(fork=not args.realtime) if plots else contextlib.nullcontext() as painter:
        return _run(args, painter)


def _run(args: argparse.Namespace, painter: PlotWorkers | None) -> int:
    from hil.cli.progress import ProgressBar
    from hil.errors import ParameterError
    from hil.scenario.loader import load_scenario
    from hil.sim.clock import SimClock, WallClock
    from hil.sim.run import run_lockstep

    if args.live is not None and not args.realtime:
        raise ParameterError("--live needs --realtime: a lockstep run is over before a viewer "
                             "connects (open its run.mcap instead)")  # fmt: skip
    overrides = scenario_overrides(args, RUN_OPTIONS)
    scenario = load_scenario(args.scenario, overrides)
    warn_ignored("run", scenario, args.scenario, overrides, LOCKSTEP_IGNORES)
    made_here = made_for_the_run(args.out)
    out = run_directory(args.out, scenario.name, args.force, "hil run", [Path(args.scenario)])
    _announce_a_long_run(scenario, args.realtime, args.quiet)
    bar = ProgressBar(scenario.run.duration, f"hil run {scenario.name}",
                      enabled=False if args.quiet else None)  # fmt: skip
    try:
        with dropped_if_left_empty(out, made_here), contextlib.ExitStack() as stack:
            live = open_live("run", args.live)
            views = [] if live is None else [stack.enter_context(live)]
            with bar:
                clock = WallClock() if args.realtime else SimClock()
                summary = run_lockstep(scenario, out, on_progress=bar.update,
                                       plots=painter is not None, clock=clock, views=views,
                                       painter=painter)  # fmt: skip
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM (hil.cli.main)
        if painter is not None:
            painter.close(wait=0.0)  # no figure drawn after the command has ended
        print(f"hil run: interrupted {_reached(out, scenario.run.duration)}", file=sys.stderr)
        return 130
    tracking = summary.tracking
    if tracking is None:
        print(
            f"hil run: warning: the tracker never received a pose measurement in "
            f"{scenario.run.duration:g} s, so nothing was tracked: no trace rows, no tracking "
            f"metrics, no plots; outputs in {out}",
            file=sys.stderr,
        )
    elif not args.quiet:
        print(
            f"{scenario.name}: {scenario.run.duration:g} s in {summary.wall_time:.2f} s "
            f"({summary.setup_time:.2f} s setup, then {summary.realtime_factor:.0f}x real "
            f"time); RMS position error "
            f"{tracking.rms_position_error * 1e3:.1f} mm, after settling "
            f"{tracking.rms_position_error_after_settle * 1e3:.1f} mm; "
            f"watchdog trips {summary.firmware.watchdog_trips if summary.firmware else 0}; "
            f"outputs in {out}",
            file=sys.stdout,
        )
    return 0


def _reached(out: Path, duration: float) -> str:
    """Where an interrupted run got to, from its summary (none: it had not started)."""
    from hil.sim.summary import RunSummary

    path = out / "summary.json"
    if not path.is_file():
        return "before the run started"
    summary = RunSummary.read(path)
    if not summary.interrupted:
        return f"after the run, while its plots were drawn: the run is whole in {out}"
    return f"at t = {summary.duration:.2f} s of {duration:g} s; what ran is in {out}"


#: [s] a run expected to take longer than this says so before it starts.
LONG_RUN = 30.0


def _announce_a_long_run(scenario, realtime: bool, quiet: bool) -> None:
    """One line on stderr before a run expected to take more than :data:`LONG_RUN`."""
    from hil.sim.node import estimated_loop_time

    seconds = scenario.run.duration if realtime else estimated_loop_time(scenario)
    if seconds > LONG_RUN and not quiet:
        how = "in real time" if realtime else "in lockstep, roughly"
        print(
            f"hil run: {scenario.run.duration:g} s of simulated time take {_span(seconds)} "
            f"{how}; Ctrl-C stops it and keeps what ran",
            file=sys.stderr,
        )


def _span(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.0f} min" if seconds < 7200 else f"{seconds / 3600:.1f} h"
