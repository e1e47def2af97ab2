"""What this project's processes share: the CPUs this process may run on (the size of a
sweep's local pool; whether a run has a core to spare for a worker), how a run's workers are
started, a worker's signals, and the handlers a command puts in for a while."""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from multiprocessing.context import ForkContext


def usable_cpus() -> int:
    """CPUs in this process's affinity mask (``os.cpu_count()`` where there is none), >= 1."""
    affinity = getattr(os, "sched_getaffinity", None)
    return len(affinity(0)) if affinity is not None else os.cpu_count() or 1


def fork_context() -> ForkContext | None:
    """multiprocessing's ``fork`` context, or None where processes cannot be forked (a run's
    workers are then left out and their work done in the run's process). multiprocessing is
    imported here, not before: a run that starts no worker does not import it."""
    import multiprocessing

    if "fork" not in multiprocessing.get_all_start_methods():
        return None
    return multiprocessing.get_context("fork")


def as_worker() -> None:
    """Signals in a worker process: Ctrl-C, which a terminal sends to the whole process group,
    is left to the parent (it stops the workers); SIGTERM ends the worker at once, as by
    default, not through the handler a fork inherits from ``hil`` (which turns it into
    Ctrl-C)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextmanager
def handling_stops(handler: Callable[[int, Any], None]) -> Iterator[None]:
    """While inside, ``handler`` takes SIGINT and SIGTERM wherever a Python handler has them now
    (Ctrl-C; SIGTERM under ``hil``, which turns it into Ctrl-C). Signals left to the system
    (ignored, or killing the process) are not touched; nor is anything outside the main thread,
    which signals never reach. The handlers are restored on leaving."""
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for number in (signal.SIGINT, signal.SIGTERM):
            if callable(signal.getsignal(number)):
                previous[number] = signal.signal(number, handler)
    try:
        yield
    finally:
        for number, old in previous.items():
            signal.signal(number, old)
