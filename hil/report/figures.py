"""Figures drawn for speed where a user waits for them (``hil run``, ``hil sweep``): bare
:class:`~matplotlib.figure.Figure` objects on the Agg canvas (no pyplot state) on a fixed
layout, instead of ``tight_layout`` (which draws every figure once more to measure it), and PNGs
at zlib level 1."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO, TypeVar

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: [in] margins around the axes: room for the tick labels and the y label on the left, the x
#: label below, the title above.
MARGINS = {"left": 0.95, "right": 0.15, "top": 0.36, "bottom": 0.59}
#: Space between stacked axes, as a fraction of the axes' height.
HSPACE = 0.15
DPI = 110
#: zlib level of the PNGs: 1 writes them in half the time of the default 6, 15 % larger.
PNG_COMPRESSION = 1

_Target = TypeVar("_Target", Path, BinaryIO)


def figure(
    width: float,
    height: float,
    margins: dict[str, float] | None = None,
    hspace: float = HSPACE,
    wspace: float = 0.2,
) -> Figure:
    """An empty figure of ``width`` x ``height`` [in] with fixed ``margins`` [in] (default
    :data:`MARGINS`; keys left, right, top, bottom) and the space between axes (``hspace``,
    ``wspace``: fractions of the axes' height and width)."""
    from matplotlib.figure import Figure

    m = MARGINS if margins is None else margins
    fig = Figure(figsize=(width, height))
    fig.subplots_adjust(
        left=m["left"] / width,
        right=1.0 - m["right"] / width,
        top=1.0 - m["top"] / height,
        bottom=m["bottom"] / height,
        hspace=hspace,
        wspace=wspace,
    )
    return fig


def save(fig: Figure, path: _Target) -> _Target:
    """Write ``fig`` as a PNG (:data:`DPI`, :data:`PNG_COMPRESSION`) to ``path``, a file name or
    a binary stream; returns it."""
    fig.savefig(path, format="png", dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESSION})
    return path
