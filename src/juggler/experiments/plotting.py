"""The experiments' figures: matplotlib ``Figure`` objects drawn by the Agg canvas, so no
pyplot state, no display and no change to the backend of a program that imports juggler."""

from __future__ import annotations

from typing import Any


def new_figure(**kwargs: Any):
    """A constrained-layout Figure drawn by the Agg canvas (``kwargs`` go to ``Figure``)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(layout="constrained", **kwargs)
    FigureCanvasAgg(fig)
    return fig
