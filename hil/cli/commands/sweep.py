"""``hil sweep``: Monte Carlo over seeds and parameter grids, on a process pool or a Dask cluster.

``--vary KEY=V1,V2,...`` (listed values) and ``--vary KEY=A:B:N`` (N evenly spaced values) are
grid axes, ``--vary KEY=A:B`` a uniform draw per replicate; the grid is the product of the grid
axes and ``--runs N`` runs each point with seeds ``base + 0 .. base + N-1`` (see
:mod:`hil.sweep.plan`).

Outputs go to ``--out DIR`` (default ``runs/sweep-<scenario>-<timestamp>/``, a DIR that is not
empty refused unless ``--force``): ``sweep.csv`` (a row per run, written as runs finish),
``sweep.json`` (statistics, failed runs), the plots ``hist_rms_error.png`` and ``vs_<KEY>.png``,
and ``runs/NNNN/`` for the runs kept (``--keep``).
Exit code 0 when every run succeeded, 1 when some failed, 130 on Ctrl-C (finished rows are kept;
a second Ctrl-C or SIGTERM within a second of the first does not cut that cleanup short).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from hil.cli.options import (
    RUN_OPTIONS,
    add_overrides,
    add_plan_cache_option,
    add_run_options,
    add_scenario_argument,
    description,
    output_path,
    scenario_overrides,
)
from hil.cli.outputs import add_force_option, run_directory
from hil.processes import handling_stops


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="many lockstep runs over seeds and parameter grids, in parallel",
        description=description(__doc__),
    )
    add_scenario_argument(p, default=None)
    p.add_argument("--runs", type=int, default=1, metavar="N",
                   help="runs per grid point, with seeds base..base+N-1 (default 1)")  # fmt: skip
    p.add_argument(
        "--vary", action="append", default=[], metavar="KEY=SPEC",
        help="vary a scenario key (repeatable): V1,V2,... or A:B:N (grid axis), A:B (uniform "
             "draw per replicate)",
    )  # fmt: skip
    add_overrides(p, "override a scenario key in every run (repeatable), e.g. run.duration=20")
    add_run_options(p, seed_help="base seed: same as --set run.seed=N")
    add_plan_cache_option(p)
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="K",
                       help="local worker processes (default: one per CPU)")  # fmt: skip
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on the Dask cluster of this scheduler, e.g. tcp://10.0.0.5:8786 "
                            "(needs hil[cluster])")  # fmt: skip
    p.add_argument("--out", type=output_path, metavar="DIR", help="output directory")
    add_force_option(p, "the outputs of a previous sweep in --out DIR")
    p.add_argument(
        "--keep", choices=("failed", "all", "none"), default="failed",
        help="which runs keep their directory (frames, trace) under DIR/runs (default: failed)",
    )  # fmt: skip
    p.add_argument("--no-plots", action="store_true", help="do not draw the plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary line")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hil.cli.progress import ProgressBar
    from hil.sweep.executors import open_executor
    from hil.sweep.plan import make_plan
    from hil.sweep.plots import plot_sweep
    from hil.sweep.run import SweepInterrupted, run_sweep, tidy_runs

    plan = make_plan(args.scenario, scenario_overrides(args, RUN_OPTIONS), args.vary, args.runs)
    name = Path(plan.scenario).stem
    out = run_directory(args.out, f"sweep-{name}", args.force, "hil sweep", [Path(args.scenario)])
    bar = ProgressBar(plan.total, f"hil sweep {name}", unit="runs",
                      enabled=False if args.quiet else None)  # fmt: skip
    with _stopped_once():
        try:
            with bar, open_executor(args.workers, args.scheduler) as (executor, label):
                report = run_sweep(plan, out, executor, args.keep, bar.update, label)
        except SweepInterrupted as stop:
            report = stop.report
            tidy_runs(out)  # the workers are stopped: drop the directories of unfinished runs
            if not args.no_plots:
                plot_sweep(out)
            print(f"hil sweep: interrupted; {report['finished']} of {report['total']} runs "
                  f"finished, kept in {out / 'sweep.csv'}", file=sys.stderr)  # fmt: skip
            return 130
    if not args.no_plots:
        plot_sweep(out)
    shown = 5  # failed runs listed on stderr; sweep.json has them all
    for failure in report["failed"][:shown]:
        print(f"hil sweep: run {failure['run']} failed: {failure['error']}", file=sys.stderr)
    if len(report["failed"]) > shown:
        more = len(report["failed"]) - shown
        print(f"hil sweep: ... and {more} more failed runs (see sweep.json)", file=sys.stderr)
    if not args.quiet:
        print(_summary_line(name, report, out))
    return 1 if report["failed"] else 0


#: [s] a second Ctrl-C or SIGTERM this soon after the first is taken for the same stop
SAME_STOP = 1.0


@contextmanager
def _stopped_once() -> Iterator[None]:
    """While inside, the first Ctrl-C or SIGTERM stops the sweep (KeyboardInterrupt), and one
    within :data:`SAME_STOP` of it is taken for the same: ``timeout`` and a signal to the
    process group deliver two at once, and the second would cut short the cleanup that follows
    the first. A later one stops the cleanup too. Which signals:
    :func:`~hil.processes.handling_stops`."""
    first: list[float] = []

    def stop(signum: int, frame: object) -> None:
        if not first:
            first.append(time.monotonic())
            raise KeyboardInterrupt
        if time.monotonic() - first[0] > SAME_STOP:
            raise KeyboardInterrupt

    with handling_stops(stop):
        yield


def _summary_line(name: str, report: dict, out: Path) -> str:
    rms = report["metrics"]["tracking.rms_position_error"]
    settled = report["metrics"]["tracking.rms_position_error_after_settle"]
    pace = report["runs_per_minute"]
    text = (f"{name}: {report['total']} runs ({len(report['failed'])} failed) in "
            f"{report['wall_time']:.1f} s on {report['executor']}"
            f"{f', {pace:.0f} runs per minute' if pace else ''}")  # fmt: skip
    if rms["count"] and settled["count"]:
        text += (f"; RMS position error mean {rms['mean'] * 1e3:.1f} mm, "
                 f"p95 {rms['p95'] * 1e3:.1f} mm, after settling mean "
                 f"{settled['mean'] * 1e3:.1f} mm")  # fmt: skip
    return f"{text}; outputs in {out}"
