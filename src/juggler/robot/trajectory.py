"""Trajectory model: joint trajectories that bring the paddle to the hitting state at the hit time.

The paper (section 2): the trajectories of joints two and three have three phases, speed-up,
contact and slow-down. Both joints begin at rest; midway through the contact phase joint two
reaches its prescribed hitting angle and joint three its hitting angle and velocity; both
return to rest at the end of the slow-down phase. Planned motions are fifth-order polynomials.

This module plans any number of joints (columns) the same way; a joint whose hitting velocity
is zero (the paper's joint two) simply holds its angle through the contact phase. Joint angles
are in rad, velocities in rad/s, accelerations in rad/s^2, times in s.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from juggler.validation import finite_vector

__all__ = [
    "HitTrajectory",
    "JointLimits",
    "PlanInfeasible",
    "evaluate_quintic",
    "plan_hit",
    "quintic_coefficients",
]


def quintic_coefficients(
    duration_s: float,
    q0: ArrayLike,
    qd0: ArrayLike,
    qdd0: ArrayLike,
    q1: ArrayLike,
    qd1: ArrayLike,
    qdd1: ArrayLike,
) -> np.ndarray:
    """Coefficients of the quintic that meets position, velocity and acceleration at both ends.

    ``q(tau) = sum_k a_k tau^k`` for ``tau`` in ``[0, T]`` with ``q(0) = q0``, ``q'(0) = qd0``,
    ``q''(0) = qdd0``, ``q(T) = q1``, ``q'(T) = qd1``, ``q''(T) = qdd1``. Closed form, with
    ``h = q1 - q0``:

        a0 = q0,   a1 = qd0,   a2 = qdd0 / 2
        a3 = ( 20 h - (8 qd1 + 12 qd0) T - (3 qdd0 -   qdd1) T^2) / (2 T^3)
        a4 = (-30 h + (14 qd1 + 16 qd0) T + (3 qdd0 - 2 qdd1) T^2) / (2 T^4)
        a5 = ( 12 h -  6 (qd1 + qd0) T    + (  qdd1 -   qdd0) T^2) / (2 T^5)

    Parameters
    ----------
    duration_s : float
        Duration ``T`` (s), > 0.
    q0, qd0, qdd0, q1, qd1, qdd1 : float or array_like
        Boundary values (rad, rad/s, rad/s^2); arrays broadcast together, one joint per entry.

    Returns
    -------
    numpy.ndarray
        Shape (6,) for scalar boundary values, (6, *broadcast_shape) otherwise; row k is a_k.
    """
    if not (np.isfinite(duration_s) and duration_s > 0.0):
        raise ValueError(f"duration_s must be a finite number > 0, got {duration_s!r}.")
    T = float(duration_s)
    q0, qd0, qdd0, q1, qd1, qdd1 = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (q0, qd0, qdd0, q1, qd1, qdd1))
    )
    h = q1 - q0
    T2 = T * T
    T3 = T2 * T
    coefficients = np.empty((6, *h.shape))
    coefficients[0] = q0
    coefficients[1] = qd0
    coefficients[2] = 0.5 * qdd0
    coefficients[3] = (20.0 * h - (8.0 * qd1 + 12.0 * qd0) * T - (3.0 * qdd0 - qdd1) * T2) / (
        2.0 * T3
    )
    coefficients[4] = (
        -30.0 * h + (14.0 * qd1 + 16.0 * qd0) * T + (3.0 * qdd0 - 2.0 * qdd1) * T2
    ) / (2.0 * T3 * T)
    coefficients[5] = (12.0 * h - 6.0 * (qd1 + qd0) * T + (qdd1 - qdd0) * T2) / (2.0 * T3 * T2)
    return coefficients


def evaluate_quintic(
    coefficients: np.ndarray, tau_s: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration of quintics by Horner's rule.

    ``q = sum a_k tau^k``, ``qd = sum k a_k tau^(k-1)``, ``qdd = sum k (k-1) a_k tau^(k-2)``.

    Parameters
    ----------
    coefficients : numpy.ndarray
        Shape (6,) or (6, n): one quintic per column, as from :func:`quintic_coefficients`.
    tau_s : float or array_like, shape (M,)
        Time(s) since the start of the polynomial (s).

    Returns
    -------
    q, qd, qdd : numpy.ndarray
        Shape ``tau.shape + coefficients.shape[1:]``.
    """
    a0, a1, a2, a3, a4, a5 = coefficients
    tau = np.asarray(tau_s, dtype=float)
    # Broadcast times down the rows and joints across the columns.
    tau = tau.reshape(tau.shape + (1,) * (coefficients.ndim - 1))
    q = ((((a5 * tau + a4) * tau + a3) * tau + a2) * tau + a1) * tau + a0
    qd = (((5.0 * a5 * tau + 4.0 * a4) * tau + 3.0 * a3) * tau + 2.0 * a2) * tau + a1
    qdd = ((20.0 * a5 * tau + 12.0 * a4) * tau + 6.0 * a3) * tau + 2.0 * a2
    return q, qd, qdd


def _derivative(ascending: np.ndarray) -> np.ndarray:
    """Ascending coefficients of the derivative: ``k a_k`` for k >= 1, along the first axis
    (one polynomial, or one per column)."""
    k = np.arange(1, ascending.shape[0])
    return (k if ascending.ndim == 1 else k[:, None]) * ascending[1:]


def _polynomial_range(ascending: np.ndarray, duration_s: float) -> tuple[float, float]:
    """Exact (min, max) of a polynomial with ascending coefficients over ``[0, duration]``.

    Candidates are the ends and the stationary points. Every root's real part is clipped into
    the interval and kept, so no tolerance on the imaginary part is needed: a spurious
    candidate is still a point of the interval and cannot raise the max above the true one.
    """
    derivative = np.arange(1, ascending.size) * ascending[1:]
    roots = np.roots(derivative[::-1])  # np.roots strips leading zeros of lower-degree cases
    candidates = np.concatenate(([0.0, duration_s], np.clip(roots.real, 0.0, duration_s)))
    values = np.polyval(ascending[::-1], candidates)
    return float(values.min()), float(values.max())


class PlanInfeasible(ValueError):
    """A planned trajectory breaks a joint limit.

    Attributes
    ----------
    joint : int
        Index of the offending joint (column of the plan, from 0); the message numbers the
        joints from 1, as the paper does (column 2 is joint 3).
    quantity : str
        ``"position"``, ``"velocity"`` or ``"acceleration"``.
    value : float
        The offending extreme value (rad, rad/s or rad/s^2).
    limit : float
        The limit it breaks, same units.
    """

    def __init__(self, message: str, *, joint: int, quantity: str, value: float, limit: float):
        super().__init__(message)
        self.joint = joint
        self.quantity = quantity
        self.value = value
        self.limit = limit


@dataclass(frozen=True, slots=True)
class JointLimits:
    """Limits of one joint.

    Attributes
    ----------
    position_rad : tuple of float
        ``(lower, upper)`` joint angle range (rad), ``lower < upper``.
    velocity_radps : float
        Largest allowed ``|qd|`` (rad/s), > 0 (``inf`` for none).
    acceleration_radps2 : float
        Largest allowed ``|qdd|`` (rad/s^2), > 0 (``inf`` for none).
    """

    position_rad: tuple[float, float]
    velocity_radps: float
    acceleration_radps2: float

    def __post_init__(self) -> None:
        try:
            lower, upper = (float(v) for v in self.position_rad)
        except (TypeError, ValueError):
            raise ValueError(
                f"The 'position_rad' field must be a (lower, upper) pair of numbers. "
                f"Got {self.position_rad!r}."
            ) from None
        if not lower < upper:
            raise ValueError(
                f"The 'position_rad' field must satisfy lower < upper. Got {self.position_rad!r}."
            )
        object.__setattr__(self, "position_rad", (lower, upper))
        for name in ("velocity_radps", "acceleration_radps2"):
            value = getattr(self, name)
            if not value > 0.0:  # also rejects NaN
                raise ValueError(f"The '{name}' field must be > 0. Got {value!r} instead.")


@dataclass(frozen=True, eq=False, slots=True)
class HitTrajectory:
    """Joint trajectories for one hit, for any number of joints (columns).

    Phases, with ``c0 = t_hit - contact/2`` and ``c1 = t_hit + contact/2``:

    - before ``t_start``: at rest at ``q_start``;
    - speed-up ``[t_start, c0)``: quintic from rest to ``(q_hit - qd_hit contact/2, qd_hit, 0)``;
    - contact ``[c0, c1]``: ``q = q_hit + qd_hit (t - t_hit)``, so the hitting state is reached
      exactly midway, at ``t_hit``;
    - slow-down ``(c1, t_end]``: quintic from ``(q_hit + qd_hit contact/2, qd_hit, 0)`` to rest
      at ``q_end``;
    - after ``t_end``: at rest at ``q_end``.

    Position, velocity and acceleration are continuous everywhere. Build with
    :func:`plan_hit`.

    Attributes
    ----------
    t_start_s, t_hit_s, t_end_s : float
        Start of the speed-up, the hit (middle of contact), end of the slow-down (s).
    contact_start_s, contact_end_s : float
        Phase boundaries ``c0`` and ``c1`` (s).
    q_start, q_hit, qd_hit, q_end : numpy.ndarray
        Shape (n,): rest pose at the start, hitting angles and velocities, rest pose at the end.
    speedup_coefficients, slowdown_coefficients : numpy.ndarray
        Shape (6, n): quintic coefficients in the time since the start of their phase.
    """

    t_start_s: float
    t_hit_s: float
    t_end_s: float
    contact_start_s: float
    contact_end_s: float
    q_start: np.ndarray
    q_hit: np.ndarray
    qd_hit: np.ndarray
    q_end: np.ndarray
    speedup_coefficients: np.ndarray
    slowdown_coefficients: np.ndarray

    @property
    def n_joints(self) -> int:
        """Number of joints (columns)."""
        return int(self.q_hit.shape[0])

    @property
    def duration_s(self) -> float:
        """``t_end - t_start`` (s)."""
        return self.t_end_s - self.t_start_s

    def evaluate(self, t_s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Planned position, velocity and acceleration at the given time(s).

        Parameters
        ----------
        t_s : float or array_like, shape (M,)
            Time(s) (s), finite, in any order.

        Returns
        -------
        q, qd, qdd : numpy.ndarray
            Shape (n,) for a scalar time, (M, n) for M times (rad, rad/s, rad/s^2).
        """
        t = np.asarray(t_s, dtype=float)
        if t.ndim == 0:
            return self._evaluate_scalar(float(t))
        if t.ndim != 1:
            raise ValueError(f"t_s must be a scalar or have shape (M,), got shape {t.shape}.")
        if not np.isfinite(t).all():
            raise ValueError("t_s must be finite, got NaN or infinity.")
        shape = (t.shape[0], self.n_joints)
        # Rest poses first; the three moving phases overwrite their own rows.
        after = t > self.t_end_s
        q = np.where(after[:, None], self.q_end, self.q_start)
        qd = np.zeros(shape)
        qdd = np.zeros(shape)

        speedup = (t >= self.t_start_s) & (t < self.contact_start_s)
        if speedup.any():
            tau = t[speedup] - self.t_start_s
            q[speedup], qd[speedup], qdd[speedup] = evaluate_quintic(self.speedup_coefficients, tau)
        contact = (t >= self.contact_start_s) & (t <= self.contact_end_s)
        if contact.any():
            q[contact] = self.q_hit + self.qd_hit * (t[contact] - self.t_hit_s)[:, None]
            qd[contact] = self.qd_hit
        slowdown = (t > self.contact_end_s) & ~after
        if slowdown.any():
            tau = t[slowdown] - self.contact_end_s
            q[slowdown], qd[slowdown], qdd[slowdown] = evaluate_quintic(
                self.slowdown_coefficients, tau
            )
        return q, qd, qdd

    def _evaluate_scalar(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # Branching on one time avoids the mask machinery: this is the per-tick path.
        if not np.isfinite(t):
            raise ValueError(f"t_s must be finite, got {t!r}.")
        n = self.n_joints
        if t < self.t_start_s:
            return self.q_start.copy(), np.zeros(n), np.zeros(n)
        if t < self.contact_start_s:
            return evaluate_quintic(self.speedup_coefficients, t - self.t_start_s)
        if t <= self.contact_end_s:
            return self.q_hit + self.qd_hit * (t - self.t_hit_s), self.qd_hit.copy(), np.zeros(n)
        if t <= self.t_end_s:
            return evaluate_quintic(self.slowdown_coefficients, t - self.contact_end_s)
        return self.q_end.copy(), np.zeros(n), np.zeros(n)

    def sample(self, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The whole trajectory on the regular grid ``t_start + k dt`` up to ``t_end``.

        Parameters
        ----------
        dt_s : float
            Grid step (s), > 0; e.g. 0.001 for a 1 kHz servo loop.

        Returns
        -------
        t, q, qd, qdd : numpy.ndarray
            Times, shape (M,) (s), and q, qd, qdd, shape (M, n). The last time is ``t_end``
            when the duration is a whole number of steps, the last grid point before it
            otherwise.
        """
        if not (np.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"dt_s must be a finite number > 0, got {dt_s!r}.")
        # The small slack keeps t_end on the grid despite rounding in duration / dt.
        n_steps = int(np.floor(self.duration_s / dt_s + 1e-9))
        t = self.t_start_s + dt_s * np.arange(n_steps + 1)
        # Rounding in t_start + k dt could push the last point past t_end onto the rest pose.
        t[-1] = min(t[-1], self.t_end_s)
        q, qd, qdd = self.evaluate(t)
        return t, q, qd, qdd

    def _quintic_phases(self) -> tuple[tuple[np.ndarray, float], tuple[np.ndarray, float]]:
        """The speed-up's and the slow-down's (coefficients (6, n), duration s)."""
        return ((self.speedup_coefficients, self.contact_start_s - self.t_start_s),
                (self.slowdown_coefficients, self.t_end_s - self.contact_end_s))

    def _contact_ends(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (n,) at the start and the end of the contact phase (rad)."""
        half_contact = self.contact_end_s - self.t_hit_s
        return self.q_hit - self.qd_hit * half_contact, self.q_hit + self.qd_hit * half_contact

    def _phase_ranges(self, derivative: int) -> tuple[np.ndarray, np.ndarray]:
        """Exact per-joint (min, max) of the ``derivative``-th time derivative over the plan."""
        start, end = self._contact_ends()
        low = np.empty(self.n_joints)
        high = np.empty(self.n_joints)
        for j in range(self.n_joints):
            ranges = []
            for coefficients, duration in self._quintic_phases():
                c = coefficients[:, j]
                for _ in range(derivative):
                    c = _derivative(c)
                ranges.append(_polynomial_range(c, duration))
            if derivative == 0:
                ranges.append((min(start[j], end[j]), max(start[j], end[j])))
            elif derivative == 1:
                ranges.append((float(self.qd_hit[j]), float(self.qd_hit[j])))
            else:
                ranges.append((0.0, 0.0))
            low[j] = min(r[0] for r in ranges)
            high[j] = max(r[1] for r in ranges)
        return low, high

    def position_range_rad(self) -> tuple[np.ndarray, np.ndarray]:
        """Exact per-joint (min, max) joint angle over the whole plan, each shape (n,) (rad)."""
        return self._phase_ranges(0)

    def peak_velocity_radps(self) -> np.ndarray:
        """Exact per-joint peak ``|qd|`` over the whole plan, shape (n,) (rad/s)."""
        low, high = self._phase_ranges(1)
        return np.maximum(-low, high)

    def peak_acceleration_radps2(self) -> np.ndarray:
        """Exact per-joint peak ``|qdd|`` over the whole plan, shape (n,) (rad/s^2)."""
        low, high = self._phase_ranges(2)
        return np.maximum(-low, high)


def _joint_vector(value: ArrayLike, name: str) -> np.ndarray:
    return finite_vector(name, value)


BOUND_MARGIN = 1e-9
"""Relative margin of :func:`_bernstein_within`, far above the rounding (~1e-16) of the bound,
so that a piece the bound clears never sits on a limit."""


@functools.cache
def _bernstein_matrix(degree: int) -> np.ndarray:
    """M with ``b = M a``: the Bernstein coefficients b on [0, 1] of the polynomial with
    ascending power coefficients a, ``b_i = sum_{k <= i} C(i, k) / C(n, k) a_k``."""
    return np.array([[math.comb(i, k) / math.comb(degree, k) if k <= i else 0.0
                      for k in range(degree + 1)] for i in range(degree + 1)])


def _bernstein_within(plan: HitTrajectory, limits: Sequence[JointLimits]) -> bool:
    """Whether the plan keeps every limit, decided as :func:`_check_limits`' exact test would,
    mostly without its 18 polynomial root finds.

    A polynomial on ``[0, T]`` lies within the range of its Bernstein coefficients (the convex
    hull property; ``p(T s) = sum_i b_i C(n, i) s^i (1 - s)^(n - i)``). Each quintic phase's
    position, velocity and acceleration is bounded so, all joints at once; only a piece the
    bound cannot clear gets its exact range (:func:`_polynomial_range`, on the same
    coefficients as :meth:`HitTrajectory._phase_ranges`, so the same numbers).
    """
    lower = np.array([lim.position_rad[0] for lim in limits])
    upper = np.array([lim.position_rad[1] for lim in limits])
    bounds = (np.array([lim.velocity_radps for lim in limits]),
              np.array([lim.acceleration_radps2 for lim in limits]))
    ends = plan._contact_ends()
    if not (np.all(np.minimum(*ends) >= lower) and np.all(np.maximum(*ends) <= upper)
            and np.all(np.abs(plan.qd_hit) <= bounds[0])):
        return False
    for c, duration in plan._quintic_phases():
        for derivative in range(3):
            n = c.shape[0] - 1
            b = _bernstein_matrix(n) @ (c * (duration ** np.arange(n + 1))[:, None])
            lo, hi = b.min(axis=0), b.max(axis=0)
            slack = BOUND_MARGIN * np.maximum(np.abs(lo), np.abs(hi)) + BOUND_MARGIN
            if derivative == 0:
                unclear = (lo - slack < lower) | (hi + slack > upper)
            else:
                unclear = np.maximum(-lo, hi) + slack > bounds[derivative - 1]
            for j in np.flatnonzero(unclear):
                low_j, high_j = _polynomial_range(c[:, j], duration)
                if derivative == 0:
                    if low_j < lower[j] or high_j > upper[j]:
                        return False
                elif max(-low_j, high_j) > bounds[derivative - 1][j]:
                    return False
            c = _derivative(c)
    return True


def _check_limits(plan: HitTrajectory, limits: Sequence[JointLimits]) -> None:
    if _bernstein_within(plan, limits):
        return  # else the exact ranges, in the order the errors are raised
    low, high = plan.position_range_rad()
    peak_velocity = plan.peak_velocity_radps()
    peak_acceleration = plan.peak_acceleration_radps2()
    for j, limit in enumerate(limits):
        lower, upper = limit.position_rad
        if low[j] < lower:
            raise PlanInfeasible(
                f"joint {j + 1}: position reaches {low[j]:.6g} rad, below the lower position limit "
                f"{lower:.6g} rad.",
                joint=j,
                quantity="position",
                value=float(low[j]),
                limit=lower,
            )
        if high[j] > upper:
            raise PlanInfeasible(
                f"joint {j + 1}: position reaches {high[j]:.6g} rad, above the upper position "
                f"limit {upper:.6g} rad.",
                joint=j,
                quantity="position",
                value=float(high[j]),
                limit=upper,
            )
        if peak_velocity[j] > limit.velocity_radps:
            raise PlanInfeasible(
                f"joint {j + 1}: peak |velocity| {peak_velocity[j]:.6g} rad/s exceeds the velocity "
                f"limit {limit.velocity_radps:.6g} rad/s.",
                joint=j,
                quantity="velocity",
                value=float(peak_velocity[j]),
                limit=float(limit.velocity_radps),
            )
        if peak_acceleration[j] > limit.acceleration_radps2:
            raise PlanInfeasible(
                f"joint {j + 1}: peak |acceleration| {peak_acceleration[j]:.6g} rad/s^2 exceeds "
                f"the acceleration limit {limit.acceleration_radps2:.6g} rad/s^2.",
                joint=j,
                quantity="acceleration",
                value=float(peak_acceleration[j]),
                limit=float(limit.acceleration_radps2),
            )


def plan_hit(
    *,
    q_start: ArrayLike,
    q_hit: ArrayLike,
    qd_hit: ArrayLike,
    q_end: ArrayLike,
    t_hit_s: float,
    speedup_s: float,
    contact_s: float,
    slowdown_s: float,
    limits: Sequence[JointLimits] | None = None,
) -> HitTrajectory:
    """Plan the three-phase hit: speed-up from rest, constant-velocity contact, slow-down to rest.

    Speed-up over ``[t_hit - contact/2 - speedup, t_hit - contact/2]``: quintic from
    ``(q_start, 0, 0)`` to ``(q_hit - qd_hit contact/2, qd_hit, 0)``. Contact over
    ``t_hit +- contact/2``: ``q = q_hit + qd_hit (t - t_hit)``. Slow-down over
    ``[t_hit + contact/2, t_hit + contact/2 + slowdown]``: quintic from
    ``(q_hit + qd_hit contact/2, qd_hit, 0)`` to ``(q_end, 0, 0)``.

    Parameters
    ----------
    q_start, q_hit, qd_hit, q_end : array_like, shape (n,)
        Rest pose before the hit, hitting angles (rad) and velocities (rad/s) at ``t_hit``,
        rest pose after the hit.
    t_hit_s : float
        Time of the hit, the middle of the contact phase (s).
    speedup_s, slowdown_s : float
        Durations of the speed-up and slow-down phases (s), > 0.
    contact_s : float
        Duration of the contact phase (s), >= 0.
    limits : sequence of JointLimits, optional
        One per joint. When given, the exact position range, peak ``|velocity|`` and peak
        ``|acceleration|`` of every joint over the whole plan are checked against them.

    Returns
    -------
    HitTrajectory

    Raises
    ------
    ValueError
        If a shape or value is invalid.
    PlanInfeasible
        If a limit is broken; the message names the joint index, the quantity, the value and
        the limit.
    """
    q_start_v = _joint_vector(q_start, "q_start")
    q_hit_v = _joint_vector(q_hit, "q_hit")
    qd_hit_v = _joint_vector(qd_hit, "qd_hit")
    q_end_v = _joint_vector(q_end, "q_end")
    n = q_hit_v.shape[0]
    for name, v in (("q_start", q_start_v), ("qd_hit", qd_hit_v), ("q_end", q_end_v)):
        if v.shape[0] != n:
            raise ValueError(
                f"{name} must have the same length as q_hit ({n}), got length {v.shape[0]}."
            )
    if not np.isfinite(t_hit_s):
        raise ValueError(f"t_hit_s must be finite, got {t_hit_s!r}.")
    for name, value in (("speedup_s", speedup_s), ("slowdown_s", slowdown_s)):
        if not (np.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}.")
    if not (np.isfinite(contact_s) and contact_s >= 0.0):
        raise ValueError(f"contact_s must be a finite number >= 0, got {contact_s!r}.")
    if limits is not None:
        if len(limits) != n:
            raise ValueError(f"limits must have one entry per joint ({n}), got {len(limits)}.")
        for j, limit in enumerate(limits):
            if not isinstance(limit, JointLimits):
                raise ValueError(f"limits[{j}] must be a JointLimits, got {type(limit).__name__}.")

    t_hit = float(t_hit_s)
    half_contact = 0.5 * float(contact_s)
    contact_start = t_hit - half_contact
    contact_end = t_hit + half_contact
    zeros = np.zeros(n)
    # Contact is entered and left at the hitting velocity with zero acceleration, so that
    # acceleration (and the feedforward torque built from it) stays continuous.
    contact_entry = q_hit_v - qd_hit_v * half_contact
    contact_exit = q_hit_v + qd_hit_v * half_contact
    speedup = quintic_coefficients(
        float(speedup_s), q_start_v, zeros, zeros, contact_entry, qd_hit_v, zeros
    )
    slowdown = quintic_coefficients(
        float(slowdown_s), contact_exit, qd_hit_v, zeros, q_end_v, zeros, zeros
    )
    plan = HitTrajectory(
        t_start_s=contact_start - float(speedup_s),
        t_hit_s=t_hit,
        t_end_s=contact_end + float(slowdown_s),
        contact_start_s=contact_start,
        contact_end_s=contact_end,
        q_start=q_start_v.copy(),
        q_hit=q_hit_v.copy(),
        qd_hit=qd_hit_v.copy(),
        q_end=q_end_v.copy(),
        speedup_coefficients=speedup,
        slowdown_coefficients=slowdown,
    )
    if limits is not None:
        _check_limits(plan, limits)
    return plan
