"""The ``hil`` command: a thin dispatcher over the modules in :mod:`hil.cli.commands`.

Every module there is a sub-command of the same name. Each defines ``add_parser(subparsers)``,
which registers its sub-parser and sets ``run`` (a function of the parsed arguments returning
the exit code) as a default.
Command modules import their heavy dependencies inside ``run`` so ``hil --help`` stays fast.

Exit codes: 0 success, 1 a check failed (e.g. a replay diverged), 2 a user error (bad
argument, bad file, infeasible request), 130 interrupted.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import pkgutil
import signal
import sys
import threading
from typing import NoReturn

from hil.cli.options import OneLineParser
from hil.errors import HilError

#: The order ``hil --help`` lists the sub-commands in; every module of :mod:`hil.cli.commands` is
#: one, and modules not named here follow in alphabetical order.
ORDER = (
    "run", "scenario", "plan", "node", "bus", "record", "replay", "decode", "plot", "export",
    "sweep",
)  # fmt: skip


def command_modules() -> list[str]:
    """Names of the sub-command modules in :mod:`hil.cli.commands`, in ``--help`` order."""
    import hil.cli.commands

    found = {m.name for m in pkgutil.iter_modules(hil.cli.commands.__path__) if not m.ispkg}
    return [n for n in ORDER if n in found] + sorted(found - set(ORDER))


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="hil",
        description="Hardware-in-the-loop harness for differential-drive robots on CAN.",
    )
    subparsers = parser.add_subparsers(
        dest="command", metavar="COMMAND", required=True, parser_class=OneLineParser
    )
    for name in command_modules():
        importlib.import_module(f"hil.cli.commands.{name}").add_parser(subparsers)
    return parser


#: BLAS thread pools: the planner's small SLSQP problems gain nothing from threads, and an
#: OpenBLAS pool left spinning after them takes a core from the simulation (and from the other
#: workers of a sweep, which inherit the environment). Set before numpy loads; a value the
#: user set wins.
SINGLE_THREADED_BLAS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def use_single_threaded_blas() -> None:
    """Set :data:`SINGLE_THREADED_BLAS` where the user has not; call it before numpy loads
    (``hil`` does; so do the benchmarks, to measure what ``hil`` runs)."""
    for name, value in SINGLE_THREADED_BLAS.items():
        os.environ.setdefault(name, value)


def _turn_off_plan_cache() -> None:
    """``--no-plan-cache``: off for this process and the sweep workers it starts."""
    from hil.scenario.plan_cache import ENV

    os.environ[ENV] = "off"


def _stop(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Run one sub-command. SIGTERM stops it as Ctrl-C does (KeyboardInterrupt), unless it is
    ignored: every command then closes its logs and writes what it has before it exits."""
    use_single_threaded_blas()
    parser = build_parser()
    args = parser.parse_args(argv)
    prog = f"hil {args.command}"
    if getattr(args, "no_plan_cache", False):
        _turn_off_plan_cache()
    # SIGTERM stops the command as Ctrl-C does, unless the caller chose otherwise (ignored it)
    handle_term = (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    )
    if handle_term:
        signal.signal(signal.SIGTERM, _stop)
    try:
        return int(args.run(args) or 0)
    except HilError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f": {exc.filename}" if exc.filename else ""
        print(f"{prog}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    finally:
        if handle_term:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)


def cli() -> NoReturn:
    """The ``hil`` command and ``python -m hil``: :func:`main`, then the exit with its code.
    The entry point only: it ends the process (call :func:`main` from Python instead).

    Before the exit, every object left is frozen (:func:`gc.freeze`): the interpreter's
    collections at exit would otherwise walk every object numpy, PyBullet, cantools and the rest
    made, 55-60 ms of a ``hil run``, in a process that is over. Every output is closed by then
    (each command writes in ``with`` blocks, also on errors and signals); objects still in
    reference cycles are not finalised, which Python does not promise at exit either.
    (``--help``, usage errors and tracebacks leave from inside :func:`main`, unfrozen.)"""
    code = main()
    gc.freeze()
    sys.exit(code)


if __name__ == "__main__":
    cli()
