"""Learners by name: the ids the command line and experiment configs use."""

from __future__ import annotations

import inspect
from typing import Any

from juggler.learning.base import Learner
from juggler.learning.constant import ConstantCorrectionLearner
from juggler.learning.lookup import LookupTableLearner
from juggler.learning.no_learning import NoLearner
from juggler.learning.polynomial import PolynomialStateLearner
from juggler.learning.schedule import ByHitIndex

LEARNERS: dict[str, type[Learner]] = {
    cls.name: cls
    for cls in (
        NoLearner,
        ConstantCorrectionLearner,
        LookupTableLearner,
        PolynomialStateLearner,
        ByHitIndex,
    )
}
"""Every learner class, keyed by its ``name``."""


def make_learner(name: str, **params: Any) -> Learner:
    """Build the learner called ``name`` with constructor parameters ``params``.

    Raises
    ------
    ValueError
        If ``name`` is not a learner's name; the message lists the valid names.
    TypeError
        If a parameter is not one the learner takes; the message lists those it takes.
    """
    if name not in LEARNERS:
        valid = ", ".join(repr(known) for known in LEARNERS)
        raise ValueError(f"Unknown learner {name!r}. Valid names: {valid}.")
    cls = LEARNERS[name]
    accepted = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise TypeError(
            f"Learner {name!r} ({cls.__name__}) takes no parameter {', '.join(unknown)}. "
            f"It takes: {', '.join(accepted) or 'no parameters'}."
        )
    return cls(**params)
