"""Inverse ballistics model: from the contact point and the aim to the outgoing ball velocity.

The paper (section 2) determines the desired outgoing flight from the landing position of the
ball and the task goal (apex height z, next landing x, y) with the same drag-free equations as
forward ballistics:

    x(t) = x_c + vx t,    y(t) = y_c + vy t,    z(t) = z_c + vz t - g t^2 / 2.

All quantities are in paddle coordinates (see :mod:`juggler.geometry`): metres, seconds, z up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from juggler.geometry import BALL_DIAMETER_M, GRAVITY_MPS2
from juggler.validation import finite_vector

__all__ = ["InverseBallistics", "OutgoingFlight"]


@dataclass(frozen=True, eq=False, slots=True)
class OutgoingFlight:
    """The desired drag-free flight after the hit.

    Attributes
    ----------
    velocity_mps : numpy.ndarray
        Ball velocity just after contact, shape (3,) (m/s).
    flight_time_s : float
        Time from contact until the ball centre comes down to the landing height (s).
    apex_time_s : float
        Time from contact until the apex (s).
    """

    velocity_mps: np.ndarray
    flight_time_s: float
    apex_time_s: float


class InverseBallistics:
    """Outgoing velocity that sends the ball to the aimed apex height and landing point.

    Parameters
    ----------
    gravity_mps2 : float, keyword-only
        Gravitational acceleration assumed by the model (m/s^2, > 0, acting along -z).
    landing_height_m : float, keyword-only
        Height of the ball centre when it next lands on the level paddle, i.e. one ball radius
        above the paddle surface (m); the same plane as forward ballistics' contact height.
    """

    def __init__(
        self, *, gravity_mps2: float = GRAVITY_MPS2, landing_height_m: float = 0.5 * BALL_DIAMETER_M
    ) -> None:
        if not (np.isfinite(gravity_mps2) and gravity_mps2 > 0.0):
            raise ValueError(
                f"The 'gravity_mps2' parameter must be a finite number > 0. Got {gravity_mps2!r}."
            )
        if not np.isfinite(landing_height_m):
            raise ValueError(
                f"The 'landing_height_m' parameter must be finite. Got {landing_height_m!r}."
            )
        self.gravity_mps2 = float(gravity_mps2)
        self.landing_height_m = float(landing_height_m)

    def __repr__(self) -> str:
        return (
            f"InverseBallistics(gravity_mps2={self.gravity_mps2!r}, "
            f"landing_height_m={self.landing_height_m!r})"
        )

    def outgoing_velocity(self, contact_position_m: ArrayLike, aim: ArrayLike) -> OutgoingFlight:
        """Outgoing velocity from the contact point to the aim.

        With ``z_c`` the ball centre height at contact, ``z_a`` the apex height and ``z_l`` the
        landing height:

            vz = sqrt(2 g (z_a - z_c))
            T  = vz / g + sqrt(2 (z_a - z_l) / g)        (rise, then fall to the landing plane)
            vx = (x_land - x_c) / T,   vy = (y_land - y_c) / T

        Parameters
        ----------
        contact_position_m : array_like, shape (3,)
            Ball centre at contact (m). Its z may differ from the landing height because the
            paddle can be raised or tilted at contact.
        aim : array_like, shape (3,)
            ``(x_land, y_land, apex_z)``: next landing point of the ball centre and the height
            of the ball centre at the apex (m).

        Returns
        -------
        OutgoingFlight

        Raises
        ------
        ValueError
            If a shape is wrong, a value is not finite, or the apex is not above both the
            contact height and the landing height.
        """
        c = finite_vector("contact_position_m", contact_position_m, 3)
        a = finite_vector("aim", aim, 3)
        x_c, y_c, z_c = float(c[0]), float(c[1]), float(c[2])
        x_land, y_land, apex_z = float(a[0]), float(a[1]), float(a[2])
        if not apex_z > z_c:
            raise ValueError(
                f"the aimed apex height must be above the contact height {z_c!r} m, "
                f"got apex_z={apex_z!r} m."
            )
        if not apex_z > self.landing_height_m:
            raise ValueError(
                f"the aimed apex height must be above the landing height "
                f"{self.landing_height_m!r} m, got apex_z={apex_z!r} m."
            )
        g = self.gravity_mps2
        vz = float(np.sqrt(2.0 * g * (apex_z - z_c)))
        t_apex = vz / g
        t_flight = t_apex + float(np.sqrt(2.0 * (apex_z - self.landing_height_m) / g))
        velocity = np.array([(x_land - x_c) / t_flight, (y_land - y_c) / t_flight, vz])
        return OutgoingFlight(velocity_mps=velocity, flight_time_s=t_flight, apex_time_s=t_apex)
