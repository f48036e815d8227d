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


def last_tuning(records: int, min_records: int) -> int:
    """How many records :meth:`MemoryLearner.update` had tuned on at its last tuning, after
    ``records`` face records one at a time (0: none yet): the first at ``min_records``, then
    each time they have grown by RETUNE_GROWTH since."""
    tuned_at = 0
    for n in range(min_records, records + 1):
        if tuned_at == 0 or n >= RETUNE_GROWTH * tuned_at:
            tuned_at = n
    return tuned_at


class MemoryLearner(Learner):
    """The update and fit rules of a learner that keeps its records (see the module).

    Subclasses set ``min_records``, keep ``records_`` and ``tuned_at_`` (reset in
    ``reset``), and implement ``_tune`` (select, tune and fit on ``records_``; set
    ``tuned_at_``) and ``_refresh`` (refit with the tuned settings).
    """

    min_records: int
    records_: list[HitRecord]
    tuned_at_: int

    @property
    def unfitted_reason(self) -> str | None:
        """Why the learner cannot propose yet, for a refusal to say (None once fitted)."""
        if self.is_fitted:
            return None
        return (f"it learns from hits on the paddle's face only, {len(self.records_)} of them "
                f"here, and needs min_records = {self.min_records}")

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
        """Forget, then learn ``records`` (those on the face) as :meth:`update` one at a time
        would, in one tuning: the updates' last tuning was on the first ``tuned_at``
        records (:func:`last_tuning`), then refreshes on the rest, so ``fit`` tunes on those
        and refreshes on all. A session rebuilt from its store (``evaluate``, ``compare``,
        ``curve``) is then the learner that practised, to the bit; a tuning on all the
        records chose other state variables or widths (gp on 12 records: aims up to 31 mm
        apart); return ``self``."""
        records = [self._check_record(record) for record in records]
        self.reset()
        face = [record for record in records if F.on_face(record)]
        tuned_at = last_tuning(len(face), self.min_records)
        if tuned_at:
            self.records_ = face[:tuned_at]
            self._tune()
            self.records_ = face
            if len(face) > tuned_at:
                self._refresh()
        else:
            self.records_ = face
        return self

    @abstractmethod
    def _tune(self) -> None:
        """Select the state variables, tune the hyperparameters and fit on ``records_``."""

    @abstractmethod
    def _refresh(self) -> None:
        """Refit on ``records_`` with the settings of the last tuning."""
