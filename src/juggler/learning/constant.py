"""Constant correction: the paper's task-level learning of the first and second hits.

Equations 4-6 of Aboaf, Drucker & Atkeson (1989), all vectors ``(x_m, y_m, apex_z_m)``:

    aim_n        = target - Δaim_n                                        (4)
    Δaim_0       = 0                                                      (5)
    Δaim_{n+1}   = Δaim_n + (result_n - target)                           (6)

where ``n`` counts learning iterations and ``result_n`` is the measured result of iteration
``n``, averaged over its trials to suppress noise (the paper averaged 5 trials per iteration
for the first hit; for the second hit it used single trials, then 3-trial averages).
"""

from __future__ import annotations

from typing import ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from juggler.learning.base import Learner
from juggler.learning.records import TASK_VECTOR, HitRecord, HitState
from juggler.validation import finite_vector, int_parameter


class ConstantCorrectionLearner(Learner):
    """One correction for every state, learned from averaged errors (paper, eqs. 4-6).

    ``aim = target - Δaim`` (m). Records are buffered until ``trials_per_iteration`` of them
    share one target; then ``Δaim += mean(result) - target`` and the buffer is cleared.

    The update uses ``result - target`` as equation 6 does, so it assumes the buffered trials
    were hit with the aim this learner proposed for that target.

    Parameters
    ----------
    trials_per_iteration
        Trials averaged per learning iteration, ``>= 1``. Can be changed between iterations
        with ``set_trials_per_iteration``.
    initial_correction
        ``Δaim_0`` (m), three numbers; ``None`` means zero (eq. 5). To start the second hit
        from the first hit's learned aim, as the paper did, pass ``target - that aim``.

    Attributes
    ----------
    correction_ : numpy.ndarray, shape (3,)
        The current correction ``Δaim_n`` (m).
    iterations_ : int
        Number of updates applied, ``n``.
    pending_ : list of HitRecord
        Records of the current iteration, waiting for the rest of its trials.
    """

    name: ClassVar[str] = "constant"

    def __init__(
        self,
        *,
        trials_per_iteration: int = 1,
        initial_correction: ArrayLike | None = None,
    ) -> None:
        self.trials_per_iteration = int_parameter(
            "trials_per_iteration", trials_per_iteration, minimum=1
        )
        if initial_correction is None:
            self.initial_correction: tuple[float, ...] | None = None
        else:
            vector = finite_vector(
                "The 'initial_correction' parameter", initial_correction, 3, TASK_VECTOR
            )
            self.initial_correction = tuple(float(v) for v in vector)
        self.reset()

    def propose_aim(self, target: ArrayLike, state: HitState) -> np.ndarray:
        """Return ``target - Δaim_n`` (m), shape (3,); the state is not used."""
        self._check_state(state)
        return self._check_target(target) - self.correction_

    def update(self, record: HitRecord) -> Self:
        """Buffer ``record``; once the iteration's trials are all in, apply equation 6.

        Raises
        ------
        ValueError
            If ``record.target`` differs from the target of the records already buffered:
            averaging results aimed at different targets would mean nothing.
        """
        self._check_record(record)
        if self.pending_ and record.target != self.pending_[0].target:
            raise ValueError(
                f"All trials of one iteration must share a target: the buffered trials aimed "
                f"at {self.pending_[0].target}, this record at {record.target}."
            )
        self.pending_.append(record)
        if len(self.pending_) == self.trials_per_iteration:
            mean_result = np.mean([r.result for r in self.pending_], axis=0)
            self.correction_ = self.correction_ + (mean_result - np.array(record.target))
            self.iterations_ += 1
            self.pending_ = []
        return self

    def iteration_gain(self, state: HitState) -> np.ndarray:
        """``G = I`` (3, 3): equation 6 steps the correction by the whole averaged error."""
        self._check_state(state)
        return np.eye(3)

    def set_trials_per_iteration(self, trials_per_iteration: int) -> Self:
        """Average ``trials_per_iteration`` trials from the next iteration on; return ``self``.

        Raises
        ------
        RuntimeError
            If trials of the current iteration are buffered: changing the count now would
            silently change what that iteration averages.
        """
        trials = int_parameter("trials_per_iteration", trials_per_iteration, minimum=1)
        if self.pending_:
            raise RuntimeError(
                f"Cannot change 'trials_per_iteration' while {len(self.pending_)} of "
                f"{self.trials_per_iteration} trials of the current iteration are buffered: "
                "finish the iteration first."
            )
        self.trials_per_iteration = trials
        return self

    def reset(self) -> Self:
        """Back to ``Δaim_0``, no iterations, empty buffer; return ``self``."""
        initial = self.initial_correction
        self.correction_ = np.zeros(3) if initial is None else np.array(initial)
        self.iterations_ = 0
        self.pending_: list[HitRecord] = []
        return self

    @property
    def is_fitted(self) -> bool:
        """Always ``True``: with no data the aim uses ``Δaim_0`` (eq. 5)."""
        return True

    @property
    def aims_at_target(self) -> bool:
        """Whether ``Δaim`` is zero: no ``Δaim_0`` and nothing learned yet."""
        return not np.any(self.correction_)
