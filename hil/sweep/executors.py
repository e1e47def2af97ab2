"""Where a sweep's runs go: a local process pool or a Dask cluster, behind one
``concurrent.futures.Executor`` interface (:func:`open_executor`)."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing import get_context
from typing import Any

from hil.errors import HilError
from hil.processes import as_worker, usable_cpus
from hil.sweep.plan import SweepError


class ClusterError(HilError, OSError):
    """A Dask scheduler cannot be used: dask.distributed is not installed or not reachable."""


@contextmanager
def open_executor(
    workers: int | None = None, scheduler: str | None = None, connect_timeout: float = 10.0
) -> Iterator[tuple[Executor, str]]:
    """An executor for :func:`run_sweep` and a description of it, closed on exit.

    Parameters
    ----------
    workers : int, optional
        Size of the local process pool (default :func:`hil.processes.usable_cpus`); ignored with a
        scheduler. On Linux workers are forked, before any thread of the pool runs: they
        start at once with this process's imports (spawned, each would import numpy, PyBullet
        and the rest again, about 0.6 s); elsewhere they are spawned.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:port``): runs go to its cluster through
        ``Client.get_executor(pure=False)``.
    connect_timeout : float [s]
        How long to wait for the scheduler.

    On an exception (Ctrl-C included) pending runs are cancelled and pool workers are
    terminated rather than waited for; on a normal exit the executor is shut down.

    Raises
    ------
    SweepError
        ``workers < 1``.
    ClusterError
        dask.distributed is missing, or the scheduler cannot be reached.
    """
    if scheduler is not None:
        with _dask_client(scheduler, connect_timeout) as client:
            executor = client.get_executor(pure=False)
            threads = client.nthreads()
            where = f"{len(threads)} workers, {sum(threads.values())} threads"
            try:
                yield executor, f"Dask cluster at {scheduler} ({where})"
            finally:
                executor.shutdown(wait=False)
        return
    n = usable_cpus() if workers is None else workers
    if n < 1:
        raise SweepError(f"--workers must be >= 1 process, got {n}")
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    pool = ProcessPoolExecutor(n, mp_context=get_context(method), initializer=as_worker)
    try:
        yield pool, f"a process pool of {n} worker{'s' if n > 1 else ''}"
    except BaseException:
        _terminate(pool)
        raise
    pool.shutdown(wait=True)


@contextmanager
def _dask_client(scheduler: str, timeout: float) -> Iterator[Any]:
    try:
        from distributed import Client
    except ImportError:
        raise ClusterError(
            "--scheduler needs dask.distributed: pip install 'diffdrive-hil[cluster]'"
        ) from None
    try:
        client = Client(scheduler, timeout=timeout)
    except (OSError, ValueError) as exc:
        raise ClusterError(
            f"cannot reach the Dask scheduler at {scheduler!r} within {timeout:g} s: "
            f"{one_line(exc)}"
        ) from None
    with client:
        yield client


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Cancel pending calls and stop the workers now (running runs are abandoned)."""
    processes = list(pool._processes.values())  # no public way before Python 3.14
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        p.terminate()
    for p in processes:
        p.join()


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (its type name when it has none)."""
    return " ".join(str(exc).split()) or type(exc).__name__
