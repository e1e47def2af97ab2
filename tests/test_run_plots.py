"""The run plots: every figure drawn from a written trace, log labels in plain text."""

import itertools
import json
import multiprocessing
import os
import time

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hil.report.plot_workers import PlotWorkers
from hil.report.run_plots import (
    FIGURES,
    MINOR_TICKS_AHEAD,
    TICKS_AHEAD,
    blank,
    plain_log_labels,
    plain_power,
    plot_run,
    ticks_ahead,
)
from hil.report.trace import TraceRow, TraceWriter


@pytest.mark.parametrize(
    ("mathtext", "plain"),
    [
        (r"$\mathdefault{10^{-3}}$", "10⁻³"),
        (r"$\mathdefault{10^{12}}$", "10¹²"),
        (r"$\mathdefault{2\times10^{-3}}$", "2\N{MULTIPLICATION SIGN}10⁻³"),
        (r"$\mathdefault{-10^{2}}$", "-10²"),
        (r"$\mathdefault{1}$", "1"),
        ("", ""),
    ],
)
def test_log_labels_read_as_matplotlibs_in_plain_text(mathtext, plain):
    assert plain_power(mathtext) == plain


@pytest.mark.parametrize("span", [(2e-3, 6e-3), (1e-7, 1e-1)], ids=["short", "decades"])
def test_a_log_axis_has_matplotlibs_labels_in_plain_text(span):
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.semilogy([0.0, 1.0], span)
    default = [t.get_text() for t in _labels(fig, ax)]
    plain_log_labels(ax)
    labels = [t.get_text() for t in _labels(fig, ax)]
    assert [plain_power(text) for text in default] == labels
    assert any(labels) and not any("$" in text for text in labels)


def _labels(fig, ax):
    fig.canvas.draw()
    return ax.get_yticklabels() + ax.get_yticklabels(minor=True)


def test_a_trace_gives_the_four_figures(tmp_path):
    _trace(tmp_path)
    written = plot_run(tmp_path, voltage_max=12.0)
    assert [p.name for p in written] == ["path.png", "errors.png", "inputs.png", "wheels.png"]
    assert all(p.stat().st_size > 10_000 for p in written)


def _trace(directory):
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / "trace.csv", "w", encoding="utf-8") as stream:
        trace = TraceWriter(stream, TraceRow)
        for k in range(50):
            t = 0.02 * k
            trace.append(TraceRow(t, t, 0.0, 0.0, t, 0.01, 0.0, t, 0.01, 0.0, 0.0, 0.01 * (1 - t),
                                  0.0, 1.0, 0.0, 1.0, 0.1, 20.0, 20.0, 19.0, 19.5, 3.0, 3.1,
                                  0, 0, 1))  # fmt: skip
    return directory


@pytest.mark.parametrize("steps", [None, 3], ids=["all", "stopped-early"])
def test_ticks_made_ahead_leave_every_pixel_as_it_was_and_are_all_drawing_needs(tmp_path, steps):
    here, there = _trace(tmp_path / "here"), _trace(tmp_path / "there")
    expected = plot_run(here, voltage_max=12.0)
    blanks = {name: blank(name) for name in FIGURES}
    for figure in blanks.values():  # a worker whose job arrives after `steps` axes stops there
        for _ in itertools.islice(ticks_ahead(figure), steps):
            pass
    axes = [ax for _, axs in blanks.values() for ax in np.atleast_1d(axs)]
    written = plot_run(there, voltage_max=12.0, blanks=blanks)
    for mine, theirs in zip(written, expected, strict=True):
        assert mine.read_bytes() == theirs.read_bytes(), mine.name
    if steps is None:
        made = {(len(ax.xaxis.majorTicks), len(ax.yaxis.majorTicks)) for ax in axes}
        assert made == {(TICKS_AHEAD, TICKS_AHEAD)}  # drawing made no more
        assert [len(ax.yaxis.minorTicks) for ax in axes if ax.get_yscale() == "log"] == [
            MINOR_TICKS_AHEAD
        ]


@pytest.mark.parametrize(
    "fork, methods",
    [(True, None), (False, None), (True, ["spawn"])],
    ids=["workers", "in-process", "no-fork-method"],
)
def test_plot_workers_draw_what_plot_run_draws(tmp_path, monkeypatch, fork, methods):
    if methods is not None:  # where processes cannot be forked the figures are drawn here
        monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: methods)
    here, there = _trace(tmp_path / "here"), _trace(tmp_path / "there")
    expected = plot_run(here, voltage_max=12.0)
    with PlotWorkers(fork=fork) as workers:
        assert (workers._process is not None) == (fork and methods is None)
        written = workers.plot(there, voltage_max=12.0)
    assert [p.name for p in written] == [p.name for p in expected]
    for mine, theirs in zip(written, expected, strict=True):
        assert mine.read_bytes() == theirs.read_bytes(), mine.name


def test_a_worker_error_is_raised_in_the_run(tmp_path):
    with PlotWorkers() as workers, pytest.raises(FileNotFoundError):
        workers.plot(tmp_path / "no-run-here")


def test_workers_left_without_a_job_stop(tmp_path):
    workers = PlotWorkers()
    workers.close()
    with pytest.raises(KeyboardInterrupt), PlotWorkers() as workers:
        raise KeyboardInterrupt  # a run interrupted before its plots: the workers stop at once
    assert workers._process is None


def test_shares_cover_every_figure_once(tmp_path):
    run = _trace(tmp_path / "run")
    with (
        PlotWorkers(shares=(("path",), ("errors", "inputs"))) as workers,
        pytest.raises(ValueError, match="every figure"),
    ):
        workers.plot(run)


def _poll(condition, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


def _gone(pid):
    """True once process ``pid`` has exited (a zombie not yet reaped counts as gone)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    with open(f"/proc/{pid}/stat") as stat:
        return stat.read().rsplit(")", 1)[1].split()[0] == "Z"


def test_a_run_stopped_while_its_plots_are_drawn_stops_every_worker_and_says_it_is_whole(
    tmp_path, monkeypatch, capfd
):
    import hil.report.run_plots as run_plots
    from hil.cli.main import main
    from hil.report.plot_workers import SHARES

    drawing = tmp_path / "drawing"
    drawing.mkdir()

    def drawing_for_a_minute(run_dir, voltage_max=None, share=None, blanks=None):
        (drawing / str(os.getpid())).touch()
        time.sleep(60.0)
        return []

    def interrupted_while_drawn(self, run_dir, voltage_max=None):
        for connection in self._connections:
            connection.send((run_dir, voltage_max))
        _poll(lambda: len(list(drawing.iterdir())) == len(SHARES))
        raise KeyboardInterrupt  # Ctrl-C while every worker draws

    monkeypatch.setattr(run_plots, "plot_run", drawing_for_a_minute)  # the workers fork after
    monkeypatch.setattr(PlotWorkers, "plot", interrupted_while_drawn)
    out = tmp_path / "run"
    assert main(["run", "paper-fig4", "--duration", "0.5", "--quiet", "--out", str(out)]) == 130
    pids = [int(p.name) for p in drawing.iterdir()]
    _poll(lambda: all(_gone(pid) for pid in pids), timeout=5.0)  # not after their minute
    err = capfd.readouterr().err
    assert err == f"hil run: interrupted after the run, while its plots were drawn: the run is " \
                  f"whole in {out}\n"  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is False and summary["duration"] == 0.5
