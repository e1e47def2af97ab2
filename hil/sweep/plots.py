"""Plots of a finished sweep, drawn from its ``sweep.csv`` and ``sweep.json`` (never while it runs).

- ``hist_rms_error.png``: distribution of the RMS position error, over the whole run and after
  settling, over the runs that succeeded;
- ``vs_<KEY>.png`` per varied key: both errors against the key's value, a box per value of a
  grid axis (in the axis's order, labelled with the count of failed runs there), a scatter for a
  uniform draw.
"""

from __future__ import annotations

import json
from pathlib import Path

from hil.report.figures import MARGINS, figure, save
from hil.sweep.report import read_sweep

#: The metrics plotted: column of sweep.csv and axis label (shown in mm).
ERRORS = (
    ("tracking.rms_position_error", "RMS position error [mm]"),
    ("tracking.rms_position_error_after_settle", "RMS position error after settling [mm]"),
)


def plot_sweep(sweep_dir: Path) -> list[Path]:
    """Write the plots of the sweep in ``sweep_dir`` next to its ``sweep.csv``; return their paths
    (none when no run succeeded). Figures of :mod:`hil.report.figures` (fixed layout, no
    pyplot)."""
    from matplotlib.ticker import MaxNLocator

    report = json.loads((sweep_dir / "sweep.json").read_text(encoding="utf-8"))
    rows = read_sweep(sweep_dir / "sweep.csv")
    ok = [r for r in rows if not r["error"]]
    if not ok:
        return []
    written = []

    # room above for the suptitle, and between the two for the right one's y label
    fig = figure(10, 4, {**MARGINS, "top": 0.5, "right": 0.3}, wspace=0.3)
    axes = fig.subplots(1, len(ERRORS))
    for ax, (column, label) in zip(axes, ERRORS, strict=True):
        values = _mm(ok, column)
        ax.hist(values, bins="auto", color="C0", alpha=0.8, edgecolor="white", linewidth=0.8)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # counts of runs
        ax.set(xlabel=label, ylabel="runs")
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{report['scenario']}: {len(ok)} runs ({len(rows) - len(ok)} failed)")
    written.append(save(fig, sweep_dir / "hist_rms_error.png"))

    for axis in report["axes"]:
        key = axis["key"]
        # room below for grid labels of two lines (a value and its failed runs)
        fig = figure(8, 7, {**MARGINS, "bottom": 0.8})
        axes = fig.subplots(len(ERRORS), 1, sharex=True)
        for ax, (column, label) in zip(axes, ERRORS, strict=True):
            if axis["kind"] == "grid":
                _boxes(ax, rows, key, axis["values"], column)
            else:
                shown = [r for r in ok if r[column]]
                xs = [float(r[key]) for r in shown]
                ax.plot(xs, _mm(shown, column), "C0o", ms=4, alpha=0.7)
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        axes[-1].set_xlabel(key)
        axes[0].set_title(f"{report['scenario']}: error against {key}")
        written.append(save(fig, sweep_dir / f"vs_{key}.png"))
    return written


def _boxes(ax, rows: list[dict[str, str]], key: str, values: list[str], column: str) -> None:
    """One box per grid value of ``key`` (positions 1..n), the runs' values drawn over it."""
    groups, labels = [], []
    for value in values:
        mine = [r for r in rows if r[key] == value]
        good = _mm([r for r in mine if not r["error"]], column)
        failed = sum(1 for r in mine if r["error"])
        groups.append(good)
        labels.append(value if not failed else f"{value}\n({failed} failed)")
    ax.boxplot(groups, positions=range(1, len(values) + 1), widths=0.5)
    for i, group in enumerate(groups, start=1):
        ax.plot([i] * len(group), group, "C0o", ms=3, alpha=0.5)
    ax.set_xticks(range(1, len(values) + 1), labels)


def _mm(rows: list[dict[str, str]], column: str) -> list[float]:
    """The defined values of ``column`` [m] in mm."""
    return [float(r[column]) * 1e3 for r in rows if r[column]]
