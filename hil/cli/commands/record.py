"""``hil record OUT``: record every frame of a live bus into a log, in any format of the recorder.

A thin wrapper over python-can: ``can.Notifier`` feeds the frames of a bus opened by name
(``--interface``, ``--channel``, ``--bitrate``) to :class:`hil.can.recorder.Recorder`, which
writes them with python-can's writer for the suffix of OUT (``.blf``, ``.asc``, ``.log``,
``.csv``) under one logical channel name (``--channel-name``, default ``can0``), and counts them
per DBC message. It records for ``--duration`` seconds, or until Ctrl-C or SIGTERM (exit code
130); either way the file is flushed and closed and a summary line printed. (``python -m
can.logger -i I -c C -f OUT`` writes python-can's formats too, but without a duration, the
per-message counts and the bus load.)

With ``--scenario`` (and ``--set``), the scenario the recorded nodes run is written, every key
resolved, as ``scenario.toml`` beside OUT before recording starts, where ``hil decode``, ``plot``,
``replay`` and ``export`` find it; frames are then counted per message of its bus contract (its
drive profile).

OUT must not exist (``--force`` overwrites it, and the ``scenario.toml`` beside it) and its
directory must.
"""

from __future__ import annotations

import argparse
import math
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

from hil.cli.options import (
    POSITIVE_SECONDS,
    add_bus_options,
    add_overrides,
    description,
    output_path,
)
from hil.cli.outputs import add_force_option, new_log_file

if TYPE_CHECKING:
    from hil.can.codec import Codec
    from hil.can.recorder import Recorder


def _channel_name(text: str) -> str:
    import can

    number = can.util.channel2int(text)  # what BLF and ASC write: the name's trailing number
    if number is not None and not 0 <= number < 65535:
        raise argparse.ArgumentTypeError(
            f"channel name {text!r} ends in {number}, expected a number 0..65534 (BLF keeps a "
            f"16-bit channel), e.g. can0"
        )
    return text


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "record",
        help="record a live bus into a frame log (.blf, .asc, .log, .csv, .mf4)",
        description=description(__doc__),
    )
    p.add_argument(
        "out",
        type=output_path,
        metavar="OUT",
        help="the log file; its suffix is the format (.blf when it has none)",
    )
    add_bus_options(p, interface_required=True)
    p.add_argument("--duration", type=POSITIVE_SECONDS, metavar="S", help="stop after S seconds")
    p.add_argument(
        "--channel-name", type=_channel_name, default="can0", metavar="NAME",
        help="logical channel written for every frame (default can0: channel 1 in BLF and ASC)",
    )  # fmt: skip
    p.add_argument(
        "--scenario", default=None, metavar="NAME|FILE.toml",
        help="the scenario the recorded nodes run, written as scenario.toml beside OUT",
    )  # fmt: skip
    add_overrides(p, "its overrides (as hil run --set; repeatable; without --scenario: default's)")
    add_force_option(p, "OUT")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import can

    from hil.can.bus import closing, open_bus
    from hil.can.recorder import FLUSH_INTERVAL, Recorder, log_path
    from hil.errors import BusError

    out = log_path(args.out)
    new_log_file(out, args.force)
    codec = _write_scenario(args, out.parent / "scenario.toml")
    interrupted = False
    lost = _BusLost()
    with (
        closing(open_bus(args.interface, args.channel, args.bitrate)) as bus,
        Recorder(out, channel_name=args.channel_name, codec=codec, bitrate=args.bitrate,
                 flush_interval=FLUSH_INTERVAL) as recorder,
    ):  # fmt: skip
        start = time.perf_counter()
        notifier = can.Notifier(bus, [recorder, lost], timeout=0.05)
        try:  # the duration, Ctrl-C/SIGTERM or a lost bus
            _record_until(lost.failed, args.duration, recorder)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            notifier.stop()
        elapsed = time.perf_counter() - start
    where = f"{args.interface} {args.channel}" if args.channel is not None else args.interface
    if isinstance(lost.error, BusError):  # the bus failed (hil.can.bus.GuardedBus)
        raise BusError(
            f"{lost.error} after {elapsed:.2f} s; the {recorder.frames} frames received are in "
            f"{recorder.path}"
        )
    if lost.error is not None:  # writing the log failed: say so as any file error
        raise lost.error
    counts = ", ".join(f"{n} {c}" for n, c in sorted(recorder.counts.items())) or "none"
    load = recorder.busload.load(elapsed) * 100 if elapsed > 0 else 0.0
    print(
        f"recorded {recorder.frames} frames ({counts}) from {where} in {elapsed:.2f} s into "
        f"{recorder.path}; bus load {load:.1f} %" + (" (interrupted)" if interrupted else "")
    )
    return 130 if interrupted else 0


def _write_scenario(args: argparse.Namespace, path: Path) -> Codec | None:
    """With ``--scenario`` or ``--set``: write the scenario, resolved, to ``path`` (the
    ``scenario.toml`` that :func:`hil.cli.options.log_scenario` looks for) and return its
    bus contract; else None (the packaged DBC).

    Raises
    ------
    ScenarioError
        The scenario does not load.
    OutputError
        ``path`` exists and ``--force`` was not given.
    """
    if args.scenario is None and not args.overrides:
        return None
    from hil.errors import OutputError
    from hil.scenario.loader import load_scenario
    from hil.sim.node import bus_contract

    scenario = load_scenario(args.scenario or "default", args.overrides)
    if path.exists() and not args.force:
        raise OutputError(
            f"{path}: a scenario is already beside the log; record into another directory, or "
            "add --force to overwrite it"
        )
    path.write_text(scenario.to_toml(), encoding="utf-8")
    return bus_contract(scenario)


def _record_until(failed: threading.Event, duration: float | None, recorder: Recorder) -> None:
    """Wait until ``duration`` [s] has passed (None: for ever) or ``failed`` is set, flushing
    the log every ``recorder.flush_interval`` meanwhile, so that a recorder killed outright
    (``kill -9``) loses at most the last interval of frames."""
    end = math.inf if duration is None else time.monotonic() + duration
    interval = recorder.flush_interval or math.inf
    while (left := end - time.monotonic()) > 0 and not failed.wait(min(left, interval)):
        recorder.flush_if_due()


class _BusLost:
    """A ``can.Notifier`` listener that notes the first error of its thread (the bus failing, a
    remote server gone, say; or the log failing to be written) and sets :attr:`failed`, so the
    recording ends at once, without a traceback."""

    def __init__(self) -> None:
        self.error: Exception | None = None
        self.failed = threading.Event()

    def __call__(self, msg: object) -> None:
        """Frames are the recorder's business."""

    def on_error(self, exc: Exception) -> None:
        if self.error is None:
            self.error = exc
        self.failed.set()
