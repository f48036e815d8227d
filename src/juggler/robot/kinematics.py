"""Kinematics: paddle normal and normal speed at the contact point <-> joint angles and rate.

Nominal geometry (``juggler.geometry``): joint 3 pitches about the x-parallel axis through
``A = (0, -L3, 0)``; joint 2 rolls the paddle about the link. With joint angles q2, q3 (rad):

    paddle centre   o(q3) = A + Rx(q3) (0, L3, 0)
    orientation     R(q2, q3) = Rx(q3) Ry(q2)
    normal          n = R e_z = (sin q2, -sin q3 cos q2, cos q3 cos q2)

Inverse: q2 = asin(n_x), q3 = atan2(-n_y, n_z). With joint 2 still at the hit, a paddle
point ``p`` moves with ``v = q3' e_x x (p - A)``, so a normal speed ``s`` needs

    q3' = s / ((e_x x (p - A)) . n)

Joint zeros are taken as exact and link lengths as nominal: that is this model's assumption.
"""

from __future__ import annotations

import math

import numpy as np

from juggler import geometry

E_X = np.array([1.0, 0.0, 0.0])


class Kinematics:
    """Nominal forward and inverse kinematics of joints 2 and 3 (joint 1 stays at zero)."""

    def __init__(self, *, link_length_m: float = geometry.LINK_LENGTH_M) -> None:
        if not 0.1 < link_length_m < 5.0:
            raise ValueError(f"link_length_m must be in (0.1, 5) m, got {link_length_m}")
        self.link_length_m = link_length_m
        self.axis_point_m = np.array([0.0, -link_length_m, 0.0])

    def paddle_pose(self, q2_rad: float, q3_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """Paddle centre (3,) and rotation matrix (3, 3) (columns: paddle x, y, normal)."""
        rx = geometry.rot_x(q3_rad)
        centre = self.axis_point_m + rx @ np.array([0.0, self.link_length_m, 0.0])
        return centre, rx @ geometry.rot_y(q2_rad)

    @staticmethod
    def joint_angles(normal: np.ndarray) -> tuple[float, float]:
        """(q2, q3) that point the paddle normal along ``normal`` (unit, n_z > 0)."""
        n = np.asarray(normal, dtype=float)
        return math.asin(float(np.clip(n[0], -1.0, 1.0))), math.atan2(-n[1], n[2])

    def joint3_lever_m(self, surface_point_m: np.ndarray, normal: np.ndarray) -> float:
        """Normal speed of the paddle point per unit joint-3 rate, ``(e_x x (p - A)) . n``
        (m/rad): the lever arm of joint 3 at that point, along the normal."""
        return float(np.cross(E_X, np.asarray(surface_point_m) - self.axis_point_m) @ normal)

    def joint3_rate(self, surface_point_m: np.ndarray, normal: np.ndarray,
                    normal_speed_mps: float) -> float:
        """Joint-3 rate (rad/s) that moves the paddle point along its normal at the speed."""
        lever = self.joint3_lever_m(surface_point_m, normal)
        if abs(lever) < 1e-6:
            raise ValueError("the contact point lies on the joint-3 axis: no normal speed")
        return normal_speed_mps / lever

    def surface_velocity(self, surface_point_m: np.ndarray, q3_rate_radps: float) -> np.ndarray:
        """Velocity (m/s) of a paddle point when only joint 3 moves."""
        return q3_rate_radps * np.cross(E_X, np.asarray(surface_point_m) - self.axis_point_m)
