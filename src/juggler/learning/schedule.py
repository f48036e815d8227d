"""Learners scheduled by hit number: one for the first hit, another for all later hits.

The paper learned the first hit (the ball dropped from 1.5 m) and the second hit (from a 1 m
apex) separately, because the errors differ with the incoming state, then juggled with "the
learned aim for the first hit and the learned aim for the second hit ... generalized to all
the successive hits". (The paper gives the incoming speeds as 1.5 and 1.0 m/s, which its drop
heights do not allow: falling 1.5 m and 1 m onto the paddle, the ball arrives at about
sqrt(2 g h) = 5.4 and 4.4 m/s.)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from juggler.learning.base import Learner, aims_at_target
from juggler.learning.no_learning import NoLearner
from juggler.learning.records import HitRecord, HitState


class ByHitIndex(Learner):
    """Route hit 1 to ``first`` and every later hit to ``rest``.

    ``propose_aim``, ``update`` and ``fit`` use ``first`` when ``state.hit_index == 1`` and
    ``rest`` otherwise. Passing the same learner twice is allowed and means one learner for
    all hits. The learners are used as given, not reset, so learners trained apart (say, the
    first hit's constant correction) can be combined.

    Parameters
    ----------
    first
        Learner for the first hit of the dropped ball, or its registered name (as the
        command line's ``--param first=constant``); default ``NoLearner()``.
    rest
        Learner for hits 2, 3, ..., or its registered name; default ``NoLearner()``.
    """

    name: ClassVar[str] = "by_hit_index"

    def __init__(self, first: Learner | str | None = None,
                 rest: Learner | str | None = None) -> None:
        learners = []
        for label, learner in (("first", first), ("rest", rest)):
            learner = NoLearner() if learner is None else learner
            if isinstance(learner, str):  # a registered name, as SweetSpotLearner's base
                from juggler.learning.registry import make_learner  # the registry imports us

                learner = make_learner(learner)
            if not isinstance(learner, Learner):
                raise TypeError(
                    f"The {label!r} parameter must be a Learner. "
                    f"Got {type(learner).__name__} instead."
                )
            learners.append(learner)
        self.first, self.rest = learners

    def _hand_down_rng(self, generator: np.random.Generator) -> None:
        """The generator's two children go to ``first`` and ``rest`` (one learner given twice
        gets the first)."""
        first, rest = generator.spawn(2)
        self.first.rng = first
        if self.rest is not self.first:
            self.rest.rng = rest

    def learner_for(self, state: HitState) -> Learner:
        """Return the learner responsible for a hit in ``state``."""
        return self.first if self._check_state(state).hit_index == 1 else self.rest

    def iteration_gain(self, state: HitState) -> np.ndarray | None:
        """The responsible learner's gain at ``state`` (None if it has none)."""
        gain = getattr(self.learner_for(state), "iteration_gain", None)
        return None if gain is None else gain(state)

    def propose_aim(self, target: ArrayLike, state: HitState) -> np.ndarray:
        """Return the responsible learner's aim (m), shape (3,)."""
        return self.learner_for(state).propose_aim(target, state)

    def update(self, record: HitRecord) -> Self:
        """Update the responsible learner with ``record``; return ``self``."""
        self.learner_for(self._check_record(record).state).update(record)
        return self

    def fit(self, records: Sequence[HitRecord]) -> Self:
        """Fit ``first`` to the hit-1 records and ``rest`` to the others; return ``self``."""
        records = [self._check_record(record) for record in records]
        if self.first is self.rest:
            # Fitting the shared learner twice would forget the first half.
            self.first.fit(records)
            return self
        self.first.fit([r for r in records if r.state.hit_index == 1])
        self.rest.fit([r for r in records if r.state.hit_index != 1])
        return self

    def reset(self) -> Self:
        """Reset both learners; return ``self``."""
        self.first.reset()
        self.rest.reset()
        return self

    @property
    def fit_minimum(self) -> int:
        """The fewest records ``fit`` can accept: the two learners' own minimums added (each
        is fitted to its share of the records), the one's when both are the same learner."""
        first = getattr(self.first, "fit_minimum", 0)
        if self.first is self.rest:
            return first
        return first + getattr(self.rest, "fit_minimum", 0)

    @property
    def is_fitted(self) -> bool:
        """Whether both learners are fitted (so any hit can be proposed for)."""
        return self.first.is_fitted and self.rest.is_fitted

    @property
    def aims_at_target(self) -> bool:
        """Whether both learners aim at the target in every state."""
        return aims_at_target(self.first) and aims_at_target(self.rest)
