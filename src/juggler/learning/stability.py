"""Stability of iterative task-level learning: the spectral radius of the error's iteration.

An iterative learner steps its correction by a gain ``G`` times the error,
``Δaim_{n+1} = Δaim_n + G e_n``. Where the result is locally linear in the aim,
``result ≈ J aim + b(state)`` with ``J = ∂result/∂aim`` (m/m), the error ``e = result - target``
then evolves as

    e_{n+1} = (I - J G) e_n + noise                               (J G and G J share a spectrum)

and the learning converges, whatever the start, exactly when the spectral radius
``ρ(I - J G) = max |eigenvalue| < 1``; ``ρ`` is the factor by which the error shrinks per
iteration. The gains of this package's iterative learners:

    constant (paper, eq. 6)         G = I
    newton                          G = α J_m⁻¹     (α damping, J_m the Jacobian it uses)
    rls, at a state visited before  G = g I,  g = φᵀPφ / (λ + φᵀPφ)

``J`` itself is estimated from the records (:func:`estimate_jacobian`: least squares of the
result on the aim, with the state's linear terms to absorb where on the paddle each hit was,
shrunk toward a prior), or taken from the robot's model chain
(:func:`juggler.robot.sensitivity.model_jacobian`).

**Step rule** (:func:`stable_damping`): for ``G = α J_m⁻¹`` the eigenvalues are ``1 - α μ_i``
with ``μ_i`` those of ``J J_m⁻¹``. The rule takes the *smallest* ``α`` in ``(0, cap]`` with
``ρ <= ρ_max``: the error then shrinks to at most ``ρ_max`` of itself per iteration, and the small
step averages the most noise for that rate (with ``J = J_m`` and per-iteration noise ``w`` of
variance ``σ²`` in the result, the aim's remaining systematic error ``u_{n+1} = (1 - α) u_n -
α w_n`` settles at variance ``α σ² / (2 - α)``).
If no ``α <= cap`` reaches ``ρ_max`` it takes the ``α`` of least ``ρ`` and says so. For real
positive ``μ`` in ``[μ_lo, μ_hi]`` the bound is met by ``α`` in
``[(1 - ρ_max) / μ_lo, (1 + ρ_max) / μ_hi]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from juggler.learning.base import ContractError, Learner
from juggler.learning.records import HitRecord, HitState
from juggler.validation import finite_matrix, positive_float_parameter

PRIOR_RECORDS = 5.0
"""Weight of the prior Jacobian in :func:`estimate_jacobian`: as many records as this, each
with an aim ``PRIOR_AIM_SPREAD_M`` off the mean along every axis."""
PRIOR_AIM_SPREAD_M = 0.02
DETERMINED_FACTOR = 10.0
"""``J`` counts as determined by its records when, in the aims' least-informative direction
(the state's effect taken out), the records weigh at least this many times the prior: the
estimate there is then at least 10/11 the data's. Below it ``J`` is partly the prior's (the
identity), and so would be any ``ρ`` computed from it."""
STATE_RIDGE = 1e-6
"""Ridge on the state terms' coefficients in :func:`estimate_jacobian` (terms are ~1 in size)."""
DAMPING_GRID = 4000
"""Points of the grid over ``(0, cap]`` that :func:`stable_damping` searches."""
ITERATIVE = ("constant", "newton", "rls")
"""The registered learners whose updates are iterations with a gain (``learner_gain``)."""
DEFAULT_STATE = HitState(2, (0.0, 0.0), (0.0, 0.0, -4.4))
"""Where :func:`learner_gain` asks for the gain by default: a later hit at the paddle's
centre, falling at 4.4 m/s (the ball's speed after the task's 1 m rise)."""


@dataclass(frozen=True)
class JacobianEstimate:
    """``J = ∂result/∂aim`` (m/m) estimated from records.

    Attributes
    ----------
    matrix
        Shape (3, 3).
    n_records
        Records used.
    residual_std_m
        Per component, the standard deviation of the fit's residuals (m), shape (3,).
    aim_spread_m
        Per component, the standard deviation of the records' aims (m).
    aim_information_m2
        The smallest eigenvalue of ``Rᵀ R`` (m²), ``R`` the centred aims with the state
        terms' part taken out (regressed on them): what the records say about ``J`` in the
        direction they say least about. Aims that never varied along some direction
        (the trials of one iteration share an aim: two iterations vary along one line), or
        that only followed the state (a learner correcting by state), give ~0.
    prior_weight_m2
        ``μ``, the prior's weight against it (m²).
    """

    matrix: np.ndarray
    n_records: int
    residual_std_m: np.ndarray
    aim_spread_m: np.ndarray
    aim_information_m2: float = np.inf
    prior_weight_m2: float = 0.0

    @property
    def determined(self) -> bool:
        """Whether the records, not the prior, decide ``J`` in every direction:
        ``aim_information_m2 >= DETERMINED_FACTOR * prior_weight_m2`` (and > 0)."""
        return bool(self.aim_information_m2 > 0.0
                    and self.aim_information_m2 >= DETERMINED_FACTOR * self.prior_weight_m2)


def estimate_jacobian(records: Sequence[HitRecord], *, prior: ArrayLike | None = None,
                      prior_weight: float = 1.0, state_terms: bool = True) -> JacobianEstimate:
    """Least-squares ``J`` from records, shrunk toward ``prior``.

    Fits ``result_k = J aim_k + B s_k + c`` (m) over the records on the paddle's face
    (:func:`juggler.learning.features.on_face`; a rim hit's result is not the face's), with
    ``s_k`` the second-order terms of the state's contact point and the first-hit indicator,
    ``(x, y, first, x², xy, x·first, y², y·first)`` (scaled as in ``features``), when
    ``state_terms``: the state moves the result too, and a learner that corrects by state
    makes the aim follow it, so without them the state's effect is put down to the aim. It
    minimises ``Σ_k |result_k - J aim_k - B s_k - c|² + μ |J - J_prior|²`` with
    ``μ = prior_weight · PRIOR_RECORDS · PRIOR_AIM_SPREAD_M²`` (m²). ``prior`` defaults to
    the identity (the paper's assumption); ``prior_weight=0`` is plain least squares.

    Raises
    ------
    ValueError
        With no records on the face, or with ``prior_weight=0`` and too few records to
        determine ``J``.
    """
    from juggler.learning import features as F

    records = [record for record in records if F.on_face(record)]
    if not records:
        raise ValueError("estimate_jacobian needs at least one record on the paddle's face. "
                         "Got none.")
    prior = np.eye(3) if prior is None else finite_matrix("The 'prior' argument", prior)
    prior_weight = positive_float_parameter("prior_weight", prior_weight, zero_allowed=True)
    aims = np.array([r.aim for r in records], dtype=float)
    results = np.array([r.result for r in records], dtype=float)
    columns = [aims]
    if state_terms:
        names = ["x", "y", "first"]
        z = F.state_matrix([r.state for r in records])[:, F.columns(names)]
        columns.append(F.quadratic_terms(z, names)[:, 1:])
    design = np.hstack(columns)
    design = design - design.mean(axis=0)  # the intercept c, eliminated by centring
    target = results - results.mean(axis=0)
    # Drop constant state columns (e.g. all first hits): they carry nothing, only rank loss.
    keep = np.r_[np.ones(3, dtype=bool), np.ptp(design[:, 3:], axis=0) > 0]
    design = design[:, keep]
    mu = prior_weight * PRIOR_RECORDS * PRIOR_AIM_SPREAD_M**2
    p = design.shape[1]
    # The state's terms get a whisper of ridge: with fewer records than terms they are then
    # determined (at the minimum norm) and the aim's block still answers to the data.
    penalty = np.diag([mu] * 3 + [STATE_RIDGE] * (p - 3))
    anchor = np.zeros((p, 3))
    anchor[:3, :] = prior.T
    normal = design.T @ design + penalty
    if mu == 0.0 and np.linalg.matrix_rank(design.T @ design) < p:
        if np.linalg.matrix_rank(design[:, :3]) < 3:
            why = "the aims do not vary along every axis"
        else:
            why = (f"the aims vary, but {p - 3} state terms can explain their variation: "
                   "too few records to tell the aim's effect from the state's; give more "
                   "records or state_terms=False")
        raise ValueError(f"estimate_jacobian: {len(records)} records do not determine J "
                         f"({why}); give a prior_weight > 0.")
    solution = np.linalg.solve(normal, design.T @ target + penalty @ anchor)
    residual = target - design @ solution
    return JacobianEstimate(matrix=solution[:3, :].T, n_records=len(records),
                            residual_std_m=residual.std(axis=0), aim_spread_m=aims.std(axis=0),
                            aim_information_m2=_aim_information(design), prior_weight_m2=mu)


def _aim_information(design: np.ndarray) -> float:
    """Smallest eigenvalue of ``Rᵀ R`` (m²): ``R`` the design's three (centred) aim columns
    less their least-squares fit on its state columns. Only what of the aims the state does
    not explain tells ``J`` apart from ``B`` (the state's own effect on the result)."""
    aims, state = design[:, :3], design[:, 3:]
    if state.shape[1]:
        aims = aims - state @ np.linalg.lstsq(state, aims, rcond=None)[0]
    return float(max(np.linalg.eigvalsh(aims.T @ aims)[0], 0.0))


def spectral_radius(matrix: ArrayLike) -> float:
    """``ρ(M) = max |λ_i(M)|`` of a square matrix."""
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(matrix, dtype=float)))))


def iteration_matrix(gain: ArrayLike, jacobian: ArrayLike) -> np.ndarray:
    """``I - J G``: the error's iteration matrix, shape (3, 3)."""
    jacobian = np.asarray(jacobian, dtype=float)
    return np.eye(jacobian.shape[0]) - jacobian @ np.asarray(gain, dtype=float)


def learner_gain(learner: Any, state: HitState | None = None) -> np.ndarray | None:
    """The gain ``G`` of an iterative learner at ``state`` (see the module), or None for a
    learner that is not an iteration with a gain (the batch regressions, none, lookup).

    It is the learner's own :meth:`~juggler.learning.base.Learner.iteration_gain`, which any
    learner may define (one without it has no gain). ``state`` picks the hit group (newton,
    by_hit_index) and the features (rls); by default ``DEFAULT_STATE``.

    Raises
    ------
    ContractError
        If the learner's gain is neither None nor a 3 x 3 matrix of finite numbers.
    """
    method = getattr(learner, "iteration_gain", None)
    gain = None if method is None else method(state or DEFAULT_STATE)
    if gain is None:
        return None
    try:
        matrix = np.asarray(gain, dtype=float)
    except (TypeError, ValueError):
        matrix = None
    if matrix is None or matrix.shape != (3, 3) or not np.all(np.isfinite(matrix)):
        raise ContractError(
            f"learner {type(learner).__name__} broke the contract: its gain (iteration_gain's "
            f"return) must be None or a 3 x 3 matrix of finite numbers. Got {gain!r} instead.")
    return matrix


@dataclass(frozen=True)
class DampingChoice:
    """What :func:`stable_damping` chose: ``damping`` α, the ``rho`` it gives, and whether
    ``rho <= rho_max``."""

    damping: float
    rho: float
    meets_bound: bool


def stable_damping(jacobian: ArrayLike, model_jacobian: ArrayLike | None = None, *,
                   rho_max: float = 0.5, cap: float = 1.0) -> DampingChoice:
    """The step rule: the smallest ``α`` in ``(0, cap]`` with ``ρ(I - α J J_m⁻¹) <= rho_max``.

    Parameters
    ----------
    jacobian
        ``J``, the (estimated) true ``∂result/∂aim``.
    model_jacobian
        ``J_m``, the one the learner divides by; the identity when None (the constant
        correction, damped).
    rho_max
        The bound, in (0, 1).
    cap
        Largest ``α`` allowed, in (0, 1].
    """
    if not positive_float_parameter("rho_max", rho_max) < 1.0:
        raise ValueError(f"The 'rho_max' parameter must be in (0, 1). Got {rho_max!r} instead.")
    if not positive_float_parameter("cap", cap) <= 1.0:
        raise ValueError(f"The 'cap' parameter must be in (0, 1]. Got {cap!r} instead.")
    j = finite_matrix("The 'jacobian' argument", jacobian)
    jm = (np.eye(3) if model_jacobian is None
          else finite_matrix("The 'model_jacobian' argument", model_jacobian, invertible=True))
    mu = np.linalg.eigvals(j @ np.linalg.inv(jm))
    alphas = np.linspace(cap / DAMPING_GRID, cap, DAMPING_GRID)
    rho = np.max(np.abs(1.0 - alphas[:, None] * mu[None, :]), axis=1)
    ok = np.flatnonzero(rho <= rho_max)
    k = int(ok[0]) if ok.size else int(np.argmin(rho))
    return DampingChoice(damping=float(alphas[k]), rho=float(rho[k]), meets_bound=bool(ok.size))


@dataclass(frozen=True)
class StabilityReport:
    """``ρ(I - J G)`` of one learner on one session's records.

    Attributes
    ----------
    learner
        The learner's registered name (or class name).
    rho
        Spectral radius; None for a learner without a gain.
    gain, jacobian
        ``G`` and the ``J`` used, shape (3, 3) (None where there is no gain).
    n_records
        Records ``J`` was estimated from.
    determined
        Whether the records decided ``J`` in every direction
        (:attr:`JacobianEstimate.determined`); if not, ``rho`` is None (it would be partly
        the prior's). True for a ``J`` given, not estimated.
    """

    learner: str
    rho: float | None
    gain: np.ndarray | None
    jacobian: np.ndarray
    n_records: int
    determined: bool = True

    @property
    def converges(self) -> bool | None:
        """``rho < 1``; None without a gain."""
        return None if self.rho is None else self.rho < 1.0

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON values."""
        return {"learner": self.learner, "rho": self.rho, "converges": self.converges,
                "gain": None if self.gain is None else self.gain.tolist(),
                "jacobian": self.jacobian.tolist(), "n_records": self.n_records,
                "determined": self.determined}


def stability_report(learner: Learner, records: Sequence[HitRecord], *,
                     jacobian: ArrayLike | JacobianEstimate | None = None,
                     state: HitState | None = None) -> StabilityReport:
    """``ρ(I - J G)`` for ``learner`` as it stands (fit it first), with ``J`` estimated from
    ``records`` (identity prior) unless given, as a matrix or an estimate; ``rho`` None where
    an estimate is not determined by its records (:attr:`JacobianEstimate.determined`)."""
    if jacobian is None:
        jacobian = estimate_jacobian(records)
    determined = True
    if isinstance(jacobian, JacobianEstimate):
        jacobian, determined = jacobian.matrix, jacobian.determined
    jacobian = np.asarray(jacobian, dtype=float)
    gain = learner_gain(learner, state)
    rho = (None if gain is None or not determined
           else spectral_radius(iteration_matrix(gain, jacobian)))
    return StabilityReport(learner=getattr(learner, "name", type(learner).__name__), rho=rho,
                           gain=gain, jacobian=jacobian, n_records=len(records),
                           determined=determined)


def session_rho(learner: Any, records: Sequence[HitRecord], *,
                state: HitState | None = None) -> float | None:
    """``ρ(I - J G)`` of a fitted ``learner`` at ``state`` (``DEFAULT_STATE`` by default), with
    ``J`` estimated from ``records``, its session's; None for a learner without a gain, with
    no record on the paddle's face to estimate ``J`` from, or with records that do not
    determine ``J`` (their aims varied too little, or only with the state)."""
    if learner_gain(learner, state) is None:
        return None
    try:
        return stability_report(learner, records, state=state).rho
    except ValueError:  # no record on the face
        return None


def session_stability(records: Sequence[HitRecord], learners: Sequence[Learner], *,
                      jacobian: ArrayLike | JacobianEstimate | None = None,
                      ) -> list[StabilityReport]:
    """One :class:`StabilityReport` per learner, each fitted to ``records`` (a session), against
    one ``J``, estimated from the same records unless given (e.g. the ``ITERATIVE`` learners,
    made by :func:`juggler.learning.registry.make_learner` with their default parameters);
    estimated, each ``rho`` is None where the records do not determine it."""
    if jacobian is None:
        jacobian = estimate_jacobian(records)
    return [stability_report(learner.fit(records), records, jacobian=jacobian)
            for learner in learners]


def convergence_text(rho: float) -> str:
    """``0.24 (converges)``: a spectral radius for people (below 1 the error shrinks by that
    factor an iteration)."""
    return f"{rho:.2f} ({'converges' if rho < 1.0 else 'does not converge'})"
