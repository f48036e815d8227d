"""Restitution model: the paddle normal and speed that turn the incoming ball into the outgoing one.

The paper (section 2, after Beer and Johnston 1977) assumes that the angle of incidence equals
the angle of reflection, so the paddle normal bisects the incoming and outgoing directions, and
obtains the paddle speed from an estimated coefficient of restitution ``e``.

Impact law assumed by this model (frictionless, no spin, paddle moving with velocity ``u``):
the component of the ball's velocity relative to the paddle along the normal ``n`` reverses and
is scaled by ``e``; the tangential component is unchanged,

    v_rel = v_in - u,    v_out = u + v_rel - (1 + e) (v_rel . n) n.

Under this law the tangential velocity is conserved, so the bisector normal reproduces the
desired outgoing velocity exactly only when ``|v_in| = |v_out|``; otherwise the outgoing
tangential velocity is off by ``(|v_in| / |v_out| - 1)`` times the desired one. That is one of
the deliberate imperfections of the paper's models that task-level learning corrects.

All quantities are in paddle coordinates (see :mod:`juggler.geometry`): m/s, z up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from juggler import geometry
from juggler.validation import finite_vector

__all__ = ["PaddleMotion", "RestitutionModel"]


@dataclass(frozen=True, eq=False, slots=True)
class PaddleMotion:
    """Paddle orientation and speed at contact.

    Attributes
    ----------
    normal : numpy.ndarray
        Unit paddle normal, shape (3,), with a positive z component.
    normal_speed_mps : float
        Paddle speed along ``normal`` at contact (m/s); positive moves the paddle up into the
        ball. The paddle velocity is ``normal_speed_mps * normal``.
    """

    normal: np.ndarray
    normal_speed_mps: float

    @property
    def velocity_mps(self) -> np.ndarray:
        """Paddle velocity ``s n``, shape (3,) (m/s)."""
        return self.normal_speed_mps * self.normal


def _vector3(value: ArrayLike, name: str) -> np.ndarray:
    """``value`` as a finite float array of shape (3,), or a ValueError naming ``name``."""
    return finite_vector(name, value, 3)


def _norm3(v: np.ndarray) -> float:
    # Plain arithmetic: np.linalg.norm costs several microseconds of overhead per call.
    return float(np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))


class RestitutionModel:
    """Frictionless impact with a coefficient of restitution, and its inverse by bisection.

    Parameters
    ----------
    coefficient : float, keyword-only
        Estimated coefficient of restitution ``e`` of ball on paddle, ``0 < e <= 1``.
    """

    def __init__(self, *, coefficient: float = geometry.RESTITUTION) -> None:
        if not (np.isfinite(coefficient) and 0.0 < coefficient <= 1.0):
            raise ValueError(
                f"The 'coefficient' parameter must be in (0, 1]. Got {coefficient!r} instead."
            )
        self.coefficient = float(coefficient)

    def __repr__(self) -> str:
        return f"RestitutionModel(coefficient={self.coefficient!r})"

    def paddle_motion(
        self, incoming_velocity_mps: ArrayLike, outgoing_velocity_mps: ArrayLike
    ) -> PaddleMotion:
        """Paddle normal and normal speed that reflect ``v_in`` into ``v_out``.

        The normal bisects the reversed incoming direction and the outgoing direction (angle
        of incidence = angle of reflection); the speed makes the normal component obey the
        restitution law ``v_out.n - s = -e (v_in.n - s)``:

            n = normalize(v_out / |v_out| - v_in / |v_in|)
            s = (v_out.n + e v_in.n) / (1 + e)

        Parameters
        ----------
        incoming_velocity_mps : array_like, shape (3,)
            Ball velocity just before contact (m/s); must be moving down (z < 0).
        outgoing_velocity_mps : array_like, shape (3,)
            Desired ball velocity just after contact (m/s); must be moving up (z > 0).

        Returns
        -------
        PaddleMotion

        Raises
        ------
        ValueError
            If a shape is wrong, a value is not finite, the incoming ball is not moving down or
            the outgoing ball is not moving up (which includes zero vectors).
        """
        v_in = _vector3(incoming_velocity_mps, "incoming_velocity_mps")
        v_out = _vector3(outgoing_velocity_mps, "outgoing_velocity_mps")
        # Both checks exclude zero vectors, and together guarantee n_z > 0 (both unit vectors
        # in the bisector then have positive z), so n is well defined and points up.
        if not v_in[2] < 0.0:
            raise ValueError(
                f"incoming_velocity_mps must be moving down (z < 0), got {v_in.tolist()}."
            )
        if not v_out[2] > 0.0:
            raise ValueError(
                f"outgoing_velocity_mps must be moving up (z > 0), got {v_out.tolist()}."
            )
        bisector = v_out / _norm3(v_out) - v_in / _norm3(v_in)
        normal = bisector / _norm3(bisector)
        e = self.coefficient
        v_in_n = float(normal @ v_in)
        v_out_n = float(normal @ v_out)
        speed = (v_out_n + e * v_in_n) / (1.0 + e)
        return PaddleMotion(normal=normal, normal_speed_mps=speed)

    def outgoing_velocity(
        self,
        incoming_velocity_mps: ArrayLike,
        normal: ArrayLike,
        paddle_velocity_mps: ArrayLike,
    ) -> np.ndarray:
        """Ball velocity after the impact, by the model's frictionless restitution law.

            v_rel = v_in - u,    v_out = u + v_rel - (1 + e) (v_rel . n) n

        Parameters
        ----------
        incoming_velocity_mps : array_like, shape (3,)
            Ball velocity just before contact (m/s).
        normal : array_like, shape (3,)
            Paddle normal; normalised here, so any non-zero length is accepted.
        paddle_velocity_mps : float or array_like, shape (3,)
            Paddle velocity ``u`` at the contact point (m/s). A scalar is taken as the speed
            along ``normal`` (as in :class:`PaddleMotion`), i.e. ``u = s n``.

        Returns
        -------
        numpy.ndarray
            Ball velocity just after contact, shape (3,) (m/s).

        Raises
        ------
        ValueError
            If a shape is wrong, a value is not finite, the normal is zero, or the ball is not
            approaching the paddle (``v_rel . n >= 0``: there is no impact).
        """
        v_in = _vector3(incoming_velocity_mps, "incoming_velocity_mps")
        n = _vector3(normal, "normal")
        length = _norm3(n)
        if length == 0.0:
            raise ValueError("normal must be a non-zero vector, got [0.0, 0.0, 0.0].")
        n = n / length
        u_arr = np.asarray(paddle_velocity_mps, dtype=float)
        if u_arr.ndim == 0:
            if not np.isfinite(u_arr):
                raise ValueError(f"paddle_velocity_mps must be finite, got {float(u_arr)!r}.")
            u = float(u_arr) * n
        else:
            u = _vector3(u_arr, "paddle_velocity_mps")
        v_rel = v_in - u
        v_rel_n = float(v_rel @ n)
        if not v_rel_n < 0.0:
            raise ValueError(
                f"the ball must approach the paddle (relative normal velocity < 0), "
                f"got {v_rel_n!r} m/s."
            )
        return u + v_rel - (1.0 + self.coefficient) * v_rel_n * n
