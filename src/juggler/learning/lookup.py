"""Look-up table over the paddle: the paper's first, noise-sensitive try at state-based learning.

The paddle is cut into cells (see ``juggler.learning.maps`` for the grid and its indexing);
each cell remembers the mean correction its hits needed, and a hit from that cell is aimed

    aim = target - Δaim[cell(x, y)],   Δaim[cell] = mean over the cell of (result - aim)

(m), the tabular form of the paper's equation 7. The paper found such tables "sensitive to
noise and the non-uniform distribution of previous experience": a cell's mean rests on only
the few hits that happened to land in it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from juggler.learning.base import Learner
from juggler.learning.maps import (
    GRID_CELLS_PER_SIDE,
    GRID_HALF_WIDTH_M,
    cell_index,
    mean_error_map,
)
from juggler.learning.records import HitRecord, HitState
from juggler.validation import int_parameter, positive_float_parameter

MAX_CELLS_PER_SIDE = 64
"""Most cells along a side: 64 cells of the default 0.5 m table are under 8 mm wide, finer
than the measured result's own noise (a centimetre or more), so a finer table only spreads
the records thinner; its arrays grow as the square (at 20000 a side, ~10 GB), which a typo
should not reach."""


class LookupTableLearner(Learner):
    """Per-cell mean of the correction needed, ``aim = target - Δaim[cell]`` (m).

    An empty cell borrows from the nearest non-empty cells, nearest by distance between cell
    centres; when several are equally near, their means are averaged (each cell counting once,
    whatever its number of hits). With no record at all there is nothing to borrow and
    ``propose_aim`` raises ``NotFittedError``.

    Parameters
    ----------
    half_width_m
        Half the side of the square table (m), ``> 0``; contact points outside it are clamped
        into the edge cells. Default ``GRID_HALF_WIDTH_M`` (0.25 m): the paper's 16 cells of
        0.125 m.
    cells_per_side
        Cells along each side, in ``[1, MAX_CELLS_PER_SIDE]``.

    Attributes
    ----------
    cell_mean_ : numpy.ndarray, shape (cells_per_side, cells_per_side, 3)
        Mean of ``result - aim`` (m) over each cell's records, indexed ``[ix, iy]`` (first axis
        along paddle x, second along y, index 0 at ``-half_width_m``); NaN where empty.
    cell_count_ : numpy.ndarray of int, shape (cells_per_side, cells_per_side)
        Number of records per cell, same indexing.
    """

    name: ClassVar[str] = "lookup"

    def __init__(self, *, half_width_m: float = GRID_HALF_WIDTH_M,
                 cells_per_side: int = GRID_CELLS_PER_SIDE) -> None:
        self.half_width_m = positive_float_parameter("half_width_m", half_width_m)
        self.cells_per_side = int_parameter("cells_per_side", cells_per_side, minimum=1,
                                            maximum=MAX_CELLS_PER_SIDE)
        self.reset()

    def propose_aim(self, target: ArrayLike, state: HitState) -> np.ndarray:
        """Return ``target - Δaim[cell(contact point)]`` (m), shape (3,)."""
        self._check_state(state)
        return self._check_target(target) - self.correction_at(state.contact_xy_m)

    def correction_at(self, contact_xy_m: ArrayLike) -> np.ndarray:
        """Return the table's ``Δaim`` (m), shape (3,), for a contact point ``(x, y)`` (m).

        Raises
        ------
        NotFittedError
            If the table holds no record.
        """
        if not self.is_fitted:
            raise self._not_fitted()
        ix, iy = self._cell(contact_xy_m)
        if self.cell_count_[ix, iy] > 0:
            return self.cell_mean_[ix, iy].copy()
        filled_ix, filled_iy = np.nonzero(self.cell_count_)
        # Squared distance in cell units: integers, so ties are exact.
        distance2 = (filled_ix - ix) ** 2 + (filled_iy - iy) ** 2
        nearest = distance2 == distance2.min()
        return self.cell_mean_[filled_ix[nearest], filled_iy[nearest]].mean(axis=0)

    def update(self, record: HitRecord) -> Self:
        """Fold ``record.correction_needed`` into its cell's running mean; return ``self``."""
        self._check_record(record)
        ix, iy = self._cell(record.state.contact_xy_m)
        self.cell_count_[ix, iy] += 1
        count = self.cell_count_[ix, iy]
        if count == 1:
            self.cell_mean_[ix, iy] = record.correction_needed
        else:
            # Running mean, m_k = m_{k-1} + (v_k - m_{k-1}) / k: no need to keep the records.
            self.cell_mean_[ix, iy] += (record.correction_needed - self.cell_mean_[ix, iy]) / count
        return self

    def fit(self, records: Sequence[HitRecord]) -> Self:
        """Forget, then set every cell to the mean ``result - aim`` of its records."""
        records = [self._check_record(record) for record in records]
        table = mean_error_map(
            records,
            half_width_m=self.half_width_m,
            cells_per_side=self.cells_per_side,
            use="correction_needed",
        )
        self.cell_mean_ = table.mean
        self.cell_count_ = table.count
        return self

    def reset(self) -> Self:
        """Empty every cell; return ``self``."""
        shape = (self.cells_per_side, self.cells_per_side)
        self.cell_mean_ = np.full((*shape, 3), np.nan)
        self.cell_count_ = np.zeros(shape, dtype=int)
        return self

    @property
    def is_fitted(self) -> bool:
        """Whether the table holds at least one record."""
        return bool(self.cell_count_.sum() > 0)

    def _cell(self, contact_xy_m: ArrayLike) -> tuple[int, int]:
        return cell_index(
            contact_xy_m, half_width_m=self.half_width_m, cells_per_side=self.cells_per_side
        )
