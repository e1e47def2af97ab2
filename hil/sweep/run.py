"""Sweeps: independent lockstep runs mapped over a ``concurrent.futures.Executor``.

The runs of a :class:`~hil.sweep.plan.SweepPlan` are submitted to a local process pool or to a
Dask cluster (:func:`open_executor`) as calls of :func:`run_one`, a top-level function of plain
data (scenario name or path, ``--set`` list, run directory), so they pickle to either. Each run
is a whole :func:`hil.sim.run.run_lockstep` in a worker process; runs share no state (each has a
private virtual CAN channel, its own plant and its own seed), so a run's results do not depend
on the executor, the number of workers or the order the runs finish in. Only ``wall_time`` and
``realtime_factor`` measure the machine (:data:`MACHINE_METRICS`). A run is pure Python and
holds the GIL: give Dask workers one thread each (``dask worker --nthreads 1 --nworkers K``) and
as many workers as cores. The workers need this package (``pip install 'diffdrive-hil[cluster]'``).

Outputs in the sweep directory:

- ``sweep.csv``: one row per finished run, **in completion order** (sort by ``run``), flushed
  after each row: ``run, point, replicate, seed``, one column per varied key (its TOML text),
  :data:`METRICS`, :data:`TEXT_METRICS` and ``error`` (empty for a run that succeeded; a failed
  run's metrics are empty).
- ``sweep.json``: the plan, per metric ``count, mean, p50, p95, max`` over the runs that
  succeeded (``count`` is the number of defined values: ``tracking.settle_time`` is empty for a
  run that never settled), the same per grid point, and every failed run with its error and the
  ``hil run`` command that reproduces it. Written at the end, and on Ctrl-C.
- ``runs/NNNN/`` (``NNNN`` = ``run``): a run's ``scenario.toml``, ``frames.<fmt>``, ``trace.csv``
  and ``summary.json``, kept for the runs that failed (with ``error.txt``, the traceback;
  ``keep="failed"``, the default), for every run (``keep="all"``) or for none (``keep="none"``:
  runs go to a temporary directory on the worker). With a remote cluster, a scenario file and
  the sweep directory must be visible to the workers at the same path (or use ``keep="none"``
  and a built-in scenario).
"""

from __future__ import annotations

import csv
import json
import shutil
import tempfile
import time
import traceback
from collections.abc import Callable
from concurrent.futures import Executor, Future, as_completed
from pathlib import Path
from typing import Any

from hil.sim.summary import RunSummary
from hil.sweep.executors import one_line
from hil.sweep.plan import RunSpec, SweepError, SweepPlan
from hil.sweep.report import (
    METRICS,
    TEXT_METRICS,
    Outcome,
    build_report,
    read_sweep,
    summary_values,
    sweep_row,
)

#: What :func:`run_one` keeps of a run's directory.
KEEP = ("failed", "all", "none")


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep, raised after ``sweep.csv`` and ``sweep.json`` are written;
    ``report`` is what ``sweep.json`` holds."""

    def __init__(self, report: dict[str, Any]) -> None:
        super().__init__("sweep interrupted")
        self.report = report


def run_one(scenario: str, overrides: list[str], run_dir: str, keep: str = "failed") -> RunSummary:
    """One sweep run in a worker: load the scenario with ``overrides``, run it in lockstep
    (no plots) in ``run_dir`` and return its summary.

    What is left in ``run_dir`` depends on ``keep`` (see :data:`KEEP` and the module
    docstring). Exceptions propagate to the caller's future; a kept failed run has the
    traceback in ``error.txt``.
    """
    from hil.scenario.loader import load_scenario
    from hil.sim.run import SCENARIO_FILE, run_lockstep

    if keep == "none":
        with tempfile.TemporaryDirectory(prefix="hil-sweep-") as tmp:
            return run_lockstep(load_scenario(scenario, overrides), Path(tmp), plots=False)
    out = Path(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    loaded = None
    try:
        loaded = load_scenario(scenario, overrides)
        summary = run_lockstep(loaded, out, plots=False)
    except Exception:
        if loaded is not None:  # to repeat it by, also when it never started (and wrote none)
            (out / SCENARIO_FILE).write_text(loaded.to_toml(), encoding="utf-8")
        (out / "error.txt").write_text(traceback.format_exc(), encoding="utf-8")
        raise
    if keep == "failed":
        shutil.rmtree(out)
    return summary


def run_sweep(
    plan: SweepPlan,
    out_dir: Path,
    executor: Executor,
    keep: str = "failed",
    on_progress: Callable[[int], None] | None = None,
    executor_label: str = "",
) -> dict[str, Any]:
    """Run every run of ``plan`` on ``executor``, writing ``sweep.csv`` as runs finish and
    ``sweep.json`` at the end; return the report (the content of ``sweep.json``).

    A run that raises is a row with its ``error`` and does not stop the sweep.

    Parameters
    ----------
    plan : SweepPlan
    out_dir : Path
        The sweep directory (created); per-run directories are ``out_dir/runs/NNNN``.
    executor : concurrent.futures.Executor
        Anything with ``submit`` returning concurrent futures (see :func:`open_executor`).
    keep : {"failed", "all", "none"}
        Which run directories to keep.
    on_progress : callable, optional
        Called with the number of finished runs after each one.
    executor_label : str
        How the executor is described in ``sweep.json``.

    Raises
    ------
    SweepInterrupted
        On Ctrl-C: pending runs were cancelled, finished rows are in ``sweep.csv`` and
        ``sweep.json`` is written (``"interrupted": true``). Runs still running may leave a
        partial directory: call :func:`tidy_runs` once the executor is closed.
    SweepError
        ``keep`` is not one of :data:`KEEP`.
    """
    if keep not in KEEP:
        raise SweepError(f"keep must be one of {', '.join(KEEP)}, got {keep!r}")
    out_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    done: list[Outcome] = []
    interrupted = False
    with open(out_dir / "sweep.csv", "w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(["run", "point", "replicate", "seed", *plan.keys, *METRICS,
                         *TEXT_METRICS, "error"])  # fmt: skip
        stream.flush()
        futures = _submit(plan, out_dir, executor, keep)
        try:
            for future in as_completed(futures):
                spec = futures[future]
                values, error = _outcome(future)
                writer.writerow(sweep_row(spec, plan.keys, values, error))
                stream.flush()
                done.append((spec, values, error))
                if on_progress is not None:
                    on_progress(len(done))
        except KeyboardInterrupt:
            interrupted = True
            for future in futures:
                future.cancel()
    if not interrupted:
        tidy_runs(out_dir)
    wall_time = time.perf_counter() - start
    report = build_report(plan, done, keep, executor_label, wall_time, interrupted)
    text = json.dumps(report, indent=2, allow_nan=False)
    (out_dir / "sweep.json").write_text(text + "\n", encoding="utf-8")
    if interrupted:
        raise SweepInterrupted(report)
    return report


def _submit(plan: SweepPlan, out_dir: Path, executor: Executor, keep: str) -> dict[Future, RunSpec]:
    """Every run of ``plan`` submitted to ``executor`` (run directories ``runs/NNNN``)."""
    specs = plan.run_specs()
    width = max(4, len(str(len(specs) - 1)))
    futures: dict[Future, RunSpec] = {}
    for spec in specs:
        run_dir = out_dir / "runs" / f"{spec.run:0{width}d}"
        args = (plan.scenario, spec.overrides(plan.overrides), str(run_dir), keep)
        futures[executor.submit(run_one, *args)] = spec
    return futures


def tidy_runs(out_dir: Path) -> None:
    """Remove the run directories of runs that have no row in ``sweep.csv`` (runs abandoned on
    Ctrl-C, once the workers are stopped) and ``runs/`` itself when no run was kept."""
    runs = out_dir / "runs"
    if not runs.is_dir():
        return
    finished = {int(r["run"]) for r in read_sweep(out_dir / "sweep.csv")}
    for run_dir in runs.iterdir():
        if run_dir.is_dir() and run_dir.name.isdigit() and int(run_dir.name) not in finished:
            shutil.rmtree(run_dir)
    if not any(runs.iterdir()):
        runs.rmdir()


# -- internals --------------------------------------------------------------------------------


def _outcome(future: Future) -> tuple[dict[str, Any] | None, str]:
    """The metrics of a finished run, or None and its error on one line."""
    if future.cancelled():
        return None, "cancelled"
    exc = future.exception()
    if exc is not None:
        return None, f"{type(exc).__name__}: {one_line(exc)}"
    return summary_values(future.result()), ""
