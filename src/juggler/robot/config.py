"""The robot's own configuration: the lab's nominal design values and its planning choices.

Nothing here is read from the world: these are the numbers on the design drawings and the
calibration sheet the robot was programmed with. The ideal world realises them exactly;
``lab1989`` does not, and task-level learning exists to make up for the difference.
"""

from __future__ import annotations

from dataclasses import dataclass

from juggler import geometry


@dataclass(frozen=True)
class RobotConfig:
    """Nominal models and planning parameters (units in the names)."""

    link_length_m: float = geometry.LINK_LENGTH_M
    ball_radius_m: float = 0.5 * geometry.BALL_DIAMETER_M
    restitution_estimate: float = geometry.RESTITUTION
    paddle_half_size_m: float = 0.5 * geometry.PADDLE_SIZE_M
    # Vision: the nominal orthographic cameras.
    camera_resolution_px: int = geometry.CAMERA_RESOLUTION_PX
    camera_field_of_view_m: float = geometry.CAMERA_FIELD_OF_VIEW_M
    # Dynamics: nominal joint inertias (link, paddle, rotor; kg m^2) and the gravity torque of
    # joint 3 with the link level (N m), from the design.
    joint_inertia_kgm2: tuple[float, float, float] = (1.80, 0.0415, 3.29)
    joint3_gravity_torque_nm: float = 24.13
    # Trajectory: the three phases of a hit (s) and the pose the arm waits in (rad).
    speedup_s: float = 0.20
    contact_s: float = 0.04
    slowdown_s: float = 0.20
    ready_pose_rad: tuple[float, float, float] = (0.0, 0.0, -0.08)
    joint_velocity_limit_radps: float = 8.0
    # Per joint: what each direct-drive motor can give with margin. Joint 3 lifts the whole
    # link: (250 N m - 24 N m gravity) / 3.29 kg m^2 = 69 rad/s^2 at its rated torque, less a
    # margin for friction and the feedback's share; joints 1 and 2 are far from theirs.
    joint_acceleration_limit_radps2: tuple[float, float, float] = (250.0, 250.0, 65.0)
    joint2_range_rad: tuple[float, float] = (-0.6, 0.6)
    joint3_range_rad: tuple[float, float] = (-0.6, 0.6)
    # Planning: commit to a hit this long before the predicted contact (s), using at least
    # this many observations of the flight.
    planning_margin_s: float = 0.03
    min_observations: int = 4
    # Observations this soon after a planned hit still show the ball on the paddle (s).
    post_hit_guard_s: float = 0.03
