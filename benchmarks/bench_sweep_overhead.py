"""Sweep throughput against the loop: ``--runs`` runs of ``default`` (seeds 0..N-1) on a pool of
``--workers`` processes, against ``runs / workers`` times the loop of one run, measured in the
same run.

The loop of one run is the scheduler loop of a built node (:func:`bench_loop.loop`: no
planning, no plant or ECU construction, no summary), in this process while nothing else of the
benchmark runs; its median over ``--repeats``. The sweep is timed end to end (``run_sweep`` on
a pool opened and warmed up first, so worker start-up and imports are not counted, but each
run's scenario loading, planning or plan cache lookup, node construction, summary and files
are). Also timed: sweep runs one after another in this process (:func:`hil.sweep.run.run_one`),
whose ratio to the loop is the per-run overhead without two workers contending for the cores;
and the loop run in every worker at once, what the machine gives loops that share it, with the
sweep's ratio to that.
The target: the sweep within 1.15x of ``runs / workers`` loops (the per-run overhead in
a worker is small) on a 2-core machine that is otherwise idle. Prints both, their ratio, the
sweep's runs per minute, and the load average.

Run: ``python benchmarks/bench_sweep_overhead.py [--runs N] [--workers K] [--repeats R]``.
"""

from __future__ import annotations

from hil.cli.main import use_single_threaded_blas

use_single_threaded_blas()  # before numpy loads: measure what `hil` runs

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from bench_loop import loop

from hil.scenario.loader import load_scenario
from hil.sweep.executors import open_executor
from hil.sweep.plan import make_plan
from hil.sweep.run import run_one, run_sweep


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=32, help="runs per sweep")
    parser.add_argument("--workers", type=int, default=2, help="pool size")
    parser.add_argument("--repeats", type=int, default=3, help="sweeps timed (median)")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    scenario = load_scenario("default")
    plan = make_plan("default", [], [], args.runs)
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        root = Path(tmp)
        os.environ["HIL_PLAN_CACHE"] = str(root / "plans")  # the benchmark's, not the user's
        loop(scenario, root, timed=False)  # warm-up
        loops = [loop(scenario, root, timed=False)[0] for _ in range(max(5, args.repeats))]
        serial = []  # one sweep run after another in this process: the per-run cost, uncontended
        for spec in plan.run_specs()[: max(5, args.repeats)]:
            start = time.perf_counter()
            run_one(plan.scenario, spec.overrides(plan.overrides), str(root / "serial"))
            serial.append(time.perf_counter() - start)
        with open_executor(args.workers) as (executor, label):
            run_sweep(make_plan("default", ["run.duration=0.5"], [], 2 * args.workers),
                      root / "warm-up", executor)  # fmt: skip
            together = []  # the loop in every worker at once: what two cores give two loops
            for _ in range(max(5, args.repeats)):
                futures = [executor.submit(loop_in_a_worker, str(root))
                           for _ in range(args.workers)]  # fmt: skip
                together.append(statistics.mean(f.result() for f in futures))
            sweeps = []
            for k in range(args.repeats):
                start = time.perf_counter()
                report = run_sweep(plan, root / f"sweep-{k}", executor)
                sweeps.append(time.perf_counter() - start)
                if report["failed"]:
                    raise RuntimeError(f"{len(report['failed'])} runs failed: {report['failed']}")
    one = statistics.median(loops)
    sweep = statistics.median(sweeps)
    floor = args.runs / args.workers * one
    print(f"{args.runs} runs of default on {label}; medians")
    run = statistics.median(serial)
    print(f"  loop of one run (in this process)      {one:8.3f} s")
    print(f"  one sweep run (in this process)        {run:8.3f} s   "
          f"{run / one:.3f}x the loop")  # fmt: skip
    print(f"  {args.runs} / {args.workers} = {args.runs / args.workers:g} loops"
          f"{'':21s}{floor:8.3f} s")  # fmt: skip
    print(f"  sweep, end to end                      {sweep:8.3f} s   "
          f"{60 * args.runs / sweep:6.0f} runs per minute")  # fmt: skip
    print(f"  sweep / loops: {sweep / floor:.3f}x (target <= 1.15x)")
    both = statistics.median(together)
    print(f"  loop of one run, {args.workers} at once (one per worker) {both:8.3f} s   "
          f"{both / one:.3f}x the loop")  # fmt: skip
    print(f"  sweep / {args.runs / args.workers:g} loops at once: "
          f"{sweep / (args.runs / args.workers * both):.3f}x")  # fmt: skip
    print(f"load average (1 min): {load_before:.2f} before, {os.getloadavg()[0]:.2f} after, "
          f"on {os.cpu_count()} CPUs")  # fmt: skip


def loop_in_a_worker(directory: str) -> float:
    """Wall time [s] of one loop of ``default`` in a pool worker (after one untimed)."""
    scenario = load_scenario("default")
    loop(scenario, Path(directory), timed=False)
    return loop(scenario, Path(directory), timed=False)[0]


if __name__ == "__main__":
    main()
