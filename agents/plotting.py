"""The one way the agent tools make and save a figure.

Every figure of :mod:`agents.evaluation.evaluate`, :mod:`agents.studies.paper_study` and
:mod:`agents.studies.single_wheel` is made by :func:`new_figure` (a matplotlib ``Figure`` on
an Agg canvas, constrained layout: no pyplot, so no display and no global state) and
written by :func:`save_figure` (a PNG at 110 dpi, written atomically like every other
result file: a reader, or a run killed while writing, never sees half a figure). What
each figure draws stays with the tool that computes its data.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from .common import atomic_open

if TYPE_CHECKING:
    from matplotlib.figure import Figure

DPI = 110
"""Resolution of every saved figure [dots per inch]."""


def new_figure(nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (8.0, 4.0), *,
               sharex: bool = False) -> tuple[Figure, npt.NDArray[np.object_]]:
    """A figure on an Agg canvas and its ``nrows x ncols`` grid of axes (always two-dimensional).

    Args:
        nrows: Rows of axes.
        ncols: Columns of axes.
        size: Width and height of one panel [inch]; the figure is ``ncols`` panels wide, ``nrows`` high.
        sharex: The axes share their x axis.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size[0] * ncols, size[1] * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=sharex)
    return fig, axes


def save_figure(fig: Any, path: str | Path, dpi: int = DPI) -> None:
    """A matplotlib figure as a PNG in ``path``, written atomically."""
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
