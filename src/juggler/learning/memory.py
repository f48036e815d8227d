"""Learners that keep their records and re-tune as they grow (``lwr``, ``gp``).

Such a learner keeps every record of a hit on the paddle's face (:func:`features.on_face`;
rim hits are not practice), and re-selects its state variables and re-tunes its
hyperparameters (kernel widths, GP kernel) once its records have grown by ``RETUNE_GROWTH``
since the last tuning: tuning costs a cross-validation, and the choice changes little
between. In between, a new record only refreshes the fit with the tuned settings.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from typing import Self

from juggler.learning import features as F
from juggler.learning.base import Learner
from juggler.learning.records import HitRecord

RETUNE_GROWTH = 1.25
"""Re-select and re-tune once the records have grown by this factor since the last tuning."""


class MemoryLearner(Learner):
    """The update and fit rules of a learner that keeps its records (see the module).

    Subclasses set ``min_records``, keep ``records_`` and ``tuned_at_`` (reset in
    ``reset``), and implement ``_tune`` (select, tune and fit on ``records_``; set
    ``tuned_at_``) and ``_refresh`` (refit with the tuned settings).
    """

    min_records: int
    records_: list[HitRecord]
    tuned_at_: int

    def update(self, record: HitRecord) -> Self:
        """Add ``record`` (if on the paddle's face); re-tune on schedule, else refresh;
        return ``self``."""
        if not F.on_face(self._check_record(record)):
            return self
        self.records_.append(record)
        n = len(self.records_)
        if n >= self.min_records and (not self.is_fitted
                                      or n >= RETUNE_GROWTH * self.tuned_at_):
            self._tune()
        elif self.is_fitted:
            self._refresh()
        return self

    def fit(self, records: Sequence[HitRecord]) -> Self:
        """Forget, then select, tune and fit on ``records`` (those on the face); return
        ``self``."""
        records = [self._check_record(record) for record in records]
        self.reset()
        self.records_ = [record for record in records if F.on_face(record)]
        if len(self.records_) >= self.min_records:
            self._tune()
        return self

    @abstractmethod
    def _tune(self) -> None:
        """Select the state variables, tune the hyperparameters and fit on ``records_``."""

    @abstractmethod
    def _refresh(self) -> None:
        """Refit on ``records_`` with the settings of the last tuning."""
