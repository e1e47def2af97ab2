"""Plotting many signals readably: one subplot per unit with its legend beside the axes (never
over them), subplots as tall as their legends, the figure growing with them, a bound on the
subplot count; and a plot with nothing to draw is refused with one line and no file."""

import subprocess
import sys

import can
import matplotlib
import matplotlib.pyplot as plt
import pytest

from hil.can.codec import Codec
from hil.can.e2e import frame_crc
from hil.can.recorder import Recorder
from hil.logs.decode import Decoder, SignalSelection, valid
from hil.logs.errors import PlotError
from hil.logs.signal_plots import collect, figure

matplotlib.use("Agg")
CODEC = Codec()


def _every_message(n=20):
    """``n`` valid frames of every DBC message, 10 ms apart, values sweeping their ranges."""
    frames = []
    for k in range(n):
        for info in CODEC.messages:
            signals = {}
            for name in info.signals:
                lo, hi = CODEC.limits(info.name, name)
                signals[name] = lo + (hi - lo) * k / (n - 1)
            if info.protected:
                signals.update(AliveCounter=k % 16, Crc=0)
            data = bytearray(CODEC.encode(info.name, signals))
            if info.protected:
                data[-1] = frame_crc(info.frame_id, data)
            frames.append(can.Message(timestamp=k / 100, arbitration_id=info.frame_id,
                                      data=bytes(data), is_extended_id=False))  # fmt: skip
    return frames


def _series(patterns):
    selection = SignalSelection(CODEC, patterns)
    return collect(valid(Decoder(CODEC, selection).decode(_every_message()))), selection.columns


def _overlaps(a, b):
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_every_signal_gets_a_readable_subplot_per_unit_with_its_legend_beside_it():
    series, columns = _series(["*"])
    assert len(series) == sum(len(info.signals) for info in CODEC.messages)
    fig = figure(series, columns)
    try:
        fig.canvas.draw()
        axes = fig.axes
        assert len(axes) == 8  # rad/s, ticks, m, rad, (no unit), V, A, s
        dpi = fig.dpi
        for ax in axes:
            box = ax.get_window_extent()
            assert box.height >= 1.2 * dpi, "a strip too thin to read"
            assert all(len(line.get_xdata()) > 0 for line in ax.lines)
            legend = ax.get_legend().get_window_extent()
            assert not _overlaps(legend, box), f"the legend covers the axes of {ax.get_ylabel()}"
            assert legend.x1 <= fig.bbox.x1 + 1 and legend.y0 >= fig.bbox.y0 - 1  # in the figure
            for other in axes:
                if other is not ax:
                    assert not _overlaps(legend, other.get_window_extent())
        # the 21 dimensionless signals: a legend of two columns, a subplot as tall as it
        (bare,) = [ax for ax in axes if ax.get_ylabel() == "(no unit)"]
        assert len(bare.lines) == 2 * 21 and bare.get_legend()._ncols == 2
        # and no two of its 21 signals are drawn alike (the colour cycle has 10 colours)
        styles = {(line.get_color(), line.get_linestyle()) for line in bare.lines[::2]}
        assert len(styles) == 21
        assert bare.get_window_extent().height > min(a.get_window_extent().height for a in axes)
    finally:
        plt.close(fig)


def test_the_figure_grows_with_its_subplots():
    one = figure(*_series(["WheelFeedback.Speed*"]))
    eight = figure(*_series(["*"]))
    try:
        assert len(one.axes) == 1
        assert eight.get_figheight() > 6 * one.get_figheight() / 2
    finally:
        plt.close(one)
        plt.close(eight)


def test_more_units_than_subplots_fit_is_refused_naming_them():
    series, columns = _series(["*"])
    expected = (
        "the selected signals have 8 units ((no unit), rad/s, ticks, m, rad, V, A, s), at most 3 "
        "subplots fit: select fewer with --signals"
    )
    with pytest.raises(PlotError) as err:
        figure(series, columns, max_subplots=3)
    assert str(err.value) == expected


def _hil(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)  # fmt: skip


def _frame(t, frame_id, data):
    return can.Message(timestamp=t, arbitration_id=frame_id, data=data, is_extended_id=False)


@pytest.mark.parametrize(
    ("signals", "ours", "counts"),
    [("*", [], "5 frames, 0 decoded, 5 not in the DBC (ids 0x7AB)"),
     ("WheelFeedback.*", [_frame(1.0, 0x701, bytes(8))],
      "6 frames, 1 decoded, 5 not in the DBC (ids 0x7AB)")],
)  # fmt: skip
def test_a_log_without_frames_of_the_selected_signals_is_refused_and_nothing_is_written(
    tmp_path, signals, ours, counts
):
    log = tmp_path / "foreign.blf"
    with Recorder(log, codec=CODEC) as recorder:  # frames of another bus, and ours not selected
        for msg in [_frame(k / 10, 0x7AB, b"\x01") for k in range(5)] + ours:
            recorder.on_message_received(msg)
    out = tmp_path / "plot.png"
    done = _hil("plot", str(log), "--signals", signals, "--out", str(out), cwd=tmp_path)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.splitlines() == [
        f"hil plot: error: {log}: no frame of the selected signals, nothing plotted ({counts})"
    ]
    assert not out.exists()
