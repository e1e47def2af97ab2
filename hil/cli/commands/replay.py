"""``hil replay LOG``: replay a frame log onto a bus, or into a fresh ECU and compare.

``--onto --interface I [--channel C]`` sends every frame of the log onto a python-can bus with
its original timing (``--speed`` scales it, ``--loop N`` repeats it, 0 for no end), like
``canplayer``.

``--into tracker|motor [--scenario S] [--set KEY=VALUE] [--seed N]`` feeds, in lockstep and log
time, the frames that ECU received into a fresh one built from the scenario the log was recorded
with, and compares what it sends with what the log says it sent (``motor`` rebuilds the motor
controller with its plant and pose sensor, and compares both nodes' frames). It prints the first
divergence and a summary; exit 0 when identical, 1 when not. A damaged log is replayed up to the
damage, then reported on one line (exit 2).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from hil.cli.commands.decode import LOG_HELP
from hil.cli.options import (
    add_bus_options,
    add_log_scenario_options,
    checked,
    description,
    log_scenario,
    warning_printer,
)

_POSITIVE = checked(float, lambda v: math.isfinite(v) and v > 0.0, "a finite number > 0")
_COUNT = checked(int, lambda v: v >= 0, "a count >= 0")

#: Options of each mode, which the other mode refuses.
_MODE_OPTIONS = {
    "--onto": ("interface", "channel", "bitrate", "speed", "loop", "skip"),
    "--into": ("scenario", "overrides", "seed"),
}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "replay",
        help="replay a frame log onto a bus, or into a fresh ECU and compare its output",
        description=description(__doc__),
    )
    p.add_argument("log", type=Path, metavar="LOG", help=LOG_HELP)
    how = p.add_mutually_exclusive_group(required=True)
    how.add_argument("--onto", action="store_true", help="send the frames onto a bus")
    how.add_argument(
        "--into", choices=("tracker", "motor"), metavar="tracker|motor",
        help="feed a fresh ECU the frames it received and compare what it sends",
    )  # fmt: skip
    onto = p.add_argument_group("--onto")
    add_bus_options(onto)
    onto.add_argument(
        "--speed", type=_POSITIVE, default=None, metavar="X",
        help="playback speed (default 1: the log's timing)",
    )  # fmt: skip
    onto.add_argument(
        "--loop", type=_COUNT, default=None, metavar="N",
        help="play the log N times, 0 for no end (default 1)",
    )  # fmt: skip
    onto.add_argument(
        "--skip", type=_POSITIVE, default=None, metavar="S",
        help="cut gaps longer than S seconds of the log to S (default 60)",
    )  # fmt: skip
    into = p.add_argument_group("--into")
    add_log_scenario_options(into)
    into.add_argument("--seed", type=int, metavar="N", help="same as --set run.seed=N")
    p.set_defaults(run=lambda args: run(args, p))


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    mode, other = ("--into", "--onto") if args.into else ("--onto", "--into")
    for name in _MODE_OPTIONS[other]:
        if getattr(args, name) not in (None, []):
            option = "--set" if name == "overrides" else f"--{name}"
            parser.error(f"{option} applies to {other}, not {mode}")
    return replay_into(args) if args.into else replay_onto(args, parser)


def replay_into(args: argparse.Namespace) -> int:
    from hil.logs.reader import read_frames
    from hil.logs.replay_into import replay_into

    scenario = log_scenario(args, args.log, {"seed": "run.seed"})
    frames, damage = read_frames(args.log, warning_printer("replay"))
    if damage is not None and not frames:
        raise damage
    result = replay_into(frames, args.into, scenario, complete=damage is None)
    if result.first is not None:
        print(f"first divergence: {result.first}")
    print(result.summary())
    sys.stdout.flush()
    if damage is not None:
        raise damage
    return 0 if result.identical else 1


def replay_onto(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from hil.can.bus import closing, open_bus
    from hil.errors import LogFormatError
    from hil.logs.reader import check_format
    from hil.logs.replay_onto import Player

    if args.interface is None:
        parser.error("--onto needs --interface I (a python-can interface: socketcan, virtual, ...)")
    check_format(args.log)
    speed = 1.0 if args.speed is None else args.speed
    loops = 1 if args.loop is None else args.loop
    skip = 60.0 if args.skip is None else args.skip
    with closing(open_bus(args.interface, args.channel, args.bitrate)) as bus:
        player = Player(bus, speed=speed, skip=skip, warn=warning_printer("replay"))
        try:
            player.play(str(args.log), loops)
        except KeyboardInterrupt:
            print(_played(player, args) + " (interrupted)")
            return 130
        except LogFormatError:
            print(_played(player, args))
            sys.stdout.flush()
            raise
    print(_played(player, args))
    return 0


def _played(player, args: argparse.Namespace) -> str:
    late = {k: v * 1e3 for k, v in player.lateness_stats().items()}
    where = f"{args.interface} {args.channel}" if args.channel is not None else args.interface
    loops = f"{player.loops} loop" + ("" if player.loops == 1 else "s")
    return (
        f"replayed {player.frames} frames ({loops}) onto {where} at speed {player.speed:g}: "
        f"late p50 {late['p50']:.3f} ms, p99 {late['p99']:.3f} ms, max {late['max']:.3f} ms; "
        f"{player.tx_errors} refused by the bus"
    )
