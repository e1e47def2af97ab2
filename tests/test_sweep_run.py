"""Sweeps on real executors: per-run results independent of the executor, failures kept as rows,
run directories kept as asked, statistics consistent with the table."""

import json
import math
import shlex
import signal

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hil.cli.main import main
from hil.scenario.loader import load_scenario
from hil.sim.summary import RunSummary
from hil.sweep.executors import open_executor
from hil.sweep.plan import make_plan
from hil.sweep.plots import plot_sweep
from hil.sweep.report import (
    MACHINE_METRICS,
    METRICS,
    TEXT_METRICS,
    metric_stats,
    read_sweep,
    rerun_command,
    summary_values,
)
from hil.sweep.run import run_sweep

# 8 runs of 3 s: two grid points x 4 replicates, with a uniform draw per replicate
EIGHT = dict(
    scenario="paper-fig4",
    overrides=["run.duration=3", "run.seed=11"],
    vary=["controller.zeta=0.5,0.8", "sensor.sigma_xy=0.001:0.02"],
    runs=4,
)


def _results(out):
    """Per-run results without the machine-dependent metrics, by run."""
    rows = read_sweep(out / "sweep.csv")
    return {int(r["run"]): {k: v for k, v in r.items() if k not in MACHINE_METRICS} for r in rows}


@pytest.mark.slow
def test_per_run_results_do_not_depend_on_the_executor(tmp_path):
    from distributed import LocalCluster

    plan = make_plan(**EIGHT)
    results = {}
    for workers in (1, 2):
        with open_executor(workers) as (executor, label):
            report = run_sweep(plan, tmp_path / f"pool{workers}", executor, executor_label=label)
        assert report["succeeded"] == 8 and report["failed"] == []
        results[label] = _results(tmp_path / f"pool{workers}")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:  # fmt: skip
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        with open_executor(scheduler=cluster.scheduler_address) as (executor, label):
            run_sweep(plan, tmp_path / "dask", executor, executor_label=label)
        results[label] = _results(tmp_path / "dask")
    assert list(results) == [
        "a process pool of 1 worker",
        "a process pool of 2 workers",
        f"Dask cluster at {cluster.scheduler_address} (2 workers, 2 threads)",
    ]
    first, *others = results.values()
    assert sorted(first) == list(range(8))
    for other in others:
        assert other == first
    # the comparison is not vacuous: seeds, draws and grid values all change the results
    rms = [first[r]["tracking.rms_position_error"] for r in range(8)]
    assert len(set(rms)) == 8
    assert [int(first[r]["seed"]) for r in range(8)] == [11, 12, 13, 14] * 2


def test_a_sweep_run_is_the_run_its_rerun_command_makes(tmp_path):
    plan = make_plan(**{**EIGHT, "runs": 1, "vary": ["sensor.sigma_xy=0.001:0.02"]})
    with open_executor(1) as (executor, _):
        run_sweep(plan, tmp_path / "sweep", executor, keep="all")
    (row,) = read_sweep(tmp_path / "sweep" / "sweep.csv")
    (spec,) = plan.run_specs()
    command = shlex.split(rerun_command(plan, spec))
    assert command[:3] == ["hil", "run", "paper-fig4"]
    assert main([*command[1:], "--out", str(tmp_path / "rerun"), "--quiet"]) == 0
    expected = summary_values(RunSummary.read(tmp_path / "rerun" / "summary.json"))
    for metric in (*METRICS, *TEXT_METRICS):
        if metric not in MACHINE_METRICS:
            assert row[metric] == ("" if expected[metric] is None else str(expected[metric]))
    # the kept run directory holds the same run: its scenario and frame log
    kept = tmp_path / "sweep" / "runs" / "0000"
    assert load_scenario(str(kept / "scenario.toml")) == load_scenario(
        "paper-fig4", spec.overrides(plan.overrides)
    )
    assert (kept / "frames.blf").read_bytes() == (tmp_path / "rerun" / "frames.blf").read_bytes()


def test_failed_runs_are_rows_and_keep_their_directory(tmp_path):
    # a start speed of 3 m/s loads but cannot be planned: those runs fail inside the worker
    out = tmp_path / "sweep"
    argv = ["sweep", "paper-fig4", "--duration", "2", "--runs", "2", "--workers", "2",
            "--set", "reference.kind=plan", "--vary", "reference.plan.start_speed=0.0,3.0",
            "--out", str(out), "--quiet"]  # fmt: skip
    assert main(argv) == 1  # some runs failed
    rows = read_sweep(out / "sweep.csv")
    assert [r["run"] for r in rows] == ["0", "1", "2", "3"]
    for r in rows:
        failed = r["reference.plan.start_speed"] == "3.0"
        assert bool(r["error"]) == failed
        assert all(r[m] == "" for m in METRICS) == failed
    assert "start speed" in rows[2]["error"] and "\n" not in rows[2]["error"]
    report = json.loads((out / "sweep.json").read_text())
    assert (report["total"], report["finished"], report["succeeded"]) == (4, 4, 2)
    assert [f["run"] for f in report["failed"]] == [2, 3]
    assert report["failed"][0]["error"] == rows[2]["error"]
    assert report["failed"][0]["rerun"].endswith(
        "--set reference.plan.start_speed=3.0 --set run.seed=0"
    )
    # keep=failed: only the failed runs have a directory, with the traceback and scenario
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["0002", "0003"]
    for name in ("0002", "0003"):
        assert "start speed" in (out / "runs" / name / "error.txt").read_text()
        assert (out / "runs" / name / "scenario.toml").is_file()
    # plots: the histogram and one figure per varied key
    assert sorted(p.name for p in out.glob("*.png")) == [
        "hist_rms_error.png",
        "vs_reference.plan.start_speed.png",
    ]


def test_keep_none_leaves_no_run_directory_and_all_keeps_every_run(tmp_path):
    plan = make_plan("paper-fig4", ["run.duration=1"], ["controller.zeta=0.5,0.7"], 1)
    with open_executor(2) as (executor, _):
        run_sweep(plan, tmp_path / "none", executor, keep="none")
        run_sweep(plan, tmp_path / "all", executor, keep="all")
    assert not (tmp_path / "none" / "runs").exists()
    for run in ("0000", "0001"):
        kept = tmp_path / "all" / "runs" / run
        assert {p.name for p in kept.iterdir()} == {
            "scenario.toml", "frames.blf", "trace.csv", "summary.json"
        }  # fmt: skip


def test_report_statistics_are_those_of_the_table(tmp_path):
    plan = make_plan("paper-fig4", ["run.duration=2"], ["controller.zeta=0.5,0.7"], 3)
    with open_executor(2) as (executor, _):
        report = run_sweep(plan, tmp_path, executor)
    rows = read_sweep(tmp_path / "sweep.csv")
    assert len(rows) == 6
    for metric in METRICS:
        column = [float(r[metric]) if r[metric] else None for r in rows]
        assert report["metrics"][metric] == metric_stats(column), metric
    for point in report["by_point"]:
        mine = [r for r in rows if int(r["point"]) == point["point"]]
        assert {r["controller.zeta"] for r in mine} == {point["params"]["controller.zeta"]}
        column = [float(r["tracking.rms_position_error"]) for r in mine]
        assert point["metrics"]["tracking.rms_position_error"] == metric_stats(column)
    assert len(plot_sweep(tmp_path)) == 2


finite = st.floats(-1e6, 1e6, allow_nan=False)


@given(st.lists(st.one_of(finite, st.none(), st.just(math.nan)), max_size=40))
def test_metric_stats_ignore_undefined_values_and_are_ordered(values):
    stats = metric_stats(values)
    defined = sorted(v for v in values if v is not None and not math.isnan(v))
    assert stats["count"] == len(defined)
    if not defined:
        assert stats == {"count": 0, "mean": None, "p50": None, "p95": None, "max": None}
        return
    tol = 1e-9 * max(1.0, abs(defined[0]), abs(defined[-1]))
    assert stats["max"] == defined[-1]
    assert defined[0] - tol <= stats["mean"] <= defined[-1] + tol
    assert defined[0] - tol <= stats["p50"] <= stats["p95"] + tol <= stats["max"] + 2 * tol
    n = len(defined)
    median = defined[n // 2] if n % 2 else 0.5 * (defined[n // 2 - 1] + defined[n // 2])
    assert stats["p50"] == pytest.approx(median, abs=tol)


def test_the_rerun_command_of_a_file_scenario_works_from_anywhere(tmp_path, monkeypatch):
    (tmp_path / "mine.toml").write_text("[run]\nduration = 1.0\n")
    monkeypatch.chdir(tmp_path)
    plan = make_plan("mine.toml", [], ["controller.zeta=0.5,0.7"], 1)
    command = shlex.split(rerun_command(plan, plan.run_specs()[1]))
    assert command[:3] == ["hil", "run", str(tmp_path / "mine.toml")]
    assert command[3:] == ["--set", "controller.zeta=0.7", "--set", "run.seed=0"]


def _signal_handlers():
    return signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)


def test_pool_workers_leave_ctrl_c_to_the_sweep_and_die_on_sigterm():
    def as_hil_does(signum, frame):  # hil turns SIGTERM into Ctrl-C; a fork inherits that
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, as_hil_does)
    try:
        with open_executor(1) as (executor, _):
            handlers = executor.submit(_signal_handlers).result(timeout=60)
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert handlers == (signal.SIG_IGN, signal.SIG_DFL)
