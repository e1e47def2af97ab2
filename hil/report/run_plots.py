"""Plots of a finished run, drawn from its written data (``trace.csv``), never inside the loop.

Drawn for speed where a user waits for them (``hil run``): figures of :mod:`hil.report.figures`
(fixed layout, no pyplot), and log-axis labels in plain text (the default ones go through
mathtext, whose parser takes a fifth of a second to build).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hil.report.figures import figure, save
from hil.report.metrics import position_error
from hil.report.trace import read_trace

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: The figures of a run, by name (each written as ``<name>.png``), in order.
FIGURES = ("path", "errors", "inputs", "wheels")


#: Each figure's size [in] and number of stacked axes (x shared when more than one).
_LAYOUTS = {"path": (6, 6, 1), "errors": (8, 8, 4), "inputs": (8, 6, 2), "wheels": (8, 8, 3)}
#: The axes of each figure whose y axis is log-scaled, by index.
_LOG_Y = {"errors": (3,)}
#: Ticks made ahead on every axis, and minor ticks on a log axis: more than a run's figures
#: draw (8-11 and 24-40 on the built-in scenarios), so that drawing makes none of them; the
#: minor ticks a batch at a time.
TICKS_AHEAD = 12
MINOR_TICKS_AHEAD = 48
MINOR_TICKS_BATCH = 12


def blank(name: str) -> tuple[Figure, Any]:
    """Figure ``name`` of :data:`FIGURES` with its axes, log-scaled where :data:`_LOG_Y` says,
    and nothing drawn yet (a plot worker makes its figures' blanks while the run runs): the
    figure and its Axes, or array of Axes."""
    width, height, rows = _LAYOUTS[name]
    fig = figure(width, height)
    axes: Any = fig.subplots() if rows == 1 else fig.subplots(rows, 1, sharex=True)
    for i in _LOG_Y.get(name, ()):
        axes[i].set_yscale("log")
    return fig, axes


def ticks_ahead(figure_axes: tuple[Figure, Any]) -> Iterator[None]:
    """Make the tick artists of a :func:`blank` figure that its drawing will use, one axis at a
    time (a log axis' minor ticks :data:`MINOR_TICKS_BATCH` at a time), yielding after each
    (a plot worker makes them while the run runs and stops when the run is over). Making ticks
    is the largest share of what drawing a figure costs in Python (about 40 %); ticks made and
    never used are not drawn."""
    for ax in np.atleast_1d(figure_axes[1]):
        for axis in (ax.xaxis, ax.yaxis):
            axis.get_major_ticks(TICKS_AHEAD)
            yield
            if axis.get_scale() == "log":
                for made in range(MINOR_TICKS_BATCH, MINOR_TICKS_AHEAD + 1, MINOR_TICKS_BATCH):
                    axis.get_minor_ticks(made)
                    yield


def plot_run(
    run_dir: Path,
    voltage_max: float | None = None,
    only: tuple[str, ...] = FIGURES,
    blanks: dict[str, tuple[Figure, Any]] | None = None,
) -> list[Path]:
    """Write path.png, errors.png, inputs.png and wheels.png (those of ``only``) next to the
    run's trace.csv; none when the trace has no rows (the tracker never received a pose).
    Draws into the figures of ``blanks`` (see :func:`blank`; each used once) where given.
    Returns the files written."""
    trace = read_trace(run_dir / "trace.csv")
    if trace["t"].size == 0:
        return []
    draw = {
        "path": lambda ax: _path_figure(ax, trace),
        "errors": lambda axes: _errors_figure(axes, trace),
        "inputs": lambda axes: _inputs_figure(axes, trace),
        "wheels": lambda axes: _wheels_figure(axes, trace, voltage_max),
    }
    written = []
    for name in [name for name in FIGURES if name in only]:
        fig, axes = blanks.pop(name) if blanks and name in blanks else blank(name)
        draw[name](axes)
        written.append(save(fig, run_dir / f"{name}.png"))
    return written


def warm_up() -> None:
    """Import what drawing needs and draw a small figure into memory (fonts loaded, the Agg
    renderer made), so the first run figure drawn after it pays none of that."""
    import io

    fig = figure(2, 2)
    ax = fig.subplots()
    ax.semilogy([0.0, 1.0], [1e-3, 1e-1])
    plain_log_labels(ax)
    ax.set(xlabel="t [s]", ylabel="e [m]", title="warm-up")
    save(fig, io.BytesIO())


def _path_figure(ax: Axes, trace: dict[str, np.ndarray]) -> None:
    """Reference, true and estimated paths in the world frame."""
    ax.plot(trace["ref_x"], trace["ref_y"], "k--", lw=1, label="reference")
    ax.plot(trace["x"], trace["y"], "C0", lw=1.5, label="robot (true)")
    ax.plot(trace["est_x"], trace["est_y"], "C1:", lw=1, label="estimate")
    ax.plot(trace["x"][0], trace["y"][0], "C0o", ms=5)
    ax.plot(trace["ref_x"][0], trace["ref_y"][0], "ko", ms=5, mfc="none")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="Path")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")


def _errors_figure(axes: Any, trace: dict[str, np.ndarray]) -> None:
    """e1, e2, e3 (eq. 5) and the position error on a log scale, on 4 axes."""
    t = trace["t"]
    for ax, key, unit in zip(axes, ("e1", "e2", "e3"), ("m", "m", "rad"), strict=False):
        ax.plot(t, trace[key], lw=1)
        ax.set_ylabel(f"{key} [{unit}]")
        ax.grid(True, alpha=0.3)
    axes[3].plot(t, np.maximum(position_error(trace), 1e-9), lw=1)  # a log axis (_LOG_Y)
    plain_log_labels(axes[3])
    axes[3].set(ylabel="|position error| [m]", xlabel="t [s]")
    axes[3].grid(True, alpha=0.3, which="both")
    axes[0].set_title("Tracking errors in the robot frame (eq. 5)")


def _inputs_figure(axes: Any, trace: dict[str, np.ndarray]) -> None:
    """v and omega: feedforward against feedforward + feedback (the paper's Fig. 4), on 2 axes."""
    t = trace["t"]
    for ax, key, unit in zip(axes, ("v", "omega"), ("m/s", "rad/s"), strict=True):
        ax.plot(t, trace[f"{key}_ff"], "k--", lw=1, label="feedforward")
        ax.plot(t, trace[key], "C0", lw=1, label="feedforward + feedback")
        ax.set_ylabel(f"{key} [{unit}]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best")
    axes[0].set_title("Robot inputs")
    axes[1].set_xlabel("t [s]")


def _wheels_figure(axes: Any, trace: dict[str, np.ndarray], voltage_max: float | None) -> None:
    """Wheel setpoints against measured speeds, and the motor voltages with their limit, on 3
    axes."""
    t = trace["t"]
    for ax, side in zip(axes[:2], ("left", "right"), strict=True):
        ax.plot(t, trace[f"wheel_sp_{side}"], "k--", lw=1, label="setpoint")
        ax.plot(t, trace[f"wheel_meas_{side}"], "C0", lw=1, label="measured")
        ax.set_ylabel(f"{side} wheel [rad/s]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best")
    for side, color in (("left", "C2"), ("right", "C3")):
        axes[2].plot(t, trace[f"voltage_{side}"], color, lw=1, label=side)
    if voltage_max is not None:
        for sign in (1, -1):
            axes[2].axhline(sign * voltage_max, color="k", ls=":", lw=1)
    axes[2].set(ylabel="motor voltage [V]", xlabel="t [s]")
    axes[2].grid(True, alpha=0.3)
    axes[2].legend(loc="best")
    axes[0].set_title(
        "Wheels: setpoints, measured speeds, voltages (saturation at the dotted lines)"
    )


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
_MATHTEXT_POWER = re.compile(r"\$\\mathdefault\{(-?)(?:([\d.]+)\\times)?10\^\{(-?\d+)\}\}\$")


def plain_power(label: str) -> str:
    """A log-axis label of matplotlib's mathtext (``$\\mathdefault{2\\times10^{-3}}$``) in plain
    text (``2×10⁻³``); any other label loses only its ``$\\mathdefault{...}$`` wrapper."""
    match = _MATHTEXT_POWER.fullmatch(label)
    if match is None:
        return label.removeprefix("$\\mathdefault{").removesuffix("}$")
    sign, coefficient, exponent = match.groups()
    power = "10" + exponent.translate(_SUPERSCRIPT)
    return sign + (power if coefficient is None else f"{coefficient}\N{MULTIPLICATION SIGN}{power}")


def plain_log_labels(ax: Axes) -> None:
    """Label the log-scaled y axis of ``ax`` as matplotlib does by default (the decades, and the
    minor ticks of a short range), in plain text."""
    from matplotlib.ticker import LogFormatterSciNotation

    class PlainLogFormatter(LogFormatterSciNotation):
        def __call__(self, x: float, pos: int | None = None) -> str:
            return plain_power(super().__call__(x, pos))

    ax.yaxis.set_major_formatter(PlainLogFormatter(10))
    ax.yaxis.set_minor_formatter(PlainLogFormatter(10, labelOnlyBase=False))
