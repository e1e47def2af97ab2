"""A lockstep run's ``run.mcap`` written by a worker process, on the core the run leaves free.

Formatting a message's JSON and writing it with the ``mcap`` library take about 12 us, which is
30-80 % of a lockstep run's loop when it is done in the loop. :class:`McapWorker` forks a worker
once the node is built; the run hands it the frames (as their fields) and the trace rows in
batches of :data:`BATCH` over a pipe (about 0.5 us each), and the worker feeds them, in the
run's order, to a :class:`~hil.view.channels.RunView` into a :class:`~hil.view.mcap_file.McapFile`:
the same calls as in the run's process, so the same bytes.

:meth:`McapWorker.close` hands over the rest, waits for the worker to finish the file and
raises its error, if any. The worker ignores Ctrl-C (the run's process handles it and closes the
worker, so an interrupted run's file is finished with all it was given); a run killed outright
leaves the worker the end of its pipe, and it finishes the file with what it got.

Where processes cannot be forked (no ``fork`` start method), or this process may run on one CPU
only (where the worker would take the loop's core and add the pipe's cost), the view runs in this
process.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import can

from hil import processes
from hil.can.codec import Codec
from hil.report.trace import TraceRow, TruthRow
from hil.scenario.sections import Scenario
from hil.view.channels import RunView
from hil.view.mcap_file import McapFile
from hil.view.messages import frame_fields

#: Items (frames, rows) handed to the worker at once.
BATCH = 256

_FRAME, _TRACE, _TRUTH = 0, 1, 2


class McapWorker:
    """``run.mcap`` at ``path`` from a worker process (see the module docstring), fed as a
    :class:`~hil.view.channels.RunView` is: :meth:`frame`, :meth:`trace`, :meth:`truth`.

    Parameters
    ----------
    scenario, codec, reference
        As for :class:`~hil.view.channels.RunView` (the worker inherits them).
    path : Path
        The MCAP file (made or replaced).
    """

    def __init__(self, scenario: Scenario, codec: Codec, reference: Any, path: Path) -> None:
        self._batch: list[tuple[Any, ...]] = []
        self._process: Any = None
        self._view: RunView | None = None
        self._file: McapFile | None = None
        context = processes.fork_context() if processes.usable_cpus() >= 2 else None
        if context is None:
            self._file = McapFile(path)
            self._view = RunView(scenario, codec, [self._file], reference)
            return
        ours, theirs = context.Pipe()
        self._process = context.Process(
            target=_serve, args=(theirs, ours, scenario, codec, reference, path), daemon=True
        )
        self._process.start()
        theirs.close()
        self._connection: Connection = ours

    def frame(self, msg: can.Message) -> None:
        """One CAN frame (see :meth:`hil.view.channels.RunView.frame`)."""
        if self._view is not None:
            self._view.frame(msg)
            return
        self._add((_FRAME, *frame_fields(msg)))

    def trace(self, row: TraceRow) -> None:
        """One tracker tick (see :meth:`hil.view.channels.RunView.trace`)."""
        if self._view is not None:
            self._view.trace(row)
        else:
            self._add((_TRACE, row))

    def truth(self, row: TruthRow) -> None:
        """The plant's pose (see :meth:`hil.view.channels.RunView.truth`)."""
        if self._view is not None:
            self._view.truth(row)
        else:
            self._add((_TRUTH, row))

    def _add(self, item: tuple[Any, ...]) -> None:
        self._batch.append(item)
        if len(self._batch) >= BATCH:
            self._hand_over()

    def _hand_over(self) -> None:
        if self._batch:
            self._connection.send(self._batch)
            self._batch = []

    def close(self) -> None:
        """Hand over the rest, let the worker finish the file, and raise its error (idempotent).

        Raises
        ------
        RuntimeError
            The worker died before it finished the file.
        """
        if self._file is not None:
            self._file.close()
            return
        if self._process is None:
            return
        process, self._process = self._process, None
        try:
            self._hand_over()
            self._connection.send(None)
            outcome = self._connection.recv()
        except (EOFError, BrokenPipeError):
            outcome = RuntimeError("the MCAP worker died before it finished run.mcap")
        finally:
            self._connection.close()
            process.join()
        if isinstance(outcome, BaseException):
            raise outcome

    def __enter__(self) -> McapWorker:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def _serve(
    connection: Connection,
    ours: Connection,
    scenario: Scenario,
    codec: Codec,
    reference: Any,
    path: Path,
) -> None:
    """The worker: feed each batch to a RunView into the file until the run says it is done
    (None) or its end of the pipe closes; then finish the file and send back None or the
    error."""
    ours.close()  # the run's end, inherited: closed here, so its closing is seen
    processes.as_worker()  # the run's process handles Ctrl-C
    outcome: BaseException | None = None
    try:
        with McapFile(path) as mcap:
            view = RunView(scenario, codec, [mcap], reference)
            feed: dict[int, Callable[..., None]] = {
                _FRAME: view.frame_fields, _TRACE: view.trace, _TRUTH: view.truth,
            }  # fmt: skip
            while (batch := _receive(connection)) is not None:
                for kind, *fields in batch:
                    feed[kind](*fields)
    except Exception as exc:  # sent to the run, which raises it
        outcome = exc
    with contextlib.suppress(OSError):  # the run is gone: the file is finished all the same
        connection.send(outcome)


def _receive(connection: Connection) -> list[tuple[Any, ...]] | None:
    try:
        batch: list[tuple[Any, ...]] | None = connection.recv()
    except EOFError:
        return None
    return batch
