"""Online learning while juggling: recursive least squares with a forgetting factor.

The correction is linear in features ``φ(state)``, the paper's second-order polynomial
generalised to the chosen state variables (:func:`juggler.learning.features.quadratic_terms`):

    Δaim(state) = Θᵀ φ(state)                        Θ: (p, 3), one column per component
    aim         = target - Δaim(state)

and ``Θ`` minimises the exponentially forgotten squared error of the needed correction
``v_k = result_k - aim_k`` (m), ``Σ_k λ^{n-k} |v_k - Θᵀ φ_k|² + λⁿ δ |Θ|²``, recursively
(Ljung & Söderström 1983; Åström & Wittenmark, *Adaptive Control*, ch. 2):

    k_n  = P_{n-1} φ_n / (λ + φ_nᵀ P_{n-1} φ_n)
    Θ_n  = Θ_{n-1} + k_n (v_n - Θ_{n-1}ᵀ φ_n)ᵀ
    P_n  = (P_{n-1} - k_n φ_nᵀ P_{n-1}) / λ,      P_0 = I / δ,  Θ_0 = 0

It learns from every hit (no practice phase), and ``λ < 1`` (memory ``1 / (1 - λ)`` hits)
lets it track drift. Where the hits do not excite a direction, ``P`` would grow by ``1/λ`` per
hit without bound (wind-up); its eigenvalues are kept below ``WINDUP_LIMIT / δ``.

State variables: a list, or ``"auto"``: until ``select_at`` records the features are the
intercept alone (a forgetting constant correction); at ``select_at`` records, and again at
each doubling (``2 select_at``, ``4 select_at``, ...), forward selection
(:func:`juggler.learning.features.forward_selection`) picks the variables by the closed-form
leave-one-out error of the weighted ridge fit with the recursion's weights ``λ^(n-i)`` and
ridge ``δ`` (the recursion's own fit has ridge ``λ^n δ``, the prior forgotten with the
records: with the default ``λ = 0.98`` the two differ by a factor of 2.2 at 40 records),
and the recursion is replayed over the records so far with them. Records off the paddle's face
(:func:`juggler.learning.features.on_face`) are not learned from.

For a hit at a state already visited, the update moves ``Δaim`` there by ``g = φᵀPφ / (λ +
φᵀPφ)`` of the needed change: the gain :mod:`juggler.learning.stability` uses.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from juggler.learning import features as F
from juggler.learning.base import Learner
from juggler.learning.records import HitRecord, HitState
from juggler.validation import int_parameter, positive_float_parameter

WINDUP_LIMIT = 100.0
"""``P``'s eigenvalues are kept below this many times ``1 / δ`` (its prior's): a direction no hit
excites can gain no more than that (about 230 hits unexcited at λ = 0.98)."""


class RecursiveLeastSquaresLearner(Learner):
    """Recursive least squares of the needed correction over state features (see the module).

    Parameters
    ----------
    forgetting
        ``λ`` in (0, 1]; 1 never forgets.
    ridge
        ``δ > 0``: prior weight, ``P_0 = I / δ`` (in units of one hit at unit features).
    features
        ``"auto"`` (chosen by cross-validation) or a list of names from
        ``features.CANDIDATES``: x, y, vx, vy, vz, first.
    select_at
        Records after which ``"auto"`` first chooses the variables (and the CV error is
        reported), then again at every doubling; ``>= 5``.

    Attributes
    ----------
    selected_features_ : list of str
        The state variables in use (empty until ``select_at`` with ``"auto"``).
    cv_error_ : float
        Leave-one-out mean squared error of the needed correction at the last selection,
        summed over x, y, z (m²); NaN before.
    coefficients_ : numpy.ndarray, shape (p, 3)
        ``Θ`` (m per unit feature).
    covariance_ : numpy.ndarray, shape (p, p)
        ``P``.
    n_updates_ : int
        Records learned from since the last reset.
    """

    name: ClassVar[str] = "rls"

    def __init__(self, *, forgetting: float = 0.98, ridge: float = 1.0,
                 features: str | Sequence[str] = "auto", select_at: int = 30) -> None:
        forgetting = positive_float_parameter("forgetting", forgetting)
        if not forgetting <= 1.0:
            raise ValueError(f"The 'forgetting' parameter must be in (0, 1]. Got "
                             f"{forgetting!r} instead.")
        self.forgetting = forgetting
        self.ridge = positive_float_parameter("ridge", ridge)
        self.features = F.check_features(features, "rls")
        self.select_at = int_parameter("select_at", select_at, minimum=5)
        self.reset()

    def propose_aim(self, target: ArrayLike, state: HitState) -> np.ndarray:
        """Return ``target - Θᵀ φ(state)`` (m), shape (3,)."""
        self._check_state(state)
        return self._check_target(target) - self.correction_at(state)

    def correction_at(self, state: HitState) -> np.ndarray:
        """``Δaim(state) = Θᵀ φ(state)`` (m), shape (3,)."""
        return self._phi([state])[0] @ self.coefficients_

    def gain_at(self, state: HitState) -> float:
        """``g = φᵀ P φ / (λ + φᵀ P φ)``: the share of the needed change one more hit at
        ``state`` would apply there."""
        phi = self._phi([state])[0]
        q = float(phi @ self.covariance_ @ phi)
        return q / (self.forgetting + q)

    def iteration_gain(self, state: HitState) -> np.ndarray:
        """``G = g I`` (3, 3), with ``g`` of :meth:`gain_at`: at a state visited before, one
        more hit there moves the correction by that share of the error."""
        return self.gain_at(state) * np.eye(3)

    def update(self, record: HitRecord) -> Self:
        """One recursion step with ``record`` (and, on schedule, the selection); a record off
        the paddle's face (:func:`features.on_face`) is not learned from."""
        if not F.on_face(self._check_record(record)):
            return self
        self.n_updates_ += 1
        self.records_.append(record)
        if len(self.records_) == self.next_selection_:
            self._select()
            self.next_selection_ *= 2
            return self
        self._recurse(record)
        return self

    def reset(self) -> Self:
        """Forget everything: ``Θ = 0``, ``P = I / δ``, no variables chosen; return self."""
        self.selected_features_: list[str] = ([] if self.features == "auto"
                                              else list(self.features))
        self.cv_error_ = float("nan")
        self._restart()
        self.n_updates_ = 0
        self.records_: list[HitRecord] = []  # for the selections
        self.next_selection_ = self.select_at
        return self

    @property
    def is_fitted(self) -> bool:
        """Always ``True``: with no data ``Δaim = 0`` (aim = target)."""
        return True

    @property
    def aims_at_target(self) -> bool:
        """Whether ``Θ = 0``, so ``Δaim = 0`` in every state: nothing learned yet."""
        return not np.any(self.coefficients_)

    # ------------------------------------------------------------------ internals
    def _phi(self, states: Sequence[HitState]) -> np.ndarray:
        z = F.state_matrix(states)[:, F.columns(self.selected_features_)]
        return F.quadratic_terms(z, self.selected_features_)

    def _restart(self) -> None:
        p = self._phi([HitState(1, (0.0, 0.0), (0.0, 0.0, -4.6))]).shape[1]
        self.coefficients_ = np.zeros((p, 3))
        self.covariance_ = np.eye(p) / self.ridge

    def _recurse(self, record: HitRecord) -> None:
        lam = self.forgetting
        phi = self._phi([record.state])[0]
        p_phi = self.covariance_ @ phi
        gain = p_phi / (lam + float(phi @ p_phi))
        innovation = record.correction_needed - phi @ self.coefficients_
        self.coefficients_ = self.coefficients_ + np.outer(gain, innovation)
        covariance = (self.covariance_ - np.outer(gain, p_phi)) / lam
        covariance = 0.5 * (covariance + covariance.T)
        values, vectors = np.linalg.eigh(covariance)
        limit = WINDUP_LIMIT / self.ridge
        if values[-1] > limit:  # wind-up guard
            covariance = (vectors * np.minimum(values, limit)) @ vectors.T
        self.covariance_ = covariance

    def _select(self) -> None:
        records = self.records_
        z, v = F.training_data(records)
        n = len(records)
        weights = self.forgetting ** np.arange(n - 1, -1, -1, dtype=float)

        def cv_error(names: list[str]) -> tuple[float, np.ndarray]:
            phi = F.quadratic_terms(z[:, F.columns(names)], names)
            return weighted_ridge_loo(phi, v, weights, self.ridge)

        if self.features == "auto":
            self.selected_features_, self.cv_error_ = F.forward_selection(cv_error,
                                                                          F.varying(z))
        else:
            self.cv_error_ = cv_error(self.selected_features_)[0]
        self._restart()
        for record in records:
            self._recurse(record)


def weighted_ridge_loo(phi: np.ndarray, v: np.ndarray, weights: np.ndarray,
                       ridge: float) -> tuple[float, np.ndarray]:
    """Leave-one-out error of ``min Σ w_i |v_i - Θᵀ φ_i|² + δ |Θ|²``, closed form, and each
    record's share of it.

    With ``A = Φᵀ W Φ + δ I`` the leverage of row ``i`` is ``h_i = w_i φ_iᵀ A⁻¹ φ_i`` and its
    left-out residual ``r_i / (1 - h_i)`` (exact for the weighted fit, up to the ridge's
    share of ``A``); returns ``Σ w_i |r_i / (1 - h_i)|² / Σ w_i`` (m², summed over x, y, z)
    and the shares ``w_i |r_i / (1 - h_i)|² / mean(w)`` ``(n,)``, whose mean it is.
    """
    a = phi.T @ (weights[:, None] * phi) + ridge * np.eye(phi.shape[1])
    theta = np.linalg.solve(a, phi.T @ (weights[:, None] * v))
    leverage = weights * np.einsum("ij,ij->i", phi, np.linalg.solve(a, phi.T).T)
    residual = (v - phi @ theta) / np.maximum(1.0 - leverage, 1e-9)[:, None]
    weighted = weights[:, None] * residual**2
    return (float(np.sum(weighted) / np.sum(weights)),
            np.sum(weighted, axis=1) / np.mean(weights))
