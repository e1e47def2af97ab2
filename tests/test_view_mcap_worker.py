"""A lockstep run's run.mcap is written by a worker process: the same bytes as in the run's own
process, a finished file when the run is interrupted, and the worker's error raised in the run."""

import multiprocessing

import pytest
from mcap.reader import make_reader

from hil import processes
from hil.cli.main import main
from hil.scenario.loader import load_scenario
from hil.sim.node import bus_contract
from hil.sim.run import run_lockstep
from hil.view.mcap_worker import McapWorker

WITH_MCAP = ['log.format=["blf", "mcap"]', "run.duration=3"]


def _counts(path):
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    topics = {c.id: c.topic for c in summary.channels.values()}
    return {topics[i]: n for i, n in summary.statistics.channel_message_counts.items()}


def test_the_worker_writes_the_bytes_the_run_would_write_itself(tmp_path, monkeypatch):
    scenario = load_scenario("default", WITH_MCAP)
    run_lockstep(scenario, tmp_path / "worker", plots=False)
    # on one CPU, or where fork is not available, the view runs in the run's process
    with monkeypatch.context() as patch:
        patch.setattr(processes, "usable_cpus", lambda: 1)
        run_lockstep(scenario, tmp_path / "one-cpu", plots=False)
    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["spawn"])
    run_lockstep(scenario, tmp_path / "inline", plots=False)
    worker, one_cpu, inline = (tmp_path / d / "run.mcap" for d in ("worker", "one-cpu", "inline"))
    assert worker.read_bytes() == inline.read_bytes() == one_cpu.read_bytes()
    assert _counts(worker)["/can/raw"] > 500


def test_an_interrupted_run_leaves_a_finished_file_with_every_row(tmp_path):
    def interrupt(t):
        if t >= 1.5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_lockstep(load_scenario("default", WITH_MCAP), tmp_path, interrupt, plots=False)
    rows = len((tmp_path / "trace.csv").read_text().splitlines()) - 1
    counts = _counts(tmp_path / "run.mcap")  # the summary section: the file was finished
    assert rows > 50 and counts["/pose/true"] == counts["/tracking"] == rows
    assert not multiprocessing.active_children()


def test_the_workers_error_is_raised_in_the_run(tmp_path):
    scenario = load_scenario("default")
    worker = McapWorker(scenario, bus_contract(scenario), None, tmp_path)  # a directory
    with pytest.raises(IsADirectoryError):
        worker.close()
    worker.close()  # once is enough


def test_a_sweeps_runs_write_their_files_from_inside_the_pool_workers(tmp_path):
    out = tmp_path / "sweep"
    argv = ["sweep", "default", "--runs", "2", "--workers", "2", "--keep", "all", "--out",
            str(out), "--quiet", *(f"--set={item}" for item in WITH_MCAP)]  # fmt: skip
    assert main(argv) == 0
    for run in ("0000", "0001"):
        rows = len((out / "runs" / run / "trace.csv").read_text().splitlines()) - 1
        assert _counts(out / "runs" / run / "run.mcap")["/tracking"] == rows > 100
