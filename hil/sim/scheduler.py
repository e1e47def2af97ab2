"""A scheduler of periodic tasks driven by a clock (simulated or wall).

Task ``k`` of a task with rate ``f`` is due at ``k / f`` seconds (computed from ``k``, so it never
drifts; 1/1024 s periods stay exact in binary). Tasks due at the same instant run in ascending
``priority``; the order is total, so a lockstep run is deterministic. With a wall clock the
scheduler records each task's start times for jitter and overrun statistics.

The order is: by due time rounded to the nanosecond, ``round(k * 1e9 / f)``, then by priority,
then by position in the task list. The scheduler computes it for a window of clock time at a
time (about ``batch`` ticks) with numpy, so running a tick costs one call of its task and the
clock's ``wait_until``; with a wall clock a window is computed between two ticks, while waiting
for the next deadline.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from hil.errors import ParameterError
from hil.processes import handling_stops


@dataclass
class PeriodicTask:
    """``run(now)`` every ``1 / rate_hz`` seconds; ``priority`` orders tasks due together."""

    name: str
    rate_hz: float
    run: Callable[[float], None]
    priority: int = 0

    def __post_init__(self) -> None:
        if not self.rate_hz > 0.0:
            raise ParameterError(f"task {self.name!r}: rate must be > 0 Hz, got {self.rate_hz}")


@dataclass(frozen=True)
class TaskTiming:
    """Timing of one task under a wall clock [s]."""

    ticks: int
    jitter_p50: float
    jitter_p99: float
    jitter_max: float
    overruns: int

    def as_dict(self) -> dict[str, float | int]:
        return {
            "ticks": self.ticks,
            "jitter_p50": self.jitter_p50,
            "jitter_p99": self.jitter_p99,
            "jitter_max": self.jitter_max,
            "overruns": self.overruns,
        }


class Scheduler:
    """Runs periodic tasks against ``clock`` (a :class:`~hil.sim.clock.SimClock` or ``WallClock``).

    Parameters
    ----------
    clock
        Simulated or wall clock.
    tasks : list of PeriodicTask
        Names must be unique.
    batch : int
        About how many ticks (all tasks together) are put in order at once (>= 1).
    """

    def __init__(self, clock, tasks: list[PeriodicTask], batch: int = 4096) -> None:
        names = [t.name for t in tasks]
        if len(set(names)) != len(names):
            raise ParameterError(f"task names must be unique, got {names}")
        if not (isinstance(batch, int) and batch >= 1):
            raise ParameterError(f"scheduler batch = {batch!r} ticks, expected an int >= 1")
        self.clock = clock
        self.tasks = list(tasks)
        self.batch = batch
        self._starts: dict[str, list[float]] = {t.name: [] for t in tasks}

    def run(
        self,
        duration: float,
        on_progress: Callable[[float], None] | None = None,
        progress_every: float = 0.5,
    ) -> None:
        """Run every task from t = 0 while its due time is < ``duration`` [s].

        Each task gets ``now = clock.origin + t`` with ``t`` the clock's time since the start.
        ``on_progress(t)`` is called about every ``progress_every`` seconds of clock time.
        Exceptions propagate; the caller cleans up. Ctrl-C and SIGTERM (in the main thread)
        raise KeyboardInterrupt between two ticks, or after the last, so no task is left half
        done (a frame counted but not logged, a log record half written); a second one stops
        a stuck tick at once.
        """
        with _interrupts_between_ticks() as stop:
            self._run(duration, on_progress, progress_every, stop)
        if stop[0]:  # it came during the last tick
            raise KeyboardInterrupt

    def _run(
        self,
        duration: float,
        on_progress: Callable[[float], None] | None,
        progress_every: float,
        stop: list[bool],
    ) -> None:
        end_ns = round(duration * 1e9)
        tasks = self.tasks
        runs = [task.run for task in tasks]
        starts = [self._starts[task.name] for task in tasks]
        record = self.clock.realtime
        wait_until = self.clock.wait_until
        rates = [task.rate_hz for task in tasks]
        window_ns = max(1, round(self.batch / sum(rates) * 1e9)) if tasks else 0
        next_k = [0] * len(tasks)  # per task, the first tick not yet ordered
        next_progress = 0.0 if on_progress is not None else math.inf
        self.clock.start()
        origin = self.clock.origin
        begin_ns = 0
        while tasks and begin_ns < end_ns:
            stop_ns = min(begin_ns + window_ns, end_ns)
            order, times = self._window(next_k, stop_ns)
            for i, t in zip(order, times, strict=True):
                if stop[0]:
                    raise KeyboardInterrupt
                now = wait_until(t)
                if record:
                    starts[i].append(now)
                runs[i](origin + now)
                if on_progress is not None and now >= next_progress:
                    on_progress(now)
                    next_progress = now + progress_every
            begin_ns = stop_ns

    def _window(self, next_k: list[int], stop_ns: int) -> tuple[list[int], list[float]]:
        """The ticks due before ``stop_ns`` [ns] from each task's ``next_k`` on, in run order:
        task indices and due times ``k / rate`` [s]; advances ``next_k``."""
        due, keys, indices, times = [], [], [], []
        for i, task in enumerate(self.tasks):
            rate = task.rate_hz
            # one tick past the estimate covers the rounding of round(k * 1e9 / rate)
            last = max(next_k[i], math.ceil(stop_ns * rate / 1e9) + 1)
            k = np.arange(next_k[i], last + 1, dtype=np.int64)
            k_ns = np.rint(k * 1e9 / rate).astype(np.int64)  # round(k * 1e9 / rate), half even
            k = k[k_ns < stop_ns]
            next_k[i] += k.size
            due.append(k_ns[: k.size])
            keys.append(np.full(k.size, task.priority))
            indices.append(np.full(k.size, i, dtype=np.int64))
            times.append(k / rate)
        index = np.concatenate(indices)
        order = np.lexsort((index, np.concatenate(keys), np.concatenate(due)))
        return index[order].tolist(), np.concatenate(times)[order].tolist()

    def timing(self) -> dict[str, TaskTiming]:
        """Per task: period jitter |actual - nominal period| p50/p99/max [s] and overruns (a tick
        that started a whole period or more after it was due). Empty for a simulated clock."""
        out = {}
        for task in self.tasks:
            starts = np.asarray(self._starts[task.name])
            if starts.size < 2:
                continue
            period = 1.0 / task.rate_hz
            jitter = np.abs(np.diff(starts) - period)
            lateness = starts - np.arange(starts.size) * period
            out[task.name] = TaskTiming(
                ticks=int(starts.size),
                jitter_p50=float(np.percentile(jitter, 50)),
                jitter_p99=float(np.percentile(jitter, 99)),
                jitter_max=float(jitter.max()),
                overruns=int(np.count_nonzero(lateness >= period)),
            )
        return out


@contextmanager
def _interrupts_between_ticks() -> Iterator[list[bool]]:
    """While inside, a SIGINT or SIGTERM that a Python handler would turn into an exception
    where it lands (Ctrl-C; SIGTERM under ``hil``) sets ``stop[0]`` instead, and the scheduler
    raises KeyboardInterrupt at the next tick (a second one raises at once, for a stuck tick;
    see :func:`~hil.processes.handling_stops` for which signals are taken)."""
    stop = [False]

    def request(signum: int, frame: object) -> None:
        if stop[0]:  # asked twice: a tick is stuck, stop where it is
            raise KeyboardInterrupt
        stop[0] = True

    with handling_stops(request):
        yield stop
