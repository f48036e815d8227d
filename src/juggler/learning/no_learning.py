"""The baseline: no learning, the aim is the target."""

from __future__ import annotations

from typing import ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from juggler.learning.base import Learner
from juggler.learning.records import HitRecord, HitState


class NoLearner(Learner):
    """No learning: ``aim = target`` (m), always; the paper's robot before practice.

    ``update`` and ``fit`` check their input and learn nothing; the learner is always fitted.
    """

    name: ClassVar[str] = "none"

    def __init__(self) -> None:
        self.reset()

    def propose_aim(self, target: ArrayLike, state: HitState) -> np.ndarray:
        """Return ``target`` unchanged, as a new array of shape (3,) (m)."""
        self._check_state(state)
        return self._check_target(target)

    def update(self, record: HitRecord) -> Self:
        """Check ``record`` and learn nothing; return ``self``."""
        self._check_record(record)
        return self

    def reset(self) -> Self:
        """Nothing to forget; return ``self``."""
        return self

    @property
    def is_fitted(self) -> bool:
        """Always ``True``: the target needs no data."""
        return True

    @property
    def aims_at_target(self) -> bool:
        """Always ``True``: that is what it does."""
        return True
