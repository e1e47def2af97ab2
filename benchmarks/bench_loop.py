"""Speed of the whole lockstep loop against the physics-only floor, measured in the same run.

Prints (best of ``--repeats`` interleaved runs):

1. the physics-only floor of the PyBullet scenario: the same robot and physics rate, constant
   (zero) torques, no motor model, no ECUs (:func:`hil.world.physics_floor.physics_floor`), for
   as many steps as the scenario simulates; and the floor of the scenario's motion: the same
   bare loop fed, step by step, the wheel torques a run of the scenario applied (recorded once,
   before the timed runs), from the scenario's initial pose, so the robot drives the scenario's
   path with no motor model and no ECUs - what any implementation of the loop pays at least
   (the benchmark stops unless that floor ends at the run's final pose, to the bit);
2. the full loop of that scenario (``default``): the wall time of
   ``run_lockstep(..., plots=False)`` end to end (building the node - the reference included,
   taken from the plan cache as a repeated run does; shown apart: planning it, and taking it
   from the cache, which the benchmark keeps in a temporary directory of its own; the PyBullet
   world built anew, as in one ``hil run`` -, the run, the summary and its metrics), and of the
   scheduler loop
   alone (node already built), in wall and CPU time (the process's, less disturbed by other
   work on a shared machine); ratios to both floors and real-time factors;
3. the same for the ideal-plant scenario ``paper-fig4``, and for each ``--ideal-variant``
   (``paper-fig4`` with one more ``KEY=VALUE`` override, e.g. ``firmware.rate_hz=200``);
4. for each, the time per task per simulated second (sensor, motor, tracker, trace row, plant,
   recorder) and what is left to the scheduler, from a separate run with a timer around each
   task (the timers add about 0.1 us per call, counted under the scheduler).

Run: ``python benchmarks/bench_loop.py [--repeats R] [--duration S] [--ideal-duration S]
[--ideal-variant KEY=VALUE ...]``.
"""

from __future__ import annotations

from hil.cli.main import use_single_threaded_blas

use_single_threaded_blas()  # before numpy loads: measure what `hil` runs

import argparse
import os
import tempfile
import time
import uuid
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path

from hil.can.bus import lockstep_bus
from hil.report.trace import TraceRow, TraceWriter
from hil.scenario.loader import load_scenario
from hil.scenario.sections import Scenario
from hil.sim.clock import SimClock
from hil.sim.node import ROLES, build_node
from hil.sim.run import run_lockstep, trace_rows
from hil.sim.scheduler import PeriodicTask, Scheduler
from hil.world import world_pool
from hil.world.physics_floor import physics_floor
from hil.world.plant import Plant

COMPONENTS = ("sensor", "motor", "tracker", "trace", "plant", "recorder")


def pybullet_scenario(duration: float | None) -> tuple[Scenario, str]:
    """The default scenario (PyBullet plant, planned reference), for ``duration`` if given."""
    overrides = [] if duration is None else [f"run.duration={duration!r}"]
    return load_scenario("default", overrides), "default"


def ideal_scenario(duration: float | None, variant: str | None = None) -> Scenario:
    overrides = [] if duration is None else [f"run.duration={duration!r}"]
    return load_scenario("paper-fig4", overrides + ([variant] if variant else []))


def reference_time(scenario: Scenario, cached: bool) -> float:
    """Wall time [s] of building the scenario's reference: planning it, for ``plan``, or with
    ``cached`` taking the plan from the plan cache (which holds it)."""
    from hil.scenario import plan_cache
    from hil.scenario.reference import build_reference

    plan_cache.clear_memory()  # a new process's lookup: from disk
    saved = os.environ[plan_cache.ENV]
    if not cached:
        os.environ[plan_cache.ENV] = "off"
    try:
        start = time.perf_counter()
        build_reference(scenario)
        return time.perf_counter() - start
    finally:
        os.environ[plan_cache.ENV] = saved


def end_to_end(scenario: Scenario, directory: Path) -> float:
    """Wall time [s] of ``run_lockstep`` without plots, its PyBullet world built anew (as in
    one ``hil run``; not the settled world an earlier run of this process left in
    :mod:`hil.world.world_pool`)."""
    world_pool.clear()
    start = time.perf_counter()
    run_lockstep(scenario, directory / uuid.uuid4().hex, plots=False)
    return time.perf_counter() - start


def loop(
    scenario: Scenario, directory: Path, timed: bool, torques: list | None = None
) -> tuple[float, float, dict[str, float], tuple[float, float, float] | None]:
    """The scheduler loop of ``scenario`` on a built node, as :func:`hil.sim.run.run_node` wires
    it (the trace row after each tracker tick); wall and CPU time [s], when ``timed`` the wall
    time of each component [s], and the plant's final pose (None without a plant). With a
    ``torques`` list, appends to it the (left, right) wheel torques [N m] of each plant step."""
    out = directory / uuid.uuid4().hex
    out.mkdir()
    channel = f"bench-loop-{uuid.uuid4().hex}"
    spent = dict.fromkeys(COMPONENTS, 0.0)
    with ExitStack() as stack:
        node = build_node(scenario, ROLES, lambda: lockstep_bus(channel), stack,
                          out / f"frames.{scenario.log.frames}")  # fmt: skip
        trace = TraceWriter(stack.enter_context(open(out / "trace.csv", "w")), TraceRow, keep=True)
        row = trace_rows(node, [trace.append])
        tasks = []
        for task in node.tasks():
            run = task.run
            if task.name == "plant" and torques is not None:
                run = _recording_torques(run, node.plant, scenario, torques)
            if task.name == "tracker":
                run = _then(run, row, spent if timed else None)
            elif timed:
                run = _timer(run, spent, task.name)
            tasks.append(PeriodicTask(task.name, task.rate_hz, run, task.priority))
        scheduler = Scheduler(SimClock(), tasks)
        start, cpu = time.perf_counter(), time.process_time()
        scheduler.run(scenario.run.duration)
        node.drain(0.0)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        return wall, cpu, spent, None if node.plant is None else node.plant.pose()


def _recording_torques(
    run: Callable[[float], None], plant: Plant, scenario: Scenario, torques: list
) -> Callable[[float], None]:
    """The plant task ``run`` (one ``plant.step()``), appending after each step its wheel
    torques ``G k_t i - b w`` [N m] (the speed ``w`` read before the step, as the plant's motor
    model uses it) to ``torques``. It wraps the task rather than replacing the plant's method."""
    motor = scenario.robot.motor
    per_amp, viscous = motor.k_t * motor.gear_ratio, motor.viscous_friction

    def recording(now: float) -> None:
        w_left, w_right = plant.wheel_speeds()
        run(now)
        i_left, i_right = plant.motor_currents()
        torques.append((per_amp * i_left - viscous * w_left, per_amp * i_right - viscous * w_right))

    return recording


def _timer(run: Callable[[float], None], spent: dict[str, float], name: str):
    clock = time.perf_counter

    def timed(now: float) -> None:
        start = clock()
        run(now)
        spent[name] += clock() - start

    return timed


def _then(first: Callable[[float], None], row: Callable[[float], None], spent):
    if spent is None:

        def both(now: float) -> None:
            first(now)
            row(now)

        return both
    clock = time.perf_counter

    def both_timed(now: float) -> None:
        start = clock()
        first(now)
        middle = clock()
        row(now)
        spent["tracker"] += middle - start
        spent["trace"] += clock() - middle

    return both_timed


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="interleaved runs (best kept)")
    parser.add_argument(
        "--duration", type=float, default=None,
        help="simulated seconds of the PyBullet scenario (default: the default scenario's)",
    )  # fmt: skip
    parser.add_argument(
        "--ideal-duration", type=float, default=None,
        help="simulated seconds of paper-fig4 (default: its own, 30 s)",
    )  # fmt: skip
    parser.add_argument(
        "--ideal-variant", action="append", default=[], metavar="KEY=VALUE",
        help="also measure paper-fig4 with this override (repeatable)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    pybullet, label = pybullet_scenario(args.duration)
    cases = {"pybullet": pybullet, "ideal": ideal_scenario(args.ideal_duration)}
    for variant in args.ideal_variant:
        cases[f"ideal {variant}"] = ideal_scenario(args.ideal_duration, variant)
    dt = 1.0 / pybullet.plant.rate_hz
    steps = round(pybullet.run.duration * pybullet.plant.rate_hz)
    best: dict[str, float] = {}
    breakdown: dict[str, dict[str, float]] = {}

    def record(key: str, seconds: float) -> None:
        best[key] = min(best.get(key, float("inf")), seconds)

    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        os.environ["HIL_PLAN_CACHE"] = str(directory / "plans")  # the benchmark's own cache
        applied: list[tuple[float, float]] = []
        end = loop(pybullet, directory, timed=False, torques=applied)[3]
        start = pybullet.robot.initial_pose
        for _ in range(args.repeats):
            record("floor", physics_floor(pybullet.robot, dt, steps).seconds)
            motion = physics_floor(pybullet.robot, dt, steps, applied, start)
            if motion.pose != end:
                raise SystemExit(f"the motion floor ended at {motion.pose}, the run at {end}")
            record("motion floor", motion.seconds)
            for name, scenario in cases.items():
                record(f"{name} reference", reference_time(scenario, cached=False))
                record(f"{name} cached reference", reference_time(scenario, cached=True))
                record(f"{name} end-to-end", end_to_end(scenario, directory))
                wall, cpu, _, _ = loop(scenario, directory, timed=False)
                record(f"{name} loop", wall)
                record(f"{name} loop cpu", cpu)
                total, _, spent, _ = loop(scenario, directory, timed=True)
                if total < best.get(f"{name} timed", float("inf")):
                    best[f"{name} timed"] = total
                    breakdown[name] = spent

    floor, motion = best["floor"], best["motion floor"]
    print(f"best of {args.repeats} runs; PyBullet scenario: {label}")
    for what, seconds in (("physics-only floor", floor), (f"floor of {label}'s motion", motion)):
        print(
            f"{what}: {steps} steps of {dt:.6g} s in {seconds:.3f} s = "
            f"{seconds / steps * 1e6:.2f} us/step, {seconds / floor:.2f}x the floor, "
            f"{pybullet.run.duration / seconds:.0f}x real time"
        )
    width = max(len(name) for name in cases) + 12
    print(
        f"{'':{width}s}{'sim s':>6s}{'seconds':>9s}{'x floor':>9s}{'x motion':>10s}"
        f"{'x real time':>13s}   (reference built in: planned / from the plan cache)"
    )
    for name, scenario in cases.items():
        duration = scenario.run.duration
        for what in ("end-to-end", "loop", "loop cpu"):
            seconds = best[f"{name} {what}"]
            ratios = (
                f"{seconds / floor:9.2f}{seconds / motion:10.2f}"
                if name == "pybullet"
                else f"{'':19s}"
            )
            planned, cached = best[f"{name} reference"], best[f"{name} cached reference"]
            note = f"   ({planned:.3f} s / {cached:.3f} s)" if what == "end-to-end" else ""
            print(
                f"{name + ' ' + what:{width}s}{duration:6.1f}{seconds:9.3f}{ratios}"
                f"{duration / seconds:13.1f}{note}"
            )
    print("time per simulated second [ms], from the run with a timer around each task")
    column = max(10, *(len(name) + 2 for name in cases))
    print(f"{'':12s}" + "".join(f"{name:>{column}s}" for name in cases))
    rows = {}
    for name, scenario in cases.items():
        spent = breakdown[name]
        scheduler = best[f"{name} timed"] - sum(spent.values())
        rows[name] = {**spent, "scheduler": scheduler, "total": best[f"{name} timed"]}
        rows[name] = {k: v / scenario.run.duration * 1e3 for k, v in rows[name].items()}
    for component in (*COMPONENTS, "scheduler", "total"):
        values = "".join(f"{rows[name][component]:{column}.2f}" for name in cases)
        print(f"{component:12s}{values}")


if __name__ == "__main__":
    main()
