"""Maps of hit outcomes over the paddle: the binning behind the paper's Figure 5.

The paddle's square ``[-h, h] x [-h, h]`` (paddle coordinates, m) is cut into
``cells_per_side x cells_per_side`` square cells of side ``2 h / cells_per_side``; the paper
used ``h = 0.25`` m and 4 x 4 cells of 0.125 m. A hit belongs to the cell containing the
predicted contact point of its state.

Cell indexing, everywhere in this package: arrays are indexed ``[ix, iy]``, the first axis
along paddle x, the second along paddle y, index 0 at ``-h``. Cells are half-open,
``[edge_k, edge_{k+1})``, except that points on or beyond the paddle's edge are clamped into
the edge cells. (To draw a map with x to the right and y up, plot the transpose with the
origin at the lower left.)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from juggler.learning.records import HitRecord
from juggler.validation import finite_vector, int_parameter, positive_float_parameter

GRID_HALF_WIDTH_M = 0.25
"""Half-width h of the grid (m): the paper's Figure 5, 4 x 4 cells of 0.125 m. The paddle's
half side is 0.23 m (``juggler.geometry.PADDLE_SIZE_M``), so the edge cells reach 2 cm past
the paddle and hold its outer 10.5 cm; kept so that maps and the look-up table compare cell
for cell with the paper's. A true contact is never past the rim; a predicted one may be (the
robot's estimate of a ball met at the edge), and is clamped into its edge cell
(:func:`cell_index`), so no hit is lost."""
GRID_CELLS_PER_SIDE = 4
"""Cells along each side of the grid: the paper's 4 x 4."""

MapQuantity = Literal["error", "correction_needed"]
"""Which per-record vector a map averages: ``result - target`` or ``result - aim``."""


class ErrorMap(NamedTuple):
    """Per-cell means of a per-record vector over the paddle.

    Attributes
    ----------
    mean
        Shape ``(n, n, 3)``: mean per cell of the chosen vector (m); NaN where a cell is empty.
    count
        Shape ``(n, n)``, int: number of records per cell.
    edges_m
        Shape ``(n + 1,)``: cell edges (m), the same along x and y.
    """

    mean: np.ndarray
    count: np.ndarray
    edges_m: np.ndarray


def cell_edges(*, half_width_m: float = GRID_HALF_WIDTH_M,
               cells_per_side: int = GRID_CELLS_PER_SIDE) -> np.ndarray:
    """Return the ``cells_per_side + 1`` cell edges, ``-half_width_m`` to ``+half_width_m`` (m)."""
    half_width_m = positive_float_parameter("half_width_m", half_width_m)
    cells_per_side = int_parameter("cells_per_side", cells_per_side, minimum=1)
    return np.linspace(-half_width_m, half_width_m, cells_per_side + 1)


def cell_index(
    contact_xy_m: ArrayLike, *, half_width_m: float = GRID_HALF_WIDTH_M,
    cells_per_side: int = GRID_CELLS_PER_SIDE,
) -> tuple[int, int]:
    """Return the cell ``(ix, iy)`` holding a contact point, clamped to the grid.

    ``i = clip(floor((p + h) / w), 0, n - 1)`` for each coordinate ``p`` (m), with half-width
    ``h`` (m), ``n`` cells per side and cell side ``w = 2 h / n`` (m).
    """
    half_width_m = positive_float_parameter("half_width_m", half_width_m)
    cells_per_side = int_parameter("cells_per_side", cells_per_side, minimum=1)
    xy = finite_vector("The 'contact_xy_m' argument", contact_xy_m, 2, "(x_m, y_m)")
    cell_side_m = 2.0 * half_width_m / cells_per_side
    # Clamping, not rejecting: a ball predicted just off the paddle still gets the nearest
    # cell's experience, which is the best the table has for it.
    ix, iy = np.clip(np.floor((xy + half_width_m) / cell_side_m), 0, cells_per_side - 1)
    return int(ix), int(iy)


def mean_error_map(
    records: Sequence[HitRecord],
    *,
    half_width_m: float = GRID_HALF_WIDTH_M,
    cells_per_side: int = GRID_CELLS_PER_SIDE,
    use: MapQuantity = "error",
) -> ErrorMap:
    """Average a per-record vector over paddle cells (the paper's Figure 5).

    ``mean[ix, iy] = (1 / N_cell) * sum of v(record)`` over the records whose predicted contact
    point falls in cell ``(ix, iy)``, with ``v = result - target`` (``use="error"``, the
    performance error the paper maps) or ``v = result - aim`` (``use="correction_needed"``),
    in metres.

    Parameters
    ----------
    records
        Hit records; their ``state.contact_xy_m`` chooses the cell.
    half_width_m
        Half the side of the mapped square (m), ``> 0``.
    cells_per_side
        Cells along each side, ``>= 1``.
    use
        ``"error"`` or ``"correction_needed"``.

    Returns
    -------
    ErrorMap
        Per-cell mean (NaN where empty), count and edges.
    """
    if use not in ("error", "correction_needed"):
        raise ValueError(
            f"The 'use' parameter must be 'error' or 'correction_needed'. Got {use!r} instead."
        )
    edges_m = cell_edges(half_width_m=half_width_m, cells_per_side=cells_per_side)
    total = np.zeros((cells_per_side, cells_per_side, 3))
    count = np.zeros((cells_per_side, cells_per_side), dtype=int)
    for record in records:
        ix, iy = cell_index(
            record.state.contact_xy_m, half_width_m=half_width_m, cells_per_side=cells_per_side
        )
        total[ix, iy] += getattr(record, use)
        count[ix, iy] += 1
    mean = np.full_like(total, np.nan)
    filled = count > 0
    mean[filled] = total[filled] / count[filled, None]
    return ErrorMap(mean=mean, count=count, edges_m=edges_m)
