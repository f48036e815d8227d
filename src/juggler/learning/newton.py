"""Sensitivity-scaled (Newton) correction: the paper's equation 6 divided by ∂result/∂aim.

Ploeger & Peters, "Task-Error Residual Learning for Real-Robot Five-Ball Juggling" (2026,
arXiv:2606.16978) found a fixed-Jacobian Newton update of the task-level command the most
reliable learner on a real five-ball juggler. Here, with ``J = ∂result/∂aim`` (m/m) and a
damping ``α`` in (0, 1], vectors ``(x_m, y_m, apex_z_m)``:

    aim_n       = target - Δaim_n                                          (paper, 4)
    Δaim_{n+1}  = Δaim_n + α J⁻¹ (result_n - target)                       (Newton step)

which is equation 6 when ``J = I`` and ``α = 1``. Written with the aim the record says was
used, so that it holds whoever chose it: the correction that would have hit the target under
the local linear model ``result ≈ result_n + J (aim - aim_n)`` is

    Δ*_n        = target - aim_n + J⁻¹ (result_n - target)
    Δaim_{n+1}  = Δaim_n + α (Δ*_n - Δaim_n)

``result_n`` and ``aim_n`` are means over the iteration's trials (as in
:mod:`juggler.learning.constant`). Under ``result = J_true aim + b`` the error then evolves as
``e_{n+1} = (I - α J_true J⁻¹) e_n``: with ``J = J_true`` it shrinks by ``|1 - α|`` per
iteration (see :mod:`juggler.learning.stability`).

Where J comes from (``jacobian``):

- ``"model"``: the robot's own nominal model chain, by central finite differences at each
  record's state and aim (:func:`juggler.robot.sensitivity.model_jacobian`), averaged over the
  iteration's trials; never the world.
- ``"broyden"``: starts from the model's J and is corrected online from successive
  iterations, ``J += (Δr - J Δa) Δaᵀ / (Δaᵀ Δa)`` with ``Δa``, ``Δr`` the changes of mean aim
  and mean result (Broyden's "good" rank-one update). A step shorter than 1 mm is too noisy to
  learn from and is skipped; an update that would make ``J`` singular or ill-conditioned
  (condition number above 100, or a determinant of the other sign) is refused.
- ``"identified"``: the model chain with the ball's coefficient of restitution identified
  from the group's own records (the last IDENTIFY_RECORDS of them): the paddle is still
  planned with the robot's estimate ``e``, but the chain answers with the ``e_w`` under which
  it predicts the apex heights the robot measured
  (:func:`juggler.robot.sensitivity.identify_restitution`). The model's J misses a livelier
  ball (lab1989's 0.80 against 0.72): its ``∂apex/∂aim_z`` is then about 9 % low, and a full
  step overshoots the apex by that much, more than the bounce variability's 9 mm.
- ``"identity"``: ``J = I``, the paper's assumption (a damped constant correction).
- a 3 x 3 matrix (nested lists, m/m): a fixed J identified beforehand, e.g. by
  :func:`juggler.learning.stability.estimate_jacobian` from an earlier session's records
  (the robot's own measurements, so it includes what the models miss).

The model chain's flight is drag-free, as the paper's is, unless ``drag_per_m`` gives it the
ball's air drag (``juggler.geometry.BALL_DRAG_PER_M`` for the nominal ball; see
:mod:`juggler.robot.sensitivity`). Drag takes more off a higher apex, so a drag-free chain
identified at one aim sees too steep an apex: on lab1989's first hit its first step left the
apex +0.45 σ (~4 mm) high on average over seeds 0-29, with drag +0.16 σ.

Like the paper's constant correction it learns one ``Δaim`` for every state, not a function of
the state; with ``per_hit_index`` (the default) one for the first hit of the dropped ball and
one for all later hits, because the first hit comes from a 1.5 m drop and the others from
about 1 m (the paper's section 3.2). Step rules that bound the spectral radius: a trust
region ``max_step_m`` on ``|Δaim_{n+1} - Δaim_n|``, and ``rho_max``, which sets each group's
``α`` from the Jacobian estimated from its records (:func:`~juggler.learning.stability.
stable_damping`) so that the estimated ``ρ(I - α J_est J⁻¹) <= rho_max`` where possible.
"""

from __future__ import annotations

from typing import ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from juggler.learning.base import Learner
from juggler.learning.records import TASK_VECTOR, HitRecord, HitState
from juggler.learning.stability import estimate_jacobian, stable_damping
from juggler.validation import (
    bool_parameter,
    finite_vector,
    int_parameter,
    positive_float_parameter,
)

JACOBIANS = ("model", "identified", "broyden", "identity")
"""Where the Newton learner's Jacobian comes from."""
BROYDEN_MIN_STEP_M = 1e-3
"""Broyden learns nothing from an aim change shorter than this (m): the result's change is
then mostly noise."""
BROYDEN_MAX_CONDITION = 100.0
"""Broyden refuses an update whose Jacobian's condition number would exceed this."""
IDENTIFY_RECORDS = 50
"""``jacobian="identified"`` identifies the restitution from at most this many of a group's
latest records (enough to average the apex noise; a bound on the cost per step)."""
RHO_MIN_RECORDS = 10
"""With ``rho_max``, the damping is adapted once a group has this many records."""


class NewtonCorrectionLearner(Learner):
    """One Δaim per hit group, stepped by ``α J⁻¹ (result - target)``.

    Parameters
    ----------
    damping
        ``α`` in (0, 1]: 1 is the full Newton step; smaller averages noise over iterations.
    jacobian
        ``"model"``, ``"identified"``, ``"broyden"``, ``"identity"`` or a fixed 3 x 3
        matrix (the module ``juggler.learning.newton`` says what each is).
    per_hit_index
        One correction for the first hit and one for the rest (True), or one for all.
    trials_per_iteration
        Trials averaged per iteration, ``>= 1`` (the protocol changes it between its
        stages, through ``set_trials_per_iteration``).
    initial_correction
        ``Δaim_0`` of every group (m), three numbers; None means zero.
    max_step_m
        Trust region: the largest change of Δaim per iteration (m, Euclidean); None: none.
    rho_max
        Bound on the estimated spectral radius, in (0, 1); None leaves ``α = damping``. The
        damping is adapted from RHO_MIN_RECORDS records on, before they determine J by
        :attr:`juggler.learning.stability.JacobianEstimate.determined`'s criterion: the
        estimate is then partly the prior (the J in use), so α errs high, but it moves from
        ``damping`` toward the stable one (a fixed α would diverge where J is 2.5 I).
    drag_per_m
        ``k`` of the ball's quadratic air drag in the model chain's flight (1/m, ``>= 0``);
        0, the default, is the paper's drag-free chain.

    Attributes
    ----------
    corrections_ : numpy.ndarray, shape (groups, 3)
        Δaim of each group (m); row 0 the first hit (or every hit), row 1 the later hits.
    jacobians_ : numpy.ndarray, shape (groups, 3, 3)
        The J each group used last (m/m); the identity before any update.
    dampings_ : numpy.ndarray, shape (groups,)
        The α each group steps with (``damping`` unless ``rho_max`` adapted it).
    iterations_ : numpy.ndarray of int, shape (groups,)
        Updates applied per group.
    restitutions_ : numpy.ndarray, shape (groups,)
        With ``jacobian="identified"``, the coefficient each group's J last used (NaN before
        its first step).
    """

    name: ClassVar[str] = "newton"

    def __init__(self, *, damping: float = 1.0, jacobian: str | list = "model",
                 per_hit_index: bool = True, trials_per_iteration: int = 1,
                 initial_correction: ArrayLike | None = None,
                 max_step_m: float | None = None, rho_max: float | None = None,
                 drag_per_m: float = 0.0) -> None:
        damping = positive_float_parameter("damping", damping)
        if not damping <= 1.0:
            raise ValueError(f"The 'damping' parameter must be in (0, 1]. Got {damping!r} "
                             "instead.")
        self.damping = damping
        self.jacobian = _check_jacobian(jacobian)
        self.per_hit_index = bool_parameter("per_hit_index", per_hit_index)
        self.trials_per_iteration = int_parameter("trials_per_iteration",
                                                  trials_per_iteration, minimum=1)
        if initial_correction is None:
            self.initial_correction: tuple[float, ...] | None = None
        else:
            vector = finite_vector("The 'initial_correction' parameter", initial_correction,
                                   3, TASK_VECTOR)
            self.initial_correction = tuple(float(v) for v in vector)
        self.max_step_m = (None if max_step_m is None
                           else positive_float_parameter("max_step_m", max_step_m))
        if rho_max is not None:
            rho_max = positive_float_parameter("rho_max", rho_max)
            if not rho_max < 1.0:
                raise ValueError(f"The 'rho_max' parameter must be in (0, 1). Got {rho_max!r} "
                                 "instead.")
        self.rho_max = rho_max
        self.drag_per_m = positive_float_parameter("drag_per_m", drag_per_m,
                                                   zero_allowed=True)
        self.reset()

    # ------------------------------------------------------------------ contract
    def group(self, state: HitState) -> int:
        """Row of ``corrections_`` for a hit in ``state``."""
        return 0 if (not self.per_hit_index or state.hit_index == 1) else 1

    def iteration_gain(self, state: HitState) -> np.ndarray:
        """``G = α J_m⁻¹`` (3, 3) of the state's group: its damping over the Jacobian its last
        step divided by."""
        g = self.group(self._check_state(state))
        return self.dampings_[g] * np.linalg.inv(self.jacobians_[g])

    def propose_aim(self, target: ArrayLike, state: HitState) -> np.ndarray:
        """Return ``target - Δaim`` of the state's group (m), shape (3,)."""
        self._check_state(state)
        return self._check_target(target) - self.corrections_[self.group(state)]

    def update(self, record: HitRecord) -> Self:
        """Count ``record`` as a trial of its group's iteration and buffer it; once the
        iteration has all its trials, step from the buffered ones. A record off the paddle's
        face (:func:`features.on_face`: a rim hit, whose result the flat-paddle models cannot
        account for) is a trial of the iteration but not learned from: the step averages the
        others, and an iteration of rim hits only ends without one.

        Raises
        ------
        ValueError
            If the record's target differs from the targets buffered in its group.
        """
        self._check_record(record)
        g = self.group(record.state)
        pending = self.pending_[g]
        if pending and record.target != pending[0].target:
            raise ValueError(
                f"All trials of one iteration must share a target: the buffered trials aimed "
                f"at {pending[0].target}, this record at {record.target}.")
        if _on_face(record):
            pending.append(record)
            self.records_[g].append(record)
        self.trials_seen_[g] += 1
        if self.trials_seen_[g] >= self.trials_per_iteration:
            if pending:
                self._step(g, pending)
            self.pending_[g] = []
            self.trials_seen_[g] = 0
        return self

    def set_trials_per_iteration(self, trials_per_iteration: int) -> Self:
        """Average ``trials_per_iteration`` trials from the next iteration on; return ``self``.

        Raises
        ------
        RuntimeError
            If trials of a current iteration are buffered.
        """
        trials = int_parameter("trials_per_iteration", trials_per_iteration, minimum=1)
        if any(self.trials_seen_):
            raise RuntimeError("Cannot change 'trials_per_iteration' while trials of the "
                               "current iteration are buffered: finish the iteration first.")
        self.trials_per_iteration = trials
        return self

    def reset(self) -> Self:
        """Back to ``Δaim_0`` in every group, ``J = I``, ``α = damping``; return ``self``."""
        groups = 2 if self.per_hit_index else 1
        initial = np.zeros(3) if self.initial_correction is None else np.array(
            self.initial_correction)
        self.corrections_ = np.tile(initial, (groups, 1))
        self.jacobians_ = np.tile(np.eye(3), (groups, 1, 1))
        self.dampings_ = np.full(groups, self.damping)
        self.iterations_ = np.zeros(groups, dtype=int)
        self.restitutions_ = np.full(groups, np.nan)
        self.pending_: list[list[HitRecord]] = [[] for _ in range(groups)]
        # Trials of each group's current iteration, rim hits included (they end it too).
        self.trials_seen_ = [0] * groups
        self.records_: list[list[HitRecord]] = [[] for _ in range(groups)]
        self.last_iterate_: list[tuple[np.ndarray, np.ndarray] | None] = [None] * groups
        return self

    @property
    def is_fitted(self) -> bool:
        """Always ``True``: with no data the aim uses ``Δaim_0``."""
        return True

    @property
    def aims_at_target(self) -> bool:
        """Whether every group's ``Δaim`` is zero: no ``Δaim_0`` and nothing learned yet."""
        return not any(np.any(c) for c in self.corrections_)

    @property
    def correction_(self) -> np.ndarray:
        """Δaim of the first group (m), shape (3,): the first hit's, or every hit's."""
        return self.corrections_[0]

    # ------------------------------------------------------------------ one iteration
    def _step(self, g: int, trials: list[HitRecord]) -> None:
        aim = np.mean([r.aim for r in trials], axis=0)
        result = np.mean([r.result for r in trials], axis=0)
        target = np.asarray(trials[0].target)
        jacobian = self._jacobian(g, trials, aim, result)
        self.jacobians_[g] = jacobian
        needed = target - aim + np.linalg.solve(jacobian, result - target)
        step = self.dampings_[g] * (needed - self.corrections_[g])
        if self.max_step_m is not None:
            length = float(np.linalg.norm(step))
            if length > self.max_step_m:
                step *= self.max_step_m / length
        self.corrections_[g] = self.corrections_[g] + step
        self.iterations_[g] += 1
        self.last_iterate_[g] = (aim, result)
        if self.rho_max is not None and len(self.records_[g]) >= RHO_MIN_RECORDS:
            estimate = estimate_jacobian(self.records_[g], prior=jacobian)
            self.dampings_[g] = stable_damping(estimate.matrix, jacobian,
                                               rho_max=self.rho_max, cap=self.damping).damping

    def _jacobian(self, g: int, trials: list[HitRecord], aim: np.ndarray,
                  result: np.ndarray) -> np.ndarray:
        if not isinstance(self.jacobian, str):
            return np.array(self.jacobian)
        if self.jacobian == "identity":
            return np.eye(3)
        if self.jacobian == "broyden" and self.iterations_[g] > 0:
            return self._broyden(g, aim, result)
        if self.jacobian == "identified":
            from juggler.robot.sensitivity import identify_restitution

            e = identify_restitution(self.records_[g][-IDENTIFY_RECORDS:],
                                     drag_per_m=self.drag_per_m)
            if e is not None:
                self.restitutions_[g] = e
            return _model_jacobian(trials, fallback=self.jacobians_[g], response_restitution=e,
                                   drag_per_m=self.drag_per_m)
        return _model_jacobian(trials, fallback=self.jacobians_[g],
                               drag_per_m=self.drag_per_m)

    def _broyden(self, g: int, aim: np.ndarray, result: np.ndarray) -> np.ndarray:
        jacobian = self.jacobians_[g]
        previous = self.last_iterate_[g]
        if previous is None:
            return jacobian
        da, dr = aim - previous[0], result - previous[1]
        if float(np.linalg.norm(da)) < BROYDEN_MIN_STEP_M:
            return jacobian
        updated = jacobian + np.outer(dr - jacobian @ da, da) / float(da @ da)
        if (np.linalg.cond(updated) > BROYDEN_MAX_CONDITION
                or np.sign(np.linalg.det(updated)) != np.sign(np.linalg.det(jacobian))):
            return jacobian
        return updated


def _check_jacobian(jacobian: object) -> str | list[list[float]]:
    if isinstance(jacobian, str):
        if jacobian in JACOBIANS:
            return jacobian
    else:
        try:
            matrix = np.array(jacobian, dtype=float)
        except (TypeError, ValueError):
            matrix = None
        if (matrix is not None and matrix.shape == (3, 3) and np.all(np.isfinite(matrix))
                and np.linalg.cond(matrix) < BROYDEN_MAX_CONDITION):
            return matrix.tolist()
    raise ValueError(f"The 'jacobian' parameter must be one of {list(JACOBIANS)} or a "
                     f"well-conditioned 3 x 3 matrix. Got {jacobian!r} instead.")


def _on_face(record: HitRecord) -> bool:
    from juggler.learning.features import on_face

    return on_face(record)


def _model_jacobian(trials: list[HitRecord], *, fallback: np.ndarray,
                    response_restitution: float | None = None,
                    drag_per_m: float = 0.0) -> np.ndarray:
    """Mean model Jacobian over the trials (the robot's nominal chain, the ball answering with
    ``response_restitution`` and flying with drag ``drag_per_m``: see
    :func:`~juggler.robot.sensitivity.predicted_result`); ``fallback`` where the models have
    no answer for a trial."""
    # Imported here: juggler.robot.controller imports juggler.learning.records, and the
    # learning package imports the registry, which imports this module.
    from juggler.robot.sensitivity import model_jacobian

    matrices = []
    for record in trials:
        try:
            matrices.append(model_jacobian(record.aim, record.state,
                                           response_restitution=response_restitution,
                                           drag_per_m=drag_per_m))
        except ValueError:
            matrices.append(fallback)
    return np.mean(matrices, axis=0)
