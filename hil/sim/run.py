"""Running a node against a clock: the whole robot in lockstep, or one node of it in real time.

In lockstep, frames are stamped with simulation time, so the same scenario and seed give
byte-identical ``frames.<fmt>`` and ``trace.csv``.

Outputs in the run directory: ``scenario.toml`` (the scenario, every key resolved: ``hil run``
of it reproduces the run), ``frames.<fmt>`` (every frame), ``trace.csv`` (one row per
tracker tick, when the node has the tracker), ``truth.csv`` (the true pose per tracker period,
when the node has the plant but not the tracker), ``summary.json`` and, for a lockstep run, the
plots of :mod:`hil.report.run_plots` (drawn by :mod:`hil.report.plot_workers`).
"""

from __future__ import annotations

import contextlib
import math
import time
import uuid
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from hil.angles import wrap_angle
from hil.can.bus import lockstep_bus
from hil.can.faulty_bus import FAULT_KINDS, FaultInjector
from hil.can.recorder import FLUSH_INTERVAL
from hil.errors import BusError, HilError
from hil.report.metrics import estimator_metrics, tracking_metrics
from hil.report.plot_workers import PlotWorkers
from hil.report.trace import TraceRow, TraceWriter, TruthRow
from hil.scenario.sections import Scenario
from hil.sim.clock import SimClock
from hil.sim.node import PRIORITY, ROLES, BusFactory, Node, build_node
from hil.sim.scheduler import PeriodicTask, Scheduler
from hil.sim.summary import BusStats, FirmwareStats, RunSummary, TrackerStats
from hil.world.plant import Plant
from hil.world.pose_sensor import PoseSensor

if TYPE_CHECKING:
    from hil.view.channels import RunView, Sink
    from hil.view.mcap_worker import McapWorker

#: The resolved scenario in every run directory: every key, overrides and seed applied.
SCENARIO_FILE = "scenario.toml"

#: The run as Foxglove channels, when ``log.format`` lists ``mcap``.
MCAP_FILE = "run.mcap"


class RunHooks(Protocol):
    """What a caller adds to :func:`run_node`: an object with these two methods (``hil node``
    has its start handshake and its tracker watch in them)."""

    def before_start(self, node: Node) -> None:
        """Called once the node is built, before its clock starts; the time counts as setup
        (the start handshake of :mod:`hil.sim.handshake`)."""

    def after_tracker_tick(self, node: Node, t: float) -> None:
        """Called after each tick of the node's tracker, ``t`` [s] of clock time after the
        start (:class:`hil.sim.watch.TrackerWatch`)."""


def run_node(
    scenario: Scenario,
    roles: Iterable[str],
    out_dir: Path,
    open_bus: BusFactory,
    clock=None,
    duration: float | None = None,
    on_progress: Callable[[float], None] | None = None,
    channel_name: str | None = None,
    frames_path: Path | None = None,
    views: Sequence[Sink] = (),
    hooks: RunHooks | None = None,
) -> RunSummary:
    """Run the node of ``roles`` for ``duration`` [s] (default ``run.duration``) against
    ``clock`` (default simulated) and write its outputs to ``out_dir`` (the frame log to
    ``frames_path``, default ``out_dir/frames.<log.format>``, and ``run.mcap`` when the format
    lists it), its Foxglove channels also to ``views``; return the summary.

    ``hooks`` are called before the clock starts and after each tracker tick (a lockstep run
    has none).

    The frame log and the trace are flushed and closed however the run ends, and once the node
    is built the summary of what ran is written on every exit path: on Ctrl-C
    (KeyboardInterrupt, ``interrupted``) and on an exception before or during the loop (a bus
    lost, say: ``error``, the exception on one line); then the interrupt or the exception goes
    on. A node that cannot be built (a reference that cannot be planned, a log format whose
    package is missing) writes no summary: the files it created are removed (a ``frames_path``
    that existed, overwritten with ``--force``, stays) and the exception goes on.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    frames_path = frames_path or out_dir / f"frames.{scenario.log.frames}"
    kept = {*out_dir.iterdir(), *([frames_path] if frames_path.exists() else [])}
    (out_dir / SCENARIO_FILE).write_text(scenario.to_toml(), encoding="utf-8")
    clock = clock or SimClock()
    duration = scenario.run.duration if duration is None else duration
    wall_start = time.perf_counter()
    interrupted = started = False
    failure: Exception | None = None
    with ExitStack() as stack:
        # a real-time log is flushed every FLUSH_INTERVAL, so a crash loses at most that much
        # of it; a lockstep log is not, so that its bytes never depend on the wall clock
        flush = FLUSH_INTERVAL if clock.realtime else None
        try:
            node = build_node(scenario, roles, open_bus, stack, frames_path, channel_name, flush)
            view = _open_view(scenario, node, out_dir, views, stack, clock.realtime)
            tasks, trace = _tasks_and_trace(node, out_dir, stack, view)
        except BaseException:  # nothing ran (a reference that cannot be planned, say)
            stack.close()
            _remove_new_files(out_dir, frames_path, kept)
            raise
        if hooks is not None:
            tasks = _watched(tasks, node, hooks, clock)
        scheduler = Scheduler(clock, tasks)
        try:
            try:
                if hooks is not None:
                    hooks.before_start(node)
            finally:
                setup_time = time.perf_counter() - wall_start
            started = True
            scheduler.run(duration, on_progress=on_progress)
        except KeyboardInterrupt:
            interrupted = True
        except Exception as exc:  # the bus lost (BusError), or a failure in a task
            failure = exc
        ended = interrupted or failure is not None
        elapsed = (clock.now() if started else 0.0) if ended else duration
        failure = failure or _wind_down(node, clock.origin + elapsed if started else None)
        wall_time = time.perf_counter() - wall_start
        summary = summarise(scenario, node, elapsed, wall_time, setup_time, scheduler,
                            trace, interrupted, failure)  # fmt: skip
    summary.write(out_dir / "summary.json")
    if interrupted:
        raise KeyboardInterrupt
    if failure is not None:
        raise failure
    return summary


def _remove_new_files(out_dir: Path, frames_path: Path, kept: set[Path]) -> None:
    """Remove what a run that never started wrote: the files in ``out_dir`` and
    ``frames_path``, except those of ``kept`` (there before it)."""
    for path in {*out_dir.iterdir(), frames_path} - kept:
        if path.is_file():
            path.unlink()


def _wind_down(node: Node, now: float | None) -> BusError | None:
    """The tracker's last commands at clock time ``now`` [s] (None: it never started), then
    the last frames into the log; the recorder's bus lost meanwhile is returned (what it had
    is logged)."""
    if node.tracker is not None and now is not None:
        with contextlib.suppress(BusError):  # a bus that is gone takes no last command
            node.tracker.stop(now)
    try:
        node.drain(0.0)
    except BusError as exc:
        return exc
    return None


def _watched(tasks: list[PeriodicTask], node: Node, hooks: RunHooks, clock) -> list[PeriodicTask]:
    """``tasks`` with ``hooks.after_tracker_tick`` after the tracker's."""
    watch = hooks.after_tracker_tick
    return [_after(t, lambda now: watch(node, now - clock.origin)) if t.name == "tracker" else t
            for t in tasks]  # fmt: skip


def _tasks_and_trace(
    node: Node, out_dir: Path, stack: ExitStack, view: RunView | McapWorker | None
) -> tuple[list[PeriodicTask], TraceWriter | None]:
    """The node's tasks with its outputs: with the tracker, a ``trace.csv`` row after each of
    its ticks (the writer returned); else, with the plant, ``truth.csv`` at the tracker's
    rate; each row also to ``view`` when given."""
    tasks = node.tasks()
    if node.tracker is not None:
        stream = stack.enter_context((out_dir / "trace.csv").open("w", encoding="utf-8"))
        trace = TraceWriter(stream, TraceRow, keep=node.plant is not None)
        rows = [trace.append] if view is None else [trace.append, view.trace]
        tasks = [_after(t, trace_rows(node, rows)) if t.name == "tracker" else t for t in tasks]
        return tasks, trace
    if node.plant is not None:
        stream = stack.enter_context((out_dir / "truth.csv").open("w", encoding="utf-8"))
        truth = TraceWriter(stream, TruthRow)
        plant = node.plant
        truths = [truth.append] if view is None else [truth.append, view.truth]

        def truth_row(now: float) -> None:
            row = TruthRow(now, *plant.pose())
            for take in truths:
                take(row)

        rate = node.scenario.controller.rate_hz
        tasks.append(PeriodicTask("truth", rate, truth_row, PRIORITY["recorder"] - 1))
    return tasks, None


def run_lockstep(
    scenario: Scenario,
    out_dir: Path,
    on_progress: Callable[[float], None] | None = None,
    plots: bool = True,
    clock=None,
    views: Sequence[Sink] = (),
    painter: PlotWorkers | None = None,
) -> RunSummary:
    """Run the whole robot of ``scenario`` on a private virtual channel and write its outputs
    (with the plots) to ``out_dir``, its Foxglove channels also to ``views``; return the
    summary. The clock is simulated unless a :class:`~hil.sim.clock.WallClock` is given
    (``hil run --realtime``). The plots are drawn by ``painter`` when given (workers the
    caller forked earlier, and closes), else by workers forked here."""
    channel = f"hil-lockstep-{uuid.uuid4().hex}"  # private to this run; logs name bus.channel
    # the plot workers get ready during a lockstep run, on the cores it leaves free
    early = not getattr(clock, "realtime", False)
    workers: contextlib.AbstractContextManager[PlotWorkers | None]
    if not plots or painter is not None:
        workers = contextlib.nullcontext(painter if plots else None)
    else:
        workers = PlotWorkers(fork=early)
    with workers as painter:
        summary = run_node(
            scenario, ROLES, out_dir, lambda: lockstep_bus(channel), clock=clock,
            on_progress=on_progress, views=views,
        )  # fmt: skip
        if painter is not None:
            painter.plot(out_dir, voltage_max=scenario.firmware.voltage_max)
    return summary


def _open_view(
    scenario: Scenario,
    node: Node,
    out_dir: Path,
    views: Sequence[Sink],
    stack: ExitStack,
    realtime: bool,
) -> RunView | McapWorker | None:
    """The run's Foxglove channels into ``views`` (a live server) and, when ``log.format``
    lists ``mcap``, into ``out_dir/run.mcap``; fed every frame the recorder drains. None when
    there is neither. A lockstep run's file alone is written by a worker process
    (:class:`~hil.view.mcap_worker.McapWorker`), on the core the loop leaves free."""
    mcap = "mcap" in scenario.log.formats
    if not mcap and not views:
        return None  # and hil.view (the mcap library) is not imported
    from hil.view.channels import RunView
    from hil.view.mcap_file import McapFile
    from hil.view.mcap_worker import McapWorker

    reference = node.tracker.reference if node.tracker is not None else None
    view: RunView | McapWorker
    if mcap and not views and not realtime:
        view = stack.enter_context(McapWorker(scenario, node.codec, reference, out_dir / MCAP_FILE))
    else:
        sinks = list(views)
        if mcap:
            sinks.append(stack.enter_context(McapFile(out_dir / MCAP_FILE)))
        view = RunView(scenario, node.codec, sinks, reference)
    node.listeners.append(view.frame)
    return view


def _after(task: PeriodicTask, then: Callable[[float], None]) -> PeriodicTask:
    first = task.run

    def run(now: float) -> None:
        first(now)
        then(now)

    return PeriodicTask(task.name, task.rate_hz, run, task.priority)


def trace_rows(node: Node, takers: Sequence[Callable[[TraceRow], None]]) -> Callable[[float], None]:
    """A task that hands the row of the tracker's last tick to each of ``takers``."""
    tracker, motor, plant = node.tracker, node.motor, node.plant
    assert tracker is not None
    nan2 = (math.nan, math.nan)

    def row(now: float) -> None:
        sample = tracker.last
        if sample is None:
            return
        ref, out = sample.ref, sample.output
        truth = plant.pose() if plant is not None else (math.nan,) * 3
        meas, volts = (motor.speeds, motor.voltages) if motor is not None else (nan2, nan2)
        traced = TraceRow(
            sample.t, ref.x, ref.y, wrap_angle(ref.theta), *truth,
            *sample.estimate, out.e1, out.e2, out.e3, out.v_ff, out.omega_ff, out.v, out.omega,
            sample.wheel_left, sample.wheel_right, *meas, *volts,
            int(sample.saturated), int(sample.degraded), int(sample.enabled),
        )  # fmt: skip
        for take in takers:
            take(traced)

    return row


def summarise(
    scenario: Scenario,
    node: Node,
    duration: float,
    wall_time: float,
    setup_time: float,
    scheduler: Scheduler,
    trace: TraceWriter | None,
    interrupted: bool,
    failure: Exception | None = None,
) -> RunSummary:
    """The summary of a node that ran for ``duration`` [s] of clock time, its metrics from the
    trace rows kept in memory; ``failure`` is what ended it early, if anything."""
    rejected: Counter[str] = Counter()
    for ecu in node.ecus:
        rejected.update(ecu.rejected)
    recorder = node.recorder
    bus = BusStats(
        rejected=dict(sorted(rejected.items())),
        clamped=dict(sorted(node.codec.clamped.items())),
        frames=None if recorder is None else dict(sorted(recorder.counts.items())),
        load=None if recorder is None else recorder.busload.load(duration) if duration > 0 else 0.0,
        bitrate=None if recorder is None else scenario.bus.bitrate,
    )
    observed = node.tracker is not None and node.plant is not None
    tracking = estimator = None
    if observed and trace is not None:
        columns = trace.columns()
        if columns["t"].size:
            tracking = tracking_metrics(columns, scenario.run.settle_threshold)
            estimator = estimator_metrics(columns)
    loop = wall_time - setup_time
    sensor = node.sensor.sensor if node.sensor is not None else None
    timing = scheduler.timing()
    return RunSummary(
        scenario=scenario.name,
        seed=scenario.run.seed,
        duration=duration,
        wall_time=wall_time,
        setup_time=setup_time,
        realtime_factor=duration / loop if loop > 0 else math.inf,
        bus=bus,
        faults=fault_summary(node.injector, sensor, node.plant),
        observed=observed,
        tracking=tracking,
        estimator=estimator,
        firmware=None if node.motor is None else _firmware_stats(node),
        tracker=None if node.tracker is None else _tracker_stats(node),
        timing=timing or None,
        interrupted=interrupted,
        error=None if failure is None else error_text(failure),
    )


def error_text(exc: BaseException) -> str:
    """``exc`` on one line: our errors as their message, others with their type."""
    text = " ".join(str(exc).split())
    if isinstance(exc, HilError) and text:
        return text
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _firmware_stats(node: Node) -> FirmwareStats:
    motor = node.motor
    assert motor is not None
    return FirmwareStats(
        watchdog_trips=motor.watchdog_trips,
        saturation_fraction=motor.saturated_fraction,
        state=motor.state_name,
    )


def _tracker_stats(node: Node) -> TrackerStats:
    tracker = node.tracker
    assert tracker is not None
    ticks = max(tracker.ticks, 1)
    return TrackerStats(
        wheel_saturation_fraction=tracker.saturated_ticks / ticks,
        degraded_fraction=tracker.degraded_ticks / ticks,
        estimator_applied=tracker.estimator.applied,
        estimator_rejected=tracker.estimator.rejected,
        estimator_late=tracker.estimator.late,
    )


def fault_summary(
    injector: FaultInjector | None, sensor: PoseSensor | None, plant: Plant | None
) -> dict[str, Any]:
    """The ``faults`` block of ``summary.json``: every kind counted (0 when off), the frame
    faults also per message."""
    frames: dict[str, Any] = injector.summary() if injector is not None else _empty_frame_summary()
    per_message = frames.pop("per_message")
    out: dict[str, Any] = dict(frames)
    out["pose_dropped"] = sensor.dropped if sensor is not None else 0
    out["pose_outliers"] = sensor.outliers if sensor is not None else 0
    counts = plant.fault_counts() if plant is not None else {}
    for kind in ("encoder_glitches", "slip_patch_steps", "motor_voltage_drops"):
        out[kind] = counts.get(kind, 0)
    out["per_message"] = per_message
    return out


def _empty_frame_summary() -> dict[str, Any]:
    return {**dict.fromkeys(FAULT_KINDS, 0), "held": 0, "tx_errors": 0, "per_message": {}}
