"""What the sub-commands share: the one-line parser, argparse value checks, and the options that
several commands take, declared once (``--set``, ``--seed``/``--duration``, the bus options)."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (no usage dump) and exit with code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def description(doc: str | None) -> str:
    """The first paragraph of a command module's docstring as ``--help`` shows it: plain text
    (reStructuredText's ````literal```` marks dropped)."""
    return (doc or "").split("\n\n")[0].replace("``", "")


def checked(kind: type, ok: Callable[[Any], bool], what: str) -> Callable[[str], Any]:
    """An argparse type: ``kind(text)`` when ``ok`` of it, else a one-line error naming ``what``."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            value = None
        if value is None or not ok(value):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value

    return parse


def warning_printer(command: str) -> Callable[[str], None]:
    """A ``warn`` callback (e.g. of :func:`hil.logs.reader.read_log`) that prints each warning as
    one line ``hil COMMAND: warning: TEXT`` on stderr, after what stdout holds so far."""

    def warn(text: str) -> None:
        sys.stdout.flush()
        print(f"hil {command}: warning: {text}", file=sys.stderr, flush=True)

    return warn


def scenario_overrides(args: argparse.Namespace, options: Mapping[str, str]) -> list[str]:
    """``--set`` items (``args.overrides``), then each of ``options`` (option name -> scenario
    key, e.g. ``{"seed": "run.seed"}``) that was given, as an override of its key."""
    from hil.scenario.toml_io import toml_value  # here: hil --help needs no TOML machinery

    given = ((key, getattr(args, name, None)) for name, key in options.items())
    own = [f"{key}={toml_value(value)}" for key, value in given if value is not None]
    return [*(args.overrides or []), *own]


def output_path(text: str) -> Path:
    """An argparse type: a non-empty file or directory path to write."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a path, got an empty string")
    return Path(text)


def figure_path(text: str) -> Path:
    """An argparse type: a path to write a figure to, its suffix a format matplotlib writes."""
    path = output_path(text)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    formats = FigureCanvasAgg.get_supported_filetypes()
    if path.suffix.lower().lstrip(".") not in formats:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a figure file: expected a suffix among "
            f"{', '.join('.' + f for f in sorted(formats))}"
        )
    return path


POSITIVE_SECONDS = checked(float, lambda v: math.isfinite(v) and v > 0.0, "a duration > 0 s")
BITRATE = checked(int, lambda v: v > 0, "a bit rate > 0 bit/s")

#: The options of :func:`add_run_options` and the scenario keys they stand for.
RUN_OPTIONS = {"seed": "run.seed", "duration": "run.duration"}

#: The options of :func:`add_bus_options` and the scenario keys they stand for.
BUS_OPTIONS = {"interface": "bus.interface", "channel": "bus.channel", "bitrate": "bus.bitrate"}


def add_scenario_argument(
    p: argparse.ArgumentParser | Any, default: str | None = "default"
) -> None:
    """The positional ``NAME|FILE.toml``: a built-in scenario or a TOML file (optional when
    ``default`` is given)."""
    where = "a built-in scenario (hil scenario list) or a TOML file"
    if default is None:
        p.add_argument("scenario", metavar="NAME|FILE.toml", help=where)
    else:
        p.add_argument("scenario", nargs="?", default=default, metavar="NAME|FILE.toml",
                       help=f"{where} (default: {default})")  # fmt: skip


def add_log_scenario_options(p: argparse.ArgumentParser | Any) -> None:
    """``--scenario`` and ``--set``: the scenario a log was recorded with (its bus contract,
    its ECUs); by default the ``scenario.toml`` beside the log."""
    p.add_argument(
        "--scenario", default=None, metavar="NAME|FILE.toml",
        help="the scenario the log was recorded with (default: the scenario.toml beside the "
        "log, else default)",
    )  # fmt: skip
    add_overrides(p, "the overrides it was recorded with (as hil run --set; repeatable)")


def log_scenario(args: argparse.Namespace, log: Path, options: Mapping[str, str] = {}) -> Any:
    """The scenario of ``log``: ``--scenario`` (with ``--set`` and ``options``), else the
    ``scenario.toml`` beside it, else ``default``. Says on stderr when it took the file."""
    import sys

    from hil.scenario.loader import load_scenario

    overrides = scenario_overrides(args, options)
    beside = log.parent / "scenario.toml"
    if args.scenario is None and beside.is_file():
        print(f"hil {args.command}: scenario from {beside}", file=sys.stderr)
        return load_scenario(str(beside), overrides)
    return load_scenario(args.scenario or "default", overrides)


def warn_ignored(
    command: str,
    scenario: Any,
    spec: str,
    overrides: list[str],
    ignored_here: Mapping[str, str] = {},
) -> None:
    """One warning line on stderr per key the scenario (file or ``--set``) gives that its
    configuration ignores (:mod:`hil.scenario.ignored`), and per key of ``ignored_here`` (key ->
    why this command ignores it) given."""
    import sys

    from hil.scenario.ignored import chosen_keys, ignored_keys
    from hil.scenario.loader import given_keys, override_keys

    given = chosen_keys(scenario, given_keys(spec), override_keys(overrides))
    found = ignored_keys(scenario, given)
    found.update((k, why) for k, why in ignored_here.items() if k in given)
    for key, why in found.items():
        print(f"hil {command}: warning: {key} is ignored: {why}", file=sys.stderr)


def add_overrides(p: argparse.ArgumentParser | Any, help: str) -> None:
    """``--set KEY=VALUE`` (repeatable) into ``args.overrides``."""
    p.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=help
    )


def add_run_options(p: argparse.ArgumentParser | Any, seed_help: str = "") -> None:
    """``--seed N`` and ``--duration S``, which stand for ``run.seed`` and ``run.duration``
    (checked by the scenario loader, as any ``--set``)."""
    p.add_argument("--seed", type=int, metavar="N", help=seed_help or "same as --set run.seed=N")
    p.add_argument("--duration", type=float, metavar="S", help="same as --set run.duration=S")


def add_plan_cache_option(p: argparse.ArgumentParser | Any) -> None:
    """``--no-plan-cache``: plan a planned reference again rather than take it from the plan
    cache (:mod:`hil.scenario.plan_cache`); :func:`hil.cli.main.main` applies it."""
    p.add_argument(
        "--no-plan-cache", action="store_true",
        help="plan again instead of using the plan cache (same as HIL_PLAN_CACHE=off)",
    )  # fmt: skip


def add_bus_options(
    p: argparse.ArgumentParser | Any, interface_required: bool = False, default: str = ""
) -> None:
    """``--interface I``, ``--channel C`` and ``--bitrate B`` of a python-can bus; ``default``
    says where an option left out comes from (e.g. "the scenario's")."""
    fallback = f" (default: {default})" if default else ""
    p.add_argument(
        "--interface", required=interface_required, metavar="I",
        help=f"python-can interface (socketcan, remote, virtual, ...){fallback}",
    )  # fmt: skip
    p.add_argument("--channel", metavar="C", help=f"the interface's channel (can0, ...){fallback}")
    p.add_argument("--bitrate", type=BITRATE, metavar="B", help=f"bit rate [bit/s]{fallback}")


#: Where ``--live`` serves when given without an address.
LIVE_DEFAULT = ("127.0.0.1", 8765)


def live_address(text: str) -> tuple[str, int]:
    """An argparse type: ``PORT`` or ``HOST:PORT`` of the live view."""
    host, _, port = text.rpartition(":")
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise argparse.ArgumentTypeError(
            f"expected PORT or HOST:PORT (port 0..65535), got {text!r}"
        )
    return (host if _ else LIVE_DEFAULT[0]), int(port)


def add_live_option(p: argparse.ArgumentParser | Any) -> None:
    """``--live [[HOST:]PORT]``: serve the run's Foxglove channels (:mod:`hil.view.live`)."""
    p.add_argument(
        "--live", nargs="?", type=live_address, const=LIVE_DEFAULT, metavar="[HOST:]PORT",
        help="serve the run's channels live over the Foxglove WebSocket protocol, on "
        "127.0.0.1:8765 unless given (needs the viz extra: pip install 'diffdrive-hil[viz]')",
    )  # fmt: skip


def open_live(command: str, address: tuple[str, int] | None) -> Any:
    """The live view of ``--live`` (None without it), announced on stderr with its address;
    a warning when it listens on more than the loopback interface."""
    if address is None:
        return None
    from hil.view.live import LiveView

    view = LiveView(*address)
    if view.host not in ("127.0.0.1", "localhost", "::1"):
        print(
            f"hil {command}: warning: the live view listens on {view.url}: anyone who reaches "
            "this port sees the run (the protocol has no authentication)",
            file=sys.stderr,
        )
    print(f"hil {command}: live view on {view.url} (Foxglove: Open connection, Foxglove "
          "WebSocket)", file=sys.stderr)  # fmt: skip
    return view
