"""Locally weighted regression of the needed correction over the state.

The same lab's next step after the paper (Atkeson, Moore & Schaal 1997, "Locally Weighted
Learning for Control", Artificial Intelligence Review 11): keep every hit in memory and, for
each query state, fit a linear model to the hits near it. With ``z`` the scaled chosen state
variables (:mod:`juggler.learning.features`), for each component ``c`` of the correction:

    w_i(q)   = exp(-|z_i - q|² / (2 h_c²))                        Gaussian kernel, width h_c
    β(q)     = argmin_β  Σ_i w_i (v_ic - β_0 - β_1ᵀ (z_i - q))² + ε |β_1|²
    Δaim_c(q) = β_0(q),      aim = target - Δaim(q)

where ``v_i = result_i - aim_i`` (m) is the correction hit ``i`` needed (as for the paper's
polynomial), over the hits predicted on the paddle's face (:func:`features.on_face`). The
prediction is a linear smoother, ``v̂ = S v``, so its leave-one-out residual
is ``(v_i - v̂_i) / (1 - S_ii)`` in closed form, with ``S_ii = [A_i⁻¹]_00`` (``A_i`` the local
normal matrix at ``z_i``; ``w_ii = 1``). Each component's width ``h_c`` is the one of
``BANDWIDTHS`` with the least leave-one-out error, and with ``features="auto"`` forward
selection picks the variables by the summed leave-one-out error.

Learning: ``fit`` selects and tunes from scratch. ``update`` adds the hit to memory, and
re-selects and re-tunes whenever the memory has grown by a quarter since the last time (so
a session of n hits does so about ``log(n) / log(1.25)`` times); in between the variables and
widths are kept.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from juggler.learning import features as F
from juggler.learning.memory import MemoryLearner
from juggler.learning.records import HitRecord, HitState
from juggler.validation import int_parameter

BANDWIDTHS = (0.3, 0.5, 0.8, 1.2, 2.0, 3.0, 5.0, 10.0)
"""Candidate kernel widths, in units of the features' scales (a width of 10 is nearly a global
linear fit)."""
SLOPE_RIDGE = 1e-3
"""``ε``: keeps the local slope determined where the neighbours are few or on a line."""
INTERCEPT_RIDGE = 1e-10
"""Keeps the local fit solvable far from every hit. There it returns the nearest hits' mean
while their kernel weights sum well above this ridge; once they fall to it (some 7 widths
from the nearest hits, exp(-7²/2) ≈ 2e-11), the intercept shrinks to 0, so ``Δaim = 0``:
the aim is the target, the unlearned robot's."""


def local_linear(z: np.ndarray, v: np.ndarray, queries: np.ndarray, bandwidth: float,
                 *, leave_one_out: bool = False) -> np.ndarray:
    """Local linear predictions of ``v`` ``(n, m)`` at ``queries`` ``(q, k)``, shape (q, m).

    With ``leave_one_out`` the queries must be the data (``queries is z``), and the result is
    the leave-one-out residual ``(v_i - v̂_i) / (1 - S_ii)`` instead.
    """
    n, k = z.shape
    diff = z[None, :, :] - queries[:, None, :]                         # (q, n, k)
    weights = np.exp(-0.5 * np.sum(diff**2, axis=2) / bandwidth**2)     # (q, n)
    design = np.concatenate([np.ones(diff.shape[:2] + (1,)), diff], axis=2)  # (q, n, k+1)
    normal = np.einsum("qn,qni,qnj->qij", weights, design, design)
    normal += np.diag([INTERCEPT_RIDGE] + [SLOPE_RIDGE] * k)
    rhs = np.einsum("qn,qni,nm->qim", weights, design, v)
    beta = np.linalg.solve(normal, rhs)                                 # (q, k+1, m)
    prediction = beta[:, 0, :]
    if not leave_one_out:
        return prediction
    smoother = np.linalg.inv(normal)[:, 0, 0]                           # S_ii, w_ii = 1
    return (v - prediction) / np.maximum(1.0 - smoother, 1e-9)[:, None]


class LocallyWeightedRegressionLearner(MemoryLearner):
    """Local linear regression of ``result - aim`` over the state, widths by leave-one-out.

    Parameters
    ----------
    features
        ``"auto"`` (chosen by cross-validation) or a list of names from
        ``features.CANDIDATES``: x, y, vx, vy, vz, first.
    min_records
        Records needed before proposing, ``>= 3``.

    Attributes
    ----------
    selected_features_ : list of str
        State variables in use.
    cv_error_ : float
        Leave-one-out mean squared error of the needed correction, summed over x, y, z (m²),
        at the last selection; NaN before.
    bandwidths_ : numpy.ndarray, shape (3,)
        Kernel width of each component (feature-scale units); NaN before.
    n_samples_ : int
        Hits in memory.
    """

    name: ClassVar[str] = "lwr"

    def __init__(self, *, features: str | Sequence[str] = "auto",
                 min_records: int = 10) -> None:
        self.features = F.check_features(features, "lwr")
        self.min_records = int_parameter("min_records", min_records, minimum=3)
        self.reset()

    def propose_aim(self, target: ArrayLike, state: HitState) -> np.ndarray:
        """Return ``target - Δaim(state)`` (m), shape (3,)."""
        self._check_state(state)
        return self._check_target(target) - self.correction_at(state)

    def correction_at(self, state: HitState) -> np.ndarray:
        """``Δaim(state)`` (m), shape (3,).

        Raises
        ------
        NotFittedError
            Before ``min_records`` hits.
        """
        if not self.is_fitted:
            raise self._not_fitted(f"at least {self.min_records} hits")
        query = F.state_matrix([state])[:, self.columns_]
        return np.array([local_linear(self.memory_z_, self.memory_v_[:, [c]], query, h)[0, 0]
                         for c, h in enumerate(self.bandwidths_)])

    def reset(self) -> Self:
        """Forget every hit; return ``self``."""
        self.records_: list[HitRecord] = []
        self.selected_features_: list[str] = ([] if self.features == "auto"
                                              else list(self.features))
        self.cv_error_ = float("nan")
        self.bandwidths_ = np.full(3, np.nan)
        self.n_samples_ = 0
        self.tuned_at_ = 0
        # The last fit's memory goes too: a copy or a pickle of a reset learner carried it.
        self.columns_ = self.memory_z_ = self.memory_v_ = None
        return self

    @property
    def is_fitted(self) -> bool:
        """Whether ``min_records`` hits have been learned from."""
        return self.n_samples_ > 0

    # ------------------------------------------------------------------ internals
    def _refresh(self) -> None:
        z, v = F.training_data(self.records_)
        self.columns_ = F.columns(self.selected_features_)
        self.memory_z_, self.memory_v_ = z[:, self.columns_], v
        self.n_samples_ = len(self.records_)

    def _tune(self) -> None:
        z, v = F.training_data(self.records_)

        def loo(names: list[str]) -> np.ndarray:
            """Per bandwidth, record and component: the left-out squared error (m²)."""
            zs = z[:, F.columns(names)]
            return np.array([local_linear(zs, v, zs, h, leave_one_out=True)**2
                             for h in BANDWIDTHS])

        def cv_error(names: list[str]) -> tuple[float, np.ndarray]:
            """The summed error of each component's best width, and each record's share."""
            squared = loo(names)
            means = np.mean(squared, axis=1)
            best = np.argmin(means, axis=0)
            shares = np.sum(squared[best, :, np.arange(squared.shape[2])], axis=0)
            return float(np.sum(np.min(means, axis=0))), shares

        if self.features == "auto":
            self.selected_features_, self.cv_error_ = F.forward_selection(cv_error,
                                                                          F.varying(z))
        else:
            self.cv_error_ = cv_error(self.selected_features_)[0]
        errors = np.mean(loo(self.selected_features_), axis=1)
        self.bandwidths_ = np.array(BANDWIDTHS)[np.argmin(errors, axis=0)]
        self.tuned_at_ = len(self.records_)
        self._refresh()
