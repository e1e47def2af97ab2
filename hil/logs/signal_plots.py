"""Plotting decoded signals over time: one subplot per unit, each signal a held step line.

A CAN signal holds its value until its next frame, so each is drawn as steps (``steps-post``) with
a dot at every frame. Signals of the same unit share a subplot (``rad/s``: wheel speed setpoints
and measurements together); dimensionless ones share one more. Each subplot's legend stands to
the right of its axes, in as many columns of at most :data:`LEGEND_ROWS` entries as it needs, and
a subplot is as tall as its legend (at least :data:`SUBPLOT_HEIGHT`), so the figure grows with
what it shows and no legend covers a curve. At most :data:`MAX_SUBPLOTS` subplots are drawn, and
a plot with nothing to draw is refused (:class:`~hil.logs.errors.PlotError`) rather than written
empty. Drawn with matplotlib's ``Agg`` backend after the decoding, never while frames arrive.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from hil.logs.decode import DecodedFrame, SignalColumn
from hil.logs.errors import PlotError

MAX_SUBPLOTS = 12
"""Most subplots (units) in one figure; the DBC's signals have 8 units."""
LEGEND_ROWS = 12
"""Most legend entries in one column."""
SUBPLOT_HEIGHT = 1.9
"""Least height of a subplot [in]."""
_ENTRY_HEIGHT = 0.19  # height of one legend entry at fontsize "small" [in]
_LINE_STYLES = ("-", "--", ":", "-.")  # per ten lines of a subplot, with the colour cycle
_AXES_WIDTH = 8.0  # [in]
_COLUMN_WIDTH = 2.9  # width of one legend column [in]


def collect(frames: Iterable[DecodedFrame]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per ``Message.Signal``: frame times [s] and values (the signal's unit), shape (n,) each."""
    series: dict[str, tuple[list[float], list[float]]] = {}
    for frame in frames:
        for column in frame.columns:
            times, values = series.setdefault(column.key, ([], []))
            times.append(frame.timestamp)
            values.append(frame.values[column.signal])
    return {key: (np.asarray(t), np.asarray(v)) for key, (t, v) in series.items()}


def unit_groups(
    columns: Iterable[SignalColumn], series: dict[str, tuple[np.ndarray, np.ndarray]]
) -> dict[str, list[str]]:
    """The ``Message.Signal`` keys of ``columns`` that have frames in ``series``, by unit ("" for
    dimensionless), in order of first appearance: one subplot each."""
    groups: dict[str, list[str]] = {}
    for column in columns:
        if column.key in series:
            groups.setdefault(column.unit, []).append(column.key)
    return groups


def plot_signals(
    series: dict[str, tuple[np.ndarray, np.ndarray]],
    columns: Iterable[SignalColumn],
    out: Path,
    title: str = "",
    max_subplots: int = MAX_SUBPLOTS,
) -> Path:
    """Draw ``series`` (from :func:`collect`) grouped by the unit of ``columns`` into ``out``
    (PNG); signals without frames are left out. Returns ``out``.

    Raises
    ------
    PlotError
        No selected signal has a frame (nothing is written), or they span more than
        ``max_subplots`` units.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = figure(series, columns, title, max_subplots)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def figure(
    series: dict[str, tuple[np.ndarray, np.ndarray]],
    columns: Iterable[SignalColumn],
    title: str = "",
    max_subplots: int = MAX_SUBPLOTS,
) -> Any:
    """The matplotlib figure of :func:`plot_signals` (not saved; close it with
    ``plt.close``)."""
    import matplotlib.pyplot as plt

    groups = unit_groups(columns, series)
    if not groups:
        raise PlotError("no frame of the selected signals: nothing to plot")
    if len(groups) > max_subplots:
        units = ", ".join(unit or "(no unit)" for unit in groups)
        raise PlotError(
            f"the selected signals have {len(groups)} units ({units}), at most {max_subplots} "
            "subplots fit: select fewer with --signals"
        )
    layout = [_legend_layout(len(keys)) for keys in groups.values()]
    heights = [max(SUBPLOT_HEIGHT, rows * _ENTRY_HEIGHT + 0.5) for _, rows in layout]
    width = _AXES_WIDTH + _COLUMN_WIDTH * max(ncol for ncol, _ in layout)
    fig, axes = plt.subplots(
        len(groups), 1, figsize=(width, sum(heights) + 0.8), sharex=True, squeeze=False,
        gridspec_kw={"height_ratios": heights}, layout="constrained",
    )  # fmt: skip
    for ax, (unit, keys), (ncol, _) in zip(axes[:, 0], groups.items(), layout, strict=True):
        for i, key in enumerate(keys):
            t, v = series[key]
            # the 10 colours of the cycle, then again dashed, dotted...: no two lines alike
            style = _LINE_STYLES[i // 10 % len(_LINE_STYLES)]
            ax.step(t, v, where="post", lw=1, ls=style, label=key)
            ax.plot(t, v, ".", ms=2, color=ax.lines[-1].get_color())
        ax.set_ylabel(f"[{unit}]" if unit else "(no unit)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, ncol=ncol,
                  fontsize="small", frameon=False)  # fmt: skip
    axes[-1, 0].set_xlabel("t [s]")
    if title:
        fig.suptitle(title, fontsize="medium")
    return fig


def _legend_layout(entries: int) -> tuple[int, int]:
    """Columns and rows of a legend of ``entries`` entries, at most :data:`LEGEND_ROWS` rows."""
    ncol = -(-entries // LEGEND_ROWS)
    return ncol, -(-entries // ncol)
