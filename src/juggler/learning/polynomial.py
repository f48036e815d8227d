"""State-based correction by quadratic polynomials: the paper's equation 7 as it was used.

For each component ``c`` of the task vector ``(x_m, y_m, apex_z_m)``, the correction is a
second-order polynomial of the predicted contact point ``(x, y)`` on the paddle (m):

    Δaim_c(x, y) = b0 + b1 x + b2 y + b3 x y + b4 x² + b5 y²          (m)
    aim          = target - Δaim(x, y)                                  (7)

fitted by ordinary least squares to the correction each recorded hit needed,
``result - aim`` (m). Before learning ``aim = target`` and that is the paper's performance
error; after, it is the correction used plus the error that remained (equation 6 applied per
state), so refitting on all records keeps improving the same surface. The paper fitted its
160 hits of the constant-correction runs, whose aim was not the target; that it fitted
``result - aim`` there too is our reading of its numbers: its intercepts (-0.089, 0.092,
0.196) are close to the second hit's learned correction, target - aim = (-0.06, 0.12,
0.16), which a fit of ``result - target`` would have left out.

The paper reports the fits' coefficients of determination (it calls them "fitting
coefficients"): 24 %, 60 % and 76 % for x, y and z.

As the paper's, the fit takes every measured hit, those over the paddle's edge too (their
results, off the rim, are often a metre off). The learners beyond the paper leave those out
(:func:`juggler.learning.features.on_face`); ``face_only=True`` does the same here, for a
comparison that differs in the model alone. ``juggler reproduce`` fits it to the face's hits
by default (``ProtocolConfig.state_fit_hits``; ``--state-fit-hits all`` for every hit).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from juggler.learning.base import Learner, TooFewRecordsError
from juggler.learning.features import on_face
from juggler.learning.records import HitRecord, HitState
from juggler.task import COMPONENTS
from juggler.validation import bool_parameter, finite_vector, int_parameter

TERMS: tuple[str, ...] = ("1", "x", "y", "xy", "x2", "y2")
"""Names of the polynomial's terms, in the order of ``coefficients_``'s columns."""

# COMPONENTS (juggler.task): the task vector's components, the rows of ``coefficients_``.


def state_features(contact_xy_m: ArrayLike) -> np.ndarray:
    """Return the terms ``(1, x, y, x y, x², y²)`` of contact points ``(x, y)`` (m).

    Parameters
    ----------
    contact_xy_m
        Shape ``(2,)`` for one point or ``(n, 2)`` for several.

    Returns
    -------
    numpy.ndarray
        Shape ``(6,)`` or ``(n, 6)``, columns in the order of ``TERMS``.
    """
    xy = np.asarray(contact_xy_m, dtype=float)
    if xy.shape[-1:] != (2,) or xy.ndim > 2:
        raise ValueError(
            f"The 'contact_xy_m' argument must have shape (2,) or (n, 2). Got {xy.shape}."
        )
    x, y = xy[..., 0], xy[..., 1]
    return np.stack([np.ones_like(x), x, y, x * y, x**2, y**2], axis=-1)


def coefficient_of_determination(observed: ArrayLike, predicted: ArrayLike) -> np.ndarray:
    """Return ``R² = 1 - SS_res / SS_tot`` for each column.

    ``SS_res = sum (observed - predicted)²`` and ``SS_tot = sum (observed - mean(observed))²``
    over the rows. A column whose observations are constant (``SS_tot`` below ``1e-24`` times
    ``sum observed²``, i.e. spread at rounding level) has nothing to explain: its R² is 1.0 if
    the prediction matches it to the same level and 0.0 otherwise, never NaN.

    Parameters
    ----------
    observed, predicted
        Shape ``(n, k)`` (or ``(n,)`` for one column).

    Returns
    -------
    numpy.ndarray
        Shape ``(k,)`` (or a 0-d array for one column).
    """
    observed = np.asarray(observed, dtype=float)
    predicted = np.asarray(predicted, dtype=float)
    ss_res = np.sum((observed - predicted) ** 2, axis=0)
    ss_tot = np.sum((observed - observed.mean(axis=0)) ** 2, axis=0)
    rounding_level = 1e-24 * np.sum(observed**2, axis=0)
    constant = ss_tot <= rounding_level
    with np.errstate(divide="ignore", invalid="ignore"):
        r2 = 1.0 - ss_res / ss_tot
    return np.where(constant, np.where(ss_res <= rounding_level, 1.0, 0.0), r2)


class PolynomialStateLearner(Learner):
    """Quadratic correction surfaces over the contact point (paper, eq. 7), least squares.

    ``aim = target - Δaim(x, y)`` with ``Δaim_c = coefficients_[c] · (1, x, y, xy, x², y²)``
    (m). ``fit`` solves ``min ||F b_c - v_c||²`` for each component ``c``, where ``F`` holds
    the records' ``state_features`` and ``v_c`` their ``result - aim``. When the contact
    points do not determine all six terms (fewer distinct points than terms, or all on a line)
    ``numpy.linalg.lstsq`` returns the minimum-norm solution. The surface is evaluated as is
    outside the paddle: extrapolating a quadratic is unreliable there, but such a ball is
    missed anyway.

    Parameters
    ----------
    min_records
        Records needed before fitting, ``>= 6`` (one per coefficient).
    face_only
        Learn only from hits predicted to land wholly on the paddle's face, as the learners
        beyond the paper do (True), or from every hit, as the paper did (False, the default).

    Attributes
    ----------
    coefficients_ : numpy.ndarray, shape (3, 6)
        Rows ``x, y, z`` (``COMPONENTS``), columns ``TERMS``; NaN before fitting. Units: m,
        m/m, m/m, m/m², m/m², m/m².
    r2_ : numpy.ndarray, shape (3,)
        Coefficient of determination of each row's fit on its training data (see
        ``coefficient_of_determination``); NaN before fitting.
    n_samples_ : int
        Records the current coefficients were fitted to; 0 before fitting.
    records_ : list of HitRecord
        Every record learned from since the last reset, refitted on each ``update`` (with
        ``face_only``, those on the face).
    """

    name: ClassVar[str] = "polynomial"

    def __init__(self, *, min_records: int = 6, face_only: bool = False) -> None:
        self.min_records = int_parameter("min_records", min_records, minimum=len(TERMS))
        self.face_only = bool_parameter("face_only", face_only)
        self.reset()

    def propose_aim(self, target: ArrayLike, state: HitState) -> np.ndarray:
        """Return ``target - Δaim(x, y)`` (m), shape (3,), at the predicted contact point."""
        self._check_state(state)
        return self._check_target(target) - self.correction_at(state.contact_xy_m)

    def correction_at(self, contact_xy_m: ArrayLike) -> np.ndarray:
        """Return ``Δaim(x, y)`` (m), shape (3,), for a contact point ``(x, y)`` (m).

        Raises
        ------
        NotFittedError
            Before the learner has been fitted to ``min_records`` records.
        """
        if not self.is_fitted:
            raise self._not_fitted(f"at least {self.min_records} hits")
        xy = finite_vector("The 'contact_xy_m' argument", contact_xy_m, 2, "(x_m, y_m)")
        return self.coefficients_ @ state_features(xy)

    def update(self, record: HitRecord) -> Self:
        """Add ``record`` (with ``face_only``, if it is on the face); refit on all records
        once there are ``min_records``; return self."""
        self._check_record(record)
        if self.face_only and not on_face(record):
            return self
        self.records_.append(record)
        self._rows.append(_design_row(record))
        if len(self.records_) >= self.min_records:
            self._fit_records()
        return self

    @property
    def fit_minimum(self) -> int:
        """``min_records``: six coefficients per component need at least six records."""
        return self.min_records

    def fit(self, records: Sequence[HitRecord]) -> Self:
        """Forget, then fit the surfaces to ``records``; return ``self``.

        Raises
        ------
        TooFewRecordsError
            If there are fewer than ``min_records`` records (with ``face_only``, on the face;
            nothing is forgotten then).
        """
        records = [self._check_record(record) for record in records]
        if self.face_only:
            records = [record for record in records if on_face(record)]
        if len(records) < self.min_records:
            on = " on the paddle's face (face_only = true)" if self.face_only else ""
            raise TooFewRecordsError(
                f"PolynomialStateLearner needs at least {self.min_records} records{on} to fit "
                f"{len(TERMS)} coefficients per component (min_records={self.min_records}). "
                f"Got {len(records)}."
            )
        self.reset()
        self.records_ = records
        self._fit_records()
        return self

    def reset(self) -> Self:
        """Forget the records and the surfaces; return ``self``."""
        self.records_: list[HitRecord] = []
        self._rows: list[tuple[np.ndarray, np.ndarray]] = []
        self.coefficients_ = np.full((len(COMPONENTS), len(TERMS)), np.nan)
        self.r2_ = np.full(len(COMPONENTS), np.nan)
        self.n_samples_ = 0
        return self

    @property
    def is_fitted(self) -> bool:
        """Whether the surfaces have been fitted."""
        return self.n_samples_ > 0

    def describe(self) -> dict[str, Any]:
        """Return the fitted surfaces as plain, JSON-ready values.

        Returns
        -------
        dict
            ``{"terms": [...], "coefficients": {"x": [6 floats], "y": [...], "z": [...]},
            "r2": {"x": float, "y": float, "z": float}, "n_samples": int}``.
        """
        if not self.is_fitted:
            raise self._not_fitted(f"at least {self.min_records} hits")
        return {
            "terms": list(TERMS),
            "coefficients": {
                c: [float(b) for b in row]
                for c, row in zip(COMPONENTS, self.coefficients_, strict=True)
            },
            "r2": {c: float(r2) for c, r2 in zip(COMPONENTS, self.r2_, strict=True)},
            "n_samples": int(self.n_samples_),
        }

    def _fit_records(self) -> None:
        # Each record's design row and needed correction are made once, when it comes in (the
        # online learner refits after every hit); rebuilt if ``records_`` was set directly.
        if len(self._rows) != len(self.records_):
            self._rows = [_design_row(record) for record in self.records_]
        features = np.array([row for row, _ in self._rows])
        needed = np.array([correction for _, correction in self._rows])
        # One lstsq call solves all three components: the columns of `needed` are independent
        # right-hand sides sharing the design matrix.
        solution, *_ = np.linalg.lstsq(features, needed, rcond=None)
        self.coefficients_ = solution.T
        self.r2_ = coefficient_of_determination(needed, features @ solution)
        self.n_samples_ = len(self.records_)


def _design_row(record: HitRecord) -> tuple[np.ndarray, np.ndarray]:
    """One record's row of the fit: its terms (6,) and the correction it needed (3,), m."""
    return state_features(record.state.contact_xy_m), record.correction_needed
