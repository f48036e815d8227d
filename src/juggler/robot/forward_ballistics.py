"""Forward ballistics model: from the track of an incoming flight to where the ball lands.

The paper (section 2) fits the drag-free flight

    x(t) = x_i + vx t,    y(t) = y_i + vy t,    z(t) = z_i + vz t - g t^2 / 2

to the ball positions seen by vision: a parabolic least-squares fit in z (with g known) gives the
landing time where the ball crosses the contact plane, and linear least-squares fits in x and y
give the landing (x, y). The model is deliberately simple: no drag, no spin, known gravity.

All quantities are in paddle coordinates (see :mod:`juggler.geometry`): metres, seconds, z up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from juggler.geometry import BALL_DIAMETER_M, GRAVITY_MPS2

__all__ = ["BallisticFit", "ForwardBallistics", "Landing"]


# eq=False: the generated __eq__/__hash__ would compare numpy arrays elementwise and fail;
# slots=True: cheaper attribute access and construction in the 30 Hz loop.
@dataclass(frozen=True, eq=False, slots=True)
class BallisticFit:
    """A drag-free flight fitted to a ball track.

    The flight is ``p(t) = p0 + v0 (t - t_ref) - (g / 2) (t - t_ref)^2 e_z``.

    Attributes
    ----------
    t_ref_s : float
        Reference time of the fit (s); the mean of the sample times, which makes the two
        least-squares unknowns of every axis uncorrelated.
    position_m : numpy.ndarray
        Position ``p0`` at ``t_ref_s``, shape (3,) (m).
    velocity_mps : numpy.ndarray
        Velocity ``v0`` at ``t_ref_s``, shape (3,) (m/s).
    gravity_mps2 : float
        The gravitational acceleration ``g`` assumed by the fit (m/s^2, acting along -z).
    residual_rms_m : float
        Root mean square over the samples of the 3-D residual distance (m).
    n_samples : int
        Number of samples the fit used.
    """

    t_ref_s: float
    position_m: np.ndarray
    velocity_mps: np.ndarray
    gravity_mps2: float
    residual_rms_m: float
    n_samples: int

    def position_at(self, t_s: ArrayLike) -> np.ndarray:
        """Position on the fitted flight, ``p0 + v0 tau - (g/2) tau^2 e_z``, ``tau = t - t_ref``.

        Parameters
        ----------
        t_s : float or array_like, shape (N,)
            Time(s) (s).

        Returns
        -------
        numpy.ndarray
            Shape (3,) for a scalar time, (N, 3) for N times (m).
        """
        if isinstance(t_s, float):  # the 30 Hz loop's case, without numpy's broadcasting
            tau = t_s - self.t_ref_s
            p = self.position_m + self.velocity_mps * tau
            p[2] -= 0.5 * self.gravity_mps2 * tau * tau
            return p
        tau = np.asarray(t_s, dtype=float) - self.t_ref_s
        p = self.position_m + self.velocity_mps * tau[..., None]
        p[..., 2] -= 0.5 * self.gravity_mps2 * tau * tau
        return p

    def velocity_at(self, t_s: ArrayLike) -> np.ndarray:
        """Velocity on the fitted flight, ``v0 - g tau e_z`` with ``tau = t - t_ref``.

        Parameters
        ----------
        t_s : float or array_like, shape (N,)
            Time(s) (s).

        Returns
        -------
        numpy.ndarray
            Shape (3,) for a scalar time, (N, 3) for N times (m/s).
        """
        if isinstance(t_s, float):  # the 30 Hz loop's case, without numpy's broadcasting
            v = self.velocity_mps.copy()
            v[2] -= self.gravity_mps2 * (t_s - self.t_ref_s)
            return v
        tau = np.asarray(t_s, dtype=float) - self.t_ref_s
        v = np.broadcast_to(self.velocity_mps, (*tau.shape, 3)).copy()
        v[..., 2] -= self.gravity_mps2 * tau
        return v

    def apex_time_s(self) -> float:
        """Time of the apex, where ``vz = 0``: ``t_ref + vz0 / g`` (s).

        It may lie before the track (a ball already falling) or after it (a ball still rising).
        """
        return self.t_ref_s + float(self.velocity_mps[2]) / self.gravity_mps2

    def apex_height_m(self) -> float:
        """Maximum height of the parabola, ``z0 + vz0^2 / (2 g)`` (m)."""
        vz = float(self.velocity_mps[2])
        return float(self.position_m[2]) + vz * vz / (2.0 * self.gravity_mps2)

    def descending_crossing_time_s(self, height_m: float) -> float | None:
        """Time at which the falling ball passes ``z = height_m`` (the later root of ``z(t) = h``).

        Solves ``(g/2) tau^2 - vz0 tau + (h - z0) = 0`` for
        ``tau = (vz0 + sqrt(vz0^2 + 2 g (z0 - h))) / g``.

        Parameters
        ----------
        height_m : float
            Height of the crossing (m).

        Returns
        -------
        float or None
            The crossing time (s), or None when the apex is below ``height_m``.
        """
        vz = float(self.velocity_mps[2])
        g = self.gravity_mps2
        discriminant = vz * vz + 2.0 * g * (float(self.position_m[2]) - height_m)
        if discriminant < 0.0:
            return None
        # math.sqrt: a float, and correctly rounded as numpy's is.
        return self.t_ref_s + (vz + math.sqrt(discriminant)) / g


@dataclass(frozen=True, eq=False, slots=True)
class Landing:
    """Predicted state of the ball when its centre comes down to the contact plane.

    Attributes
    ----------
    time_s : float
        Landing time (s), on the clock of the track.
    position_m : numpy.ndarray
        Ball centre at landing, shape (3,) (m); its z is the contact height.
    velocity_mps : numpy.ndarray
        Incoming ball velocity at landing, shape (3,) (m/s); its z is negative.
    """

    time_s: float
    position_m: np.ndarray
    velocity_mps: np.ndarray


class ForwardBallistics:
    """Least-squares drag-free fit of a ball track and its landing prediction.

    Parameters
    ----------
    gravity_mps2 : float, keyword-only
        Gravitational acceleration assumed by the model (m/s^2, > 0, acting along -z).
    contact_height_m : float, keyword-only
        Height of the ball centre when it touches the paddle in its zero pose (level,
        q2 = q3 = 0), i.e. the ball radius above the paddle surface (m). The paper's ``z = 0``
        plane is the paddle surface; the ball centre, which vision sees, touches it one radius
        higher.
    min_samples : int, keyword-only
        Smallest track the model will fit (>= 2; three or more give a residual).
    """

    def __init__(
        self,
        *,
        gravity_mps2: float = GRAVITY_MPS2,
        contact_height_m: float = 0.5 * BALL_DIAMETER_M,
        min_samples: int = 3,
    ) -> None:
        if not (np.isfinite(gravity_mps2) and gravity_mps2 > 0.0):
            raise ValueError(
                f"The 'gravity_mps2' parameter must be a finite number > 0. Got {gravity_mps2!r}."
            )
        if not np.isfinite(contact_height_m):
            raise ValueError(
                f"The 'contact_height_m' parameter must be finite. Got {contact_height_m!r}."
            )
        if isinstance(min_samples, bool) or not isinstance(min_samples, int | np.integer):
            raise ValueError(
                f"The 'min_samples' parameter must be an integer >= 2. Got {min_samples!r}."
            )
        if min_samples < 2:
            raise ValueError(
                f"The 'min_samples' parameter must be an integer >= 2. Got {min_samples!r}."
            )
        self.gravity_mps2 = float(gravity_mps2)
        self.contact_height_m = float(contact_height_m)
        self.min_samples = int(min_samples)

    def __repr__(self) -> str:
        return (
            f"ForwardBallistics(gravity_mps2={self.gravity_mps2!r}, "
            f"contact_height_m={self.contact_height_m!r}, min_samples={self.min_samples!r})"
        )

    def fit(self, times_s: ArrayLike, positions_m: ArrayLike) -> BallisticFit:
        """Fit the drag-free flight to a track by linear least squares.

        With ``tau = t - t_ref`` and ``t_ref = mean(t)``, moving the known gravity term to the
        left makes every axis linear in ``(p0, v0)``:

            x = x0 + vx tau,   y = y0 + vy tau,   z + (g/2) tau^2 = z0 + vz tau.

        Because ``sum(tau) = 0`` the normal equations decouple into the closed form
        ``p0 = mean(l)``, ``v0 = sum(tau l) / sum(tau^2)``, with ``l`` each axis's left-hand
        side above (``x``, ``y`` and ``z + (g/2) tau^2``), solved for all three axes at once.

        Parameters
        ----------
        times_s : array_like, shape (N,)
            Sample times (s), finite, not all equal.
        positions_m : array_like, shape (N, 3)
            Ball centre positions in paddle coordinates (m), finite.

        Returns
        -------
        BallisticFit

        Raises
        ------
        ValueError
            If the shapes disagree, N < ``min_samples``, a value is not finite, or all sample
            times are equal.
        """
        t = np.asarray(times_s, dtype=float)
        p = np.asarray(positions_m, dtype=float)
        if t.ndim != 1:
            raise ValueError(f"times_s must be 1-D with shape (N,), got shape {t.shape}.")
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"positions_m must have shape (N, 3), got shape {p.shape}.")
        if p.shape[0] != t.shape[0]:
            raise ValueError(
                f"times_s and positions_m must have the same number of samples, "
                f"got {t.shape[0]} and {p.shape[0]}."
            )
        n = t.shape[0]
        if n < self.min_samples:
            raise ValueError(
                f"a ballistic fit needs at least min_samples={self.min_samples} samples, got {n}."
            )
        if not np.isfinite(t).all():
            raise ValueError("times_s must be finite, got NaN or infinity.")
        if not np.isfinite(p).all():
            raise ValueError("positions_m must be finite, got NaN or infinity.")

        t_ref = float(t.mean())
        tau = t - t_ref
        sum_tau2 = float(tau @ tau)
        if sum_tau2 <= 0.0:
            raise ValueError(
                f"times_s must contain at least two distinct times, got all equal to {t[0]!r}."
            )
        half_g = 0.5 * self.gravity_mps2
        # Left-hand side with the known gravity term removed from z: linear in (p0, v0).
        lhs = p.copy()
        lhs[:, 2] += half_g * tau * tau
        p0 = lhs.mean(axis=0)
        v0 = (tau @ lhs) / sum_tau2
        residual = lhs - p0 - tau[:, None] * v0
        residual_rms = float(np.sqrt(np.einsum("ij,ij->", residual, residual) / n))
        return BallisticFit(
            t_ref_s=t_ref,
            position_m=p0,
            velocity_mps=v0,
            gravity_mps2=self.gravity_mps2,
            residual_rms_m=residual_rms,
            n_samples=n,
        )

    def predict_landing(self, fit: BallisticFit) -> Landing | None:
        """Where and when the falling ball centre crosses ``z = contact_height_m``.

        The landing x and y come from the linear fits, z is the contact height, and the
        landing velocity is the fitted incoming velocity at that time. The crossing may lie
        in the past of the track (a ball already below the plane); it is still returned, the
        caller decides whether it is too late to act.

        Parameters
        ----------
        fit : BallisticFit
            A fit, typically from :meth:`fit`. Its own gravity is used.

        Returns
        -------
        Landing or None
            None when the fitted parabola never reaches the contact height.
        """
        t_land = fit.descending_crossing_time_s(self.contact_height_m)
        if t_land is None:
            return None
        position = fit.position_at(t_land)
        # Set z exactly: the root makes it equal up to rounding, the caller relies on the plane.
        position[2] = self.contact_height_m
        return Landing(time_s=t_land, position_m=position, velocity_mps=fit.velocity_at(t_land))

    def landing_from_track(self, times_s: ArrayLike, positions_m: ArrayLike) -> Landing | None:
        """Fit a track and predict its landing; :meth:`fit` followed by :meth:`predict_landing`.

        Parameters
        ----------
        times_s : array_like, shape (N,)
            Sample times (s).
        positions_m : array_like, shape (N, 3)
            Ball centre positions (m).

        Returns
        -------
        Landing or None
            None when the fitted parabola never reaches the contact height.
        """
        return self.predict_landing(self.fit(times_s, positions_m))
