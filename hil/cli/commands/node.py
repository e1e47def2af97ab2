"""``hil node tracker|sim``: one part of the robot, in real time, on any python-can interface.

``tracker`` runs the tracker ECU alone (reference, estimator, control law) against whatever is on
the bus: a real robot's motor controllers and pose source. ``sim`` runs the simulated robot - the
motor-controller ECU, the plant and the pose sensor - for testing a real tracker. Both run until
``--duration`` (default: the scenario's ``run.duration``) or Ctrl-C / SIGTERM, then shut the bus
down, close the frame log, write ``summary.json`` and print one line.

The sim starts its clock at the tracker's first frame (the start handshake of
:mod:`hil.sim.handshake`), waiting at most ``--wait`` seconds, so that both end together. The
tracker warns on stderr when it becomes degraded (no pose, or the drive lost) and when it
recovers (:mod:`hil.sim.watch`). Exit codes: 0 finished; 1 the sim's tracker never came, or the
tracker never had a pose or was degraded longer than ``--max-degraded``; 2 a user error or the
bus lost; 130 Ctrl-C or SIGTERM.

Interfaces are python-can's, by name: ``--interface socketcan --channel can0`` (or ``vcan0``),
``--interface remote --channel ws://127.0.0.1:PORT/`` (a bus shared across processes, see
``hil bus serve``), or any vendor interface python-can knows.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from hil.cli.options import (
    BUS_OPTIONS,
    add_bus_options,
    add_live_option,
    add_overrides,
    add_plan_cache_option,
    add_scenario_argument,
    checked,
    description,
    open_live,
    output_path,
    scenario_overrides,
    warn_ignored,
)
from hil.cli.outputs import (
    add_force_option,
    drop_if_empty,
    dropped_if_left_empty,
    made_for_the_run,
    new_log_file,
    run_directory,
)

if TYPE_CHECKING:
    from hil.scenario.sections import Scenario
    from hil.sim.handshake import StartHandshake
    from hil.sim.node import BusFactory, Node
    from hil.sim.summary import RunSummary
    from hil.sim.watch import TrackerWatch

#: The options that stand for scenario keys.
_OPTIONS = {**BUS_OPTIONS, "duration": "run.duration"}

#: [s] defaults of --wait (sim) and --max-degraded (tracker).
WAIT = 30.0
MAX_DEGRADED = 3.0

_SECONDS = checked(float, lambda v: math.isfinite(v) and v >= 0.0, "a time >= 0 s")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "node", help="run the tracker or the simulated robot in real time on a CAN interface",
        description=description(__doc__),
    )  # fmt: skip
    p.add_argument("role", choices=("tracker", "sim"), help="which part of the robot to run")
    add_scenario_argument(p)
    add_bus_options(p, default="the scenario's [bus]")
    p.add_argument(
        "--duration", type=float, metavar="S",
        help="stop after S seconds (default: the scenario's run.duration)",
    )  # fmt: skip
    p.add_argument(
        "--wait", type=_SECONDS, metavar="S",
        help=f"sim: wait at most S seconds for the tracker's first frame before starting "
        f"(default {WAIT:g}; 0 starts at once)",
    )  # fmt: skip
    p.add_argument(
        "--max-degraded", type=_SECONDS, metavar="S",
        help=f"tracker: exit 1 when degraded (no pose, drive lost) for longer than S seconds "
        f"at a stretch (default {MAX_DEGRADED:g})",
    )  # fmt: skip
    p.add_argument(
        "--log",
        type=output_path,
        metavar="FILE",
        help="frame log (.blf, .asc, .log, .csv, .mf4)",
    )
    p.add_argument("--out", type=output_path, metavar="DIR", help="directory of trace and summary")
    add_force_option(p, "the outputs of a previous node in --out DIR, and the --log FILE")
    add_overrides(p, "override a scenario key (repeatable)")
    add_plan_cache_option(p)
    add_live_option(p)
    p.add_argument("--quiet", action="store_true", help="no summary line when it finishes")
    p.set_defaults(run=lambda args: run(args, p))


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from hil.can.bus import open_bus
    from hil.can.recorder import log_path
    from hil.errors import BusError
    from hil.scenario.loader import load_scenario
    from hil.sim.clock import WallClock
    from hil.sim.handshake import StartTimeoutError
    from hil.sim.run import run_node

    other, owner = ("max_degraded", "tracker") if args.role == "sim" else ("wait", "sim")
    if getattr(args, other) is not None:
        parser.error(f"--{other.replace('_', '-')} applies to hil node {owner}, not {args.role}")
    overrides = scenario_overrides(args, _OPTIONS)
    scenario = load_scenario(args.scenario, overrides)
    warn_ignored("node", scenario, args.scenario, overrides)
    interface, channel = scenario.bus.interface, scenario.bus.channel
    bitrate = None if interface == "virtual" else scenario.bus.bitrate  # virtual has none
    log = None if args.log is None else log_path(args.log)
    if log is not None:
        new_log_file(log, args.force)
    open_bus(interface, channel, bitrate).shutdown()  # fail early, with a one-line error
    made_here = made_for_the_run(args.out)
    out = run_directory(args.out, f"node-{args.role}", args.force, f"hil node {args.role}",
                        [Path(args.scenario)], [] if log is None else [log])  # fmt: skip
    hooks = _hooks(args, scenario, lambda: open_bus(interface, channel, bitrate))
    clock = WallClock()
    live = open_live(f"node {args.role}", args.live)
    with dropped_if_left_empty(out, made_here):
        try:
            summary = run_node(scenario, (args.role,), out, lambda: open_bus(interface, channel,
                               bitrate), clock=clock, channel_name=channel, frames_path=log,
                               hooks=hooks, views=[] if live is None else [live])  # fmt: skip
            code = 0
        except KeyboardInterrupt:  # Ctrl-C or SIGTERM (hil.cli.main)
            summary, code = None, 130
        except StartTimeoutError as exc:  # no tracker came (the summary is written)
            print(f"hil node sim: waited {hooks.handshake_time():.1f} s for the tracker in vain: "
                  f"{exc} on {interface} {channel}; start hil node tracker on this bus, or give "
                  f"--wait 0 to start alone; outputs in {out}", file=sys.stderr)  # fmt: skip
            return 1
        except BusError as exc:  # the bus failed under the node (hil.can.bus.GuardedBus)
            if not (out / "summary.json").exists():
                raise  # while the node was being built: nothing ran, nothing is kept
            raise BusError(
                f"{exc}; the frame log so far is closed and the summary written, outputs in {out}"
            ) from None
        finally:
            if live is not None:
                live.close()
    if not (out / "summary.json").exists():
        drop_if_empty(out, made_here)
        print(f"hil node {args.role}: stopped before it started", file=sys.stderr)
        return 130
    summary = summary or _read_summary(out)
    failure = hooks.failure(summary)
    head = ("stopped" if code else "failed" if failure else "finished") + (
        f" after {summary.duration:.1f} s on {interface} {channel}"
    )
    line = "; ".join([head, *hooks.report(summary, clock.origin), *failure, f"outputs in {out}"])
    if failure or code or not args.quiet:
        print(f"hil node {args.role}: {line}", file=sys.stderr if failure else sys.stdout)
    return code or (1 if failure else 0)


def _read_summary(out: Path) -> RunSummary:
    from hil.sim.summary import RunSummary

    return RunSummary.read(out / "summary.json")


def _hooks(args: argparse.Namespace, scenario: Scenario, open_bus: BusFactory) -> _NodeHooks:
    """The hooks of the node of ``args.role``: the sim's start handshake (unless ``--wait 0``),
    the tracker's watch (warnings on stderr)."""
    from hil.sim.handshake import StartHandshake
    from hil.sim.watch import TrackerWatch

    def warn(text: str) -> None:
        print(f"hil node tracker: warning: {text}", file=sys.stderr, flush=True)

    if args.role == "tracker":
        watch = TrackerWatch(warn, scenario.estimator.timeout)
        return _NodeHooks(None, watch, MAX_DEGRADED if args.max_degraded is None
                          else args.max_degraded)  # fmt: skip
    wait = WAIT if args.wait is None else args.wait
    return _NodeHooks(StartHandshake(open_bus, wait) if wait > 0 else None, None, 0.0)


class _NodeHooks:
    """The start handshake (sim) and the degraded watch (tracker) of ``hil node``: the
    :class:`hil.sim.run.RunHooks` of its run, and what they found, as parts of its one line."""

    def __init__(
        self, handshake: StartHandshake | None, watch: TrackerWatch | None, max_degraded: float
    ) -> None:
        self.handshake = handshake
        self.watch = watch
        self.max_degraded = max_degraded
        self.node: Node | None = None

    def before_start(self, node: Node) -> None:
        self.node = node
        if self.handshake is not None:
            self.handshake(node)

    def after_tracker_tick(self, node: Node, t: float) -> None:
        if self.watch is not None and node.tracker is not None:
            self.watch.update(node.tracker, t)

    def handshake_time(self) -> float:
        """[s] how long the sim waited for the tracker."""
        return 0.0 if self.handshake is None else self.handshake.waited or 0.0

    def report(self, summary: RunSummary, origin: float) -> list[str]:
        """What the one line says of the handshake, the watchdog (sim) and the degraded
        time (tracker); ``origin`` is the clock's Unix time at the start."""
        from hil.sim.watch import first_watchdog_trip

        parts = []
        if self.handshake is not None:
            parts.append(f"waited {self.handshake_time():.1f} s for the tracker")
        motor = None if self.node is None else self.node.motor
        if motor is not None:
            first = first_watchdog_trip(motor)
            trips = motor.watchdog_trips
            parts.append("watchdog never tripped" if first is None else
                         f"watchdog tripped {trips} time{'s' if trips != 1 else ''}, first at "
                         f"{first - origin:.2f} s")  # fmt: skip
        watch = self.watch
        if watch is not None and watch.first_pose is not None and summary.tracker is not None:
            fraction = summary.tracker.degraded_fraction * 100
            longest = watch.longest
            parts.append(f"degraded {fraction:.1f} % of the time" + (
                f", longest {longest:.1f} s from {watch.longest_from:.2f} s" if longest else ""
            ))  # fmt: skip
        return parts

    def failure(self, summary: RunSummary) -> list[str]:
        """Why the tracker failed (exit code 1), or nothing."""
        watch = self.watch
        if watch is None:
            return []
        if watch.first_pose is None:
            return [f"no pose measurement in {summary.duration:.1f} s: is the robot (hil node "
                    f"sim, or its pose source) on the bus?"]  # fmt: skip
        if watch.longest > self.max_degraded:
            return [f"lost the robot for {watch.longest:.1f} s from {watch.longest_from:.2f} s "
                    f"(degraded longer than --max-degraded {self.max_degraded:g} s)"]  # fmt: skip
        return []
