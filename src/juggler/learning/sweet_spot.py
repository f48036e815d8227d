"""Land the ball on the paddle's sweet spot, found from the robot's own records.

A learner of the measured error drives the robot's *measured* landing point to the target.
Where the cameras or the arm are miscalibrated (lab1989), the measured point is off the true
one, so even a perfect learner lands the ball off the paddle's true centre, nearer one rim
(``juggler.experiments.results.UnseenErrors`` measures this from ground truth). Nothing the
robot senses shows the offset directly, but its records carry a trace of it: a paddle
mounted at its centre is deader towards its rim, so the ball rises highest, for the same
aim, where it truly meets the centre.

This learner wraps a learner of the measured error (``base``, default ``gp``) and moves
every landing target onto that sweet spot. Per hit on the paddle's face it keeps the
predicted contact point ``p = (x, y)`` (m, the robot's paddle coordinates: the measured
landing point of the hit before) and the apex residual

    u = result_z - aim_z                                          (m)

how much higher the ball rose than the robot's models aimed, less what the arm's recoil
explains (below). It fits by least squares the quadratic response surface (Box & Wilson
1951)

    u = b0 + b1 first + gᵀ p + ½ pᵀ H p + noise,     H = [[2 a, c], [c, 2 d]]

(``first`` = 1 for the dropped ball's first hit, whose incoming state differs), whose
stationary point, the surface's peak where H is negative definite, is the sweet spot

    ĉ = -H⁻¹ g                                                    (m)

It is trusted only when the peak is real and located: H negative definite, and ĉ's
standard error (the delta method's, along its least certain direction) at most
``max_centre_se_m``; otherwise (a flat or convex surface, a faint peak far off, too few
records) the shift is zero and the learner is its base. The shift is
ĉ clipped to a trust region of radius ``max_shift_m`` and every aim is the base learner's
for the moved target:

    s = ĉ · min(1, max_shift_m / |ĉ|),     aim = base.aim(target + (s, 0), state)

The base learner learns from every record as given (it models ``result - aim``, which the
shift does not change).

**The arm's recoil.** Any other effect on the apex linear in ``p`` tilts the surface and
moves ĉ off the true centre by ``-H⁻¹`` times its slope, which no fit of the apexes alone
can tell apart. The largest is the arm's recoil: a heavy ball meets an arm that gives way
under it, the more so the longer joint 3's lever ``ℓ`` at the contact, so the bounce is
deader on the paddle's far side (:mod:`juggler.robot.sensitivity`: ``e' = (e - r) / (1 + r)``,
``r = (m ℓ² / I3) (1 - kv T / (2 I3))``, joint 3's servo holding it through the contact).
Measured on the ideal world (version 2) with lab1989's rim loss and tilt noise (6
runs of 150 hits without learning, an exploratory script), lab1989's 70 g ball put ĉ 14.1 mm
off the true centre in y; its rubber face's friction alone 1.2 mm, both together 13.6 mm.
So each residual is corrected by the apex change the robot's nominal chain predicts from
the recoil,

    u = result_z - aim_z - (apex(aim, state; m) - apex(aim, state; 0))      (m)

with ``m`` = ``ball_mass_kg`` (the nominal ball's, ``juggler.geometry.BALL_MASS_KG``).
With the free body's recoil (no servo) the correction over-corrected: on that world (ball and
friction) ĉ lay 5.6 mm past the true centre in y (0.2 mm off in x), and on lab1989, from
210 practice hits, 32-39 mm against the true centre's ~27. Drops on the still paddle showed
why: the servo takes back 17 % of the free body's recoil. With it (the default;
``servo_held=False`` is the free arm), ĉ lies 2.8 mm past the centre on the tests' version
of that world (6.1 mm with the free arm; 2.2 and 5.4 mm with ideal's version 2, whose
restitution setting was 0.72), and at 28-33 mm on lab1989 (seeds 0-9). The rest
is lab1989's softer ball, whose ~10 ms contact lets the servo take back ~30 %, more than
the design's 5.7 ms the robot knows (210-hit practice records of seeds 0-3 refitted with
the world's own contact: 27-31 mm). See the README.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from juggler import geometry
from juggler.learning import features as F
from juggler.learning.base import Learner, aims_at_target
from juggler.learning.records import HitRecord, HitState

# The module, not its function: juggler.robot.sensitivity imports juggler.learning.records, so
# importing it first comes back here (via the learner registry) while it is half made.
from juggler.robot import sensitivity
from juggler.robot.config import RobotConfig
from juggler.validation import bool_parameter, int_parameter, positive_float_parameter

SCALE_M = 0.1
"""Contact coordinates are divided by this before the fit, for a well-conditioned design."""
N_COEFFICIENTS = 7
"""b0, b1, g (2), a, c, d."""


FREE_ARM = dataclasses.replace(RobotConfig(), joint_servo_kv_nms_per_rad=(0.0, 0.0, 0.0))
"""The robot's nominal configuration with its drives' velocity gains at zero: an arm that
recoils as a free body while the ball is on the paddle (``servo_held=False``)."""


def recoil_apex_m(record: HitRecord, ball_mass_kg: float, *, servo_held: bool = True) -> float:
    """The apex change (m, <= 0) the robot's nominal chain predicts for ``record``'s aim and
    state from the arm's recoil under a ball of ``ball_mass_kg`` (module docstring), joint 3
    held by its servo through the contact (or, without ``servo_held``, free); 0 where the
    chain has no answer, or for a massless ball."""
    if ball_mass_kg == 0.0:
        return 0.0
    try:
        recoiled = sensitivity.predicted_result(record.aim, record.state,
                                                config=None if servo_held else FREE_ARM,
                                                ball_mass_kg=ball_mass_kg)
        rigid = sensitivity.predicted_result(record.aim, record.state)
        return float(recoiled[2] - rigid[2])
    except ValueError:
        return 0.0


def surface_data(records: Sequence[HitRecord], recoil_m: Sequence[float] | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`sweet_spot`'s inputs from records: the predicted contact points (n, 2) (m),
    the apex residuals ``result_z - aim_z - recoil`` (n,) (m), with each record's
    :func:`recoil_apex_m` in ``recoil_m`` (none: no recoil), and the first-hit flags (n,)."""
    residuals = np.array([r.result[2] - r.aim[2] for r in records])
    if recoil_m is not None:
        residuals = residuals - np.asarray(recoil_m, dtype=float)
    return (np.array([r.state.contact_xy_m for r in records]).reshape(-1, 2), residuals,
            np.array([1.0 if r.state.hit_index == 1 else 0.0 for r in records]))


def sweet_spot(contacts_m: np.ndarray, residuals_m: np.ndarray, first: np.ndarray
               ) -> tuple[np.ndarray | None, float]:
    """The peak ``ĉ = -H⁻¹ g`` of the fitted response surface (module docstring), and its
    standard error.

    The error is the delta method's: with θ = (g, a, c, d) and their covariance ``Σ`` from the
    least-squares fit, ``dĉ = -H⁻¹ (dg + dH ĉ)`` gives the Jacobian ``D = ∂ĉ/∂θ`` and the
    covariance ``D Σ Dᵀ``; the standard error returned is the square root of its larger
    eigenvalue (m), the uncertainty along the least certain direction.

    Parameters
    ----------
    contacts_m
        Predicted contact points, shape (n, 2) (m).
    residuals_m
        Apex residuals ``result_z - aim_z``, shape (n,) (m).
    first
        1.0 for a first hit, else 0.0, shape (n,).

    Returns
    -------
    (centre, standard_error)
        ``centre`` (m, shape (2,)) is None where the surface has no peak (H not negative
        definite) or cannot be fitted (fewer than 8 points, or a singular design), and the
        standard error is then ``inf``.
    """
    n = len(residuals_m)
    if n <= N_COEFFICIENTS:
        return None, float("inf")
    x, y = (np.asarray(contacts_m) / SCALE_M).T
    # Records with no first hit, or only first hits, have no first-hit offset to fit.
    offsets = [np.ones(n)] + ([first] if 0.0 < np.mean(first) < 1.0 else [])
    design = np.column_stack([*offsets, x, y, x * x, x * y, y * y])
    coefficients, _, rank, _ = np.linalg.lstsq(design, residuals_m, rcond=None)
    if rank < design.shape[1]:
        return None, float("inf")
    k = len(offsets)  # the surface's terms g, a, c, d follow the offsets
    gradient, (a, c, d) = coefficients[k:k + 2], coefficients[k + 2:]
    hessian = np.array([[2.0 * a, c], [c, 2.0 * d]])
    if np.linalg.eigvalsh(hessian)[-1] >= 0.0:
        return None, float("inf")
    inverse = np.linalg.inv(hessian)
    centre = -inverse @ gradient
    residual = residuals_m - design @ coefficients
    covariance = (residual @ residual / (n - design.shape[1])
                  * np.linalg.inv(design.T @ design))[k:, k:]
    # Columns: ∂ĉ/∂g1, ∂ĉ/∂g2, ∂ĉ/∂a, ∂ĉ/∂c, ∂ĉ/∂d (dH/da = [[2, 0], [0, 0]], ...).
    jacobian = -inverse @ np.column_stack(
        [[1.0, 0.0], [0.0, 1.0], [2.0 * centre[0], 0.0], [centre[1], centre[0]],
         [0.0, 2.0 * centre[1]]])
    variance = np.linalg.eigvalsh(jacobian @ covariance @ jacobian.T)[-1]
    return centre * SCALE_M, float(np.sqrt(max(variance, 0.0))) * SCALE_M


class SweetSpotLearner(Learner):
    """A base learner that lands the ball on the sweet spot, where the apexes peak.

    Every landing target is moved onto the peak of the records' apex residuals over the
    paddle (module docstring).

    Parameters
    ----------
    base
        The learner of the measured error that chooses the aims, or its registered name
        (the command line's ``--param base=rls``); default ``"gp"``. A learner is used as
        given, not reset (one trained apart keeps what it learned, until :meth:`reset` or
        :meth:`fit`).
    min_records
        Hits on the paddle's face before the sweet spot is fitted, ``>= 8``.
    max_shift_m
        Radius of the trust region of the target's shift (m).
    max_centre_se_m
        The largest standard error of the fitted peak (m) for it to be trusted.
    ball_mass_kg
        The ball's mass (kg) under which the arm recoils, for the residuals' recoil
        correction; default the nominal platform tennis ball's; 0: no correction (a rigid
        arm, the paper's assumption).
    servo_held
        Whether joint 3's servo holds the recoiling arm through the contact (the default),
        or the arm recoils as a free body (the learner before the servo was modelled).

    Attributes
    ----------
    records_ : list of HitRecord
        The records on the paddle's face, which the sweet spot is fitted to.
    recoil_m_ : list of float
        Each of ``records_``'s apex change from the arm's recoil (m), :func:`recoil_apex_m`.
    shift_m_ : numpy.ndarray, shape (2,)
        The shift of the landing target now in use (m); zero before a peak is trusted.
    centre_m_ : numpy.ndarray or None
        The last fitted sweet spot ĉ (m) before clipping; None while there is no peak.
    centre_se_m_ : float
        The fitted peak's standard error (m); ``inf`` while there is no peak.
    """

    name: ClassVar[str] = "sweetspot"

    def __init__(self, base: Learner | str = "gp", *, min_records: int = 30,
                 max_shift_m: float = 0.05, max_centre_se_m: float = 0.01,
                 ball_mass_kg: float = geometry.BALL_MASS_KG, servo_held: bool = True) -> None:
        if isinstance(base, str):
            from juggler.learning.registry import make_learner  # the registry imports us

            base = make_learner(base)
        if not isinstance(base, Learner):
            raise TypeError(f"The 'base' parameter must be a Learner. Got "
                            f"{type(base).__name__} instead.")
        self.base = base
        self.min_records = int_parameter("min_records", min_records,
                                         minimum=N_COEFFICIENTS + 1)
        self.max_shift_m = positive_float_parameter("max_shift_m", max_shift_m)
        self.max_centre_se_m = positive_float_parameter("max_centre_se_m", max_centre_se_m)
        self.ball_mass_kg = positive_float_parameter("ball_mass_kg", ball_mass_kg,
                                                     zero_allowed=True)
        self.servo_held = bool_parameter("servo_held", servo_held)
        self._forget_sweet_spot()

    def propose_aim(self, target: ArrayLike, state: HitState) -> np.ndarray:
        """Return the base learner's aim for the target moved by ``(shift_m_, 0)`` (m)."""
        moved = self._check_target(target) + np.append(self.shift_m_, 0.0)
        return self.base.propose_aim(moved, self._check_state(state))

    def update(self, record: HitRecord) -> Self:
        """Teach the base learner ``record``; keep it (if on the face) and refit the sweet
        spot; return ``self``."""
        self.base.update(self._check_record(record))
        if F.on_face(record):
            self.records_.append(record)
            self.recoil_m_.append(self._recoil_m(record))
            self._refit()
        return self

    @property
    def fit_minimum(self) -> int:
        """The base learner's: the sweet spot itself needs none (it waits for data)."""
        return self.base.fit_minimum

    def fit(self, records: Sequence[HitRecord]) -> Self:
        """Forget, fit the base learner to ``records`` and the sweet spot to those on the
        face; return ``self``."""
        records = [self._check_record(record) for record in records]
        self.reset()
        self.base.fit(records)
        self.records_ = [record for record in records if F.on_face(record)]
        self.recoil_m_ = [self._recoil_m(record) for record in self.records_]
        self._refit()
        return self

    def _recoil_m(self, record: HitRecord) -> float:
        """``record``'s apex change from the arm's recoil under this learner's ball (m)."""
        return recoil_apex_m(record, self.ball_mass_kg, servo_held=self.servo_held)

    def _hand_down_rng(self, generator: np.random.Generator) -> None:
        """The generator's child goes to the base learner (a base that draws random numbers
        would otherwise draw the same ones in every run)."""
        (child,) = generator.spawn(1)
        if isinstance(self.base, Learner):
            self.base.rng = child

    def reset(self) -> Self:
        """Forget the records, the sweet spot and the base learner's state; return ``self``."""
        self.base.reset()
        return self._forget_sweet_spot()

    def _forget_sweet_spot(self) -> Self:
        """Forget the records and the sweet spot (not the base learner's state)."""
        self.records_: list[HitRecord] = []
        self.recoil_m_: list[float] = []
        self.shift_m_ = np.zeros(2)
        self.centre_m_: np.ndarray | None = None
        self.centre_se_m_ = float("inf")
        return self

    @property
    def is_fitted(self) -> bool:
        """Whether the base learner can propose (the shift itself needs no data)."""
        return self.base.is_fitted

    @property
    def unfitted_reason(self) -> str | None:
        """The base learner's (``MemoryLearner.unfitted_reason``), if it says one."""
        return getattr(self.base, "unfitted_reason", None)

    @property
    def aims_at_target(self) -> bool:
        """Whether the base aims at the target and no landing shift is fitted yet."""
        return aims_at_target(self.base) and not np.any(self.shift_m_)

    def _refit(self) -> None:
        if len(self.records_) < self.min_records:
            return
        centre, self.centre_se_m_ = sweet_spot(*surface_data(self.records_, self.recoil_m_))
        self.centre_m_ = centre
        if centre is None or not self.centre_se_m_ <= self.max_centre_se_m:
            self.shift_m_ = np.zeros(2)
            return
        radius = float(np.hypot(*centre))
        self.shift_m_ = centre * min(1.0, self.max_shift_m / radius) if radius > 0 else centre
