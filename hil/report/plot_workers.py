"""A run's plots drawn by worker processes that get ready while the run runs.

Importing matplotlib and drawing the first figure take longer than a lockstep run of the
default scenario, and a lockstep run keeps one core busy. :class:`PlotWorkers` forks a worker
before the run starts (``hil run`` forks it first of all, before it imports numpy and the rest:
this module imports nothing heavy); on the core the run leaves free, it imports matplotlib and
warms it up (fonts, the Agg renderer), then forks one more worker per further share of the
figures (each inherits the warm matplotlib); each makes its figures, their empty axes
(:func:`~hil.report.run_plots.blank`) and, until the run is over, their ticks
(:func:`~hil.report.run_plots.ticks_ahead`), and waits. (Not at a lower priority: on a machine
shared with other work that would make the user wait for the others' processes.) Once
``trace.csv`` is written, :meth:`PlotWorkers.plot` hands each worker the run, each draws its
share of the figures of :func:`hil.report.run_plots.plot_run` into them, and the shares are
drawn side by side: the user waits for the slowest share, not for the import and all four
figures.

Where processes cannot be forked (no ``fork`` start method), the plots are drawn in this
process, as :func:`~hil.report.run_plots.plot_run` does. A worker that fails raises its error
here, in the run's process.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import signal
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hil.processes import as_worker, fork_context

if TYPE_CHECKING:
    from multiprocessing.connection import Connection

#: The figures of each worker, of about equal drawing time.
SHARES: tuple[tuple[str, ...], ...] = (("errors", "path"), ("wheels", "inputs"))


class PlotWorkers:
    """Worker processes that draw a run's figures; a context manager (the workers are stopped
    on leaving, drawn or not).

    Parameters
    ----------
    shares : tuple of tuples of figure names
        The figures of each worker; together every figure of
        :data:`~hil.report.run_plots.FIGURES` once.
    fork : bool
        Fork the workers now; False draws in this process (a real-time run keeps its cores).
    """

    def __init__(self, shares: tuple[tuple[str, ...], ...] = SHARES, fork: bool = True) -> None:
        self._shares = shares
        self._process: Any = None
        self._connections: list[Connection] = []
        context = fork_context() if fork else None
        if context is None:
            return
        pipes = [context.Pipe() for _ in shares]
        self._process = context.Process(
            target=_serve,
            args=([theirs for _, theirs in pipes], [ours for ours, _ in pipes], shares),
            daemon=True,
        )
        self._process.start()
        for _, theirs in pipes:
            theirs.close()
        self._connections = [ours for ours, _ in pipes]

    def plot(self, run_dir: Path, voltage_max: float | None = None) -> list[Path]:
        """Draw the figures of ``run_dir``'s trace.csv (see
        :func:`~hil.report.run_plots.plot_run`); returns the files written, in its order.

        Raises
        ------
        ValueError
            The shares do not name every figure once.
        """
        from hil.report.run_plots import FIGURES, plot_run

        if sorted(name for share in self._shares for name in share) != sorted(FIGURES):
            raise ValueError(
                f"shares {self._shares} must name every figure of {sorted(FIGURES)} once"
            )
        if self._process is None:
            return plot_run(run_dir, voltage_max)
        for connection in self._connections:
            connection.send((run_dir, voltage_max))
        written: list[Path] = []
        for connection in self._connections:
            try:
                outcome = connection.recv()
            except EOFError:
                raise RuntimeError("a plot worker died before it drew its figures") from None
            if isinstance(outcome, BaseException):
                raise outcome
            written += outcome
        order = {name: i for i, name in enumerate(FIGURES)}
        return sorted(written, key=lambda path: order[path.stem])

    def close(self, wait: float = 1.0) -> None:
        """Stop the workers, given ``wait`` [s] to finish (idempotent)."""
        for connection in self._connections:
            connection.close()
        self._connections = []
        if self._process is not None:
            self._process.join(timeout=wait)
            if self._process.is_alive():
                self._process.terminate()
                self._process.join()
            self._process = None

    def __enter__(self) -> PlotWorkers:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc_info: object) -> None:
        self.close(wait=1.0 if exc_type is None else 0.0)  # after an error, stop them now


def _serve(
    connections: list[Connection], ours: list[Connection], shares: tuple[tuple[str, ...], ...]
) -> None:
    """The first worker: warm matplotlib up, fork one worker per further
    connection (each inherits the warm matplotlib), serve the first connection, then wait for
    the workers it forked; connection i draws share i. ``ours`` are the run's ends of the
    pipes, inherited by the fork: closed here, so a worker sees the end of its pipe when the
    run closes it."""
    for connection in ours:
        connection.close()
    as_worker()  # the run's process handles Ctrl-C
    from hil.report.run_plots import warm_up

    warm_up()
    forked: list[int] = []

    def stop(signum: int, frame: object) -> None:  # stopped by the run (PlotWorkers.close)
        for pid in forked:  # and the workers forked here with it
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGTERM)
        os._exit(0)

    signal.signal(signal.SIGTERM, stop)
    for connection, share in zip(connections[1:], shares[1:], strict=True):
        pid = os.fork()
        if pid == 0:  # a further worker: serve this connection only, then leave at once
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            for other in connections:
                if other is not connection:
                    other.close()
            _draw(connection, share)
            os._exit(0)
        forked.append(pid)
        connection.close()
    _draw(connections[0], shares[0])
    for pid in forked:
        os.waitpid(pid, 0)
    forked.clear()


def _draw(connection: Connection, share: tuple[str, ...]) -> None:
    """Make the blank figures of ``share`` and their ticks while the run runs (until the job
    arrives), draw them for the run asked for on ``connection`` (once) and send back the files
    written, or the exception; nothing when it is closed without a job, or before the figures
    are sent (the run failed or was stopped)."""
    from hil.report.run_plots import blank, plot_run, ticks_ahead

    blanks = {name: blank(name) for name in share}
    for _ in itertools.chain.from_iterable(ticks_ahead(b) for b in blanks.values()):
        if connection.poll():
            break
    try:
        run_dir, voltage_max = connection.recv()
    except EOFError:
        return
    try:
        outcome: Any = plot_run(run_dir, voltage_max, share, blanks)
    except Exception as exc:
        outcome = exc
    with contextlib.suppress(OSError):  # the run no longer waits for them
        connection.send(outcome)
