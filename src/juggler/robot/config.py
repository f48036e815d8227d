"""The robot's own configuration: the lab's nominal design values and its planning choices.

Nothing here is read from the world: these are the numbers on the design drawings and the
calibration sheet the robot was programmed with. The ideal world realises them exactly;
``lab1989`` does not, and task-level learning exists to make up for the difference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from juggler import geometry
from juggler.validation import finite_vector, int_parameter, positive_float_parameter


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
    # Dynamics: nominal joint inertias (kg m^2, joints 1-3) and the gravity torque of joint 3
    # with the link level (N m), as the calibration sheet gives them: the design's rigid
    # bodies (link 6 kg over 0.52 m, 6 cm below the pitch axis; paddle 1.2 kg, 0.46 x 0.46 x
    # 0.03 m, 0.75 m out; rotor inertias 0.5, 0.02, 2.0 kg m^2) rounded to three figures.
    # In full: I1 = 1.8017, I2 = 0.04152, I3 = 3.2865, G3 = g (6 x 0.26 + 1.2 x 0.75) =
    # 24.1326 (MuJoCo's mass matrix and gravity of the ideal world, which realises the design;
    # tests/test_robot_config.py checks these against it).
    joint_inertia_kgm2: tuple[float, float, float] = (1.80, 0.0415, 3.29)
    joint3_gravity_torque_nm: float = 24.13
    # The drives' velocity gains as tuned (N m s/rad, joints 1-3), and how long the ball stays
    # on the paddle in a bounce as designed (s): the half period pi / sqrt(k) of the design's
    # contact, k = 3e5 1/s^2. Only the recoil under a heavy ball uses them
    # (juggler.robot.sensitivity).
    joint_servo_kv_nms_per_rad: tuple[float, float, float] = (150.0, 8.0, 200.0)
    ball_contact_s: float = 0.0057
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

    def __post_init__(self) -> None:
        """Check every field where the configuration is built (``RobotConfig(...)`` and
        ``dataclasses.replace``): positive lengths, times and limits, finite vectors, ranges
        with ``low < high`` and a ready pose inside them."""
        vectors = {"joint_inertia_kgm2": 3, "joint_servo_kv_nms_per_rad": 3, "ready_pose_rad": 3,
                   "joint_acceleration_limit_radps2": 3, "joint2_range_rad": 2,
                   "joint3_range_rad": 2}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in vectors:
                array = finite_vector(f"RobotConfig.{f.name}", value, vectors[f.name])
                object.__setattr__(self, f.name, tuple(float(v) for v in array))
            elif f.name in ("camera_resolution_px", "min_observations"):
                # 3 for the ballistic fit: g is known, so 2 samples fix it and 3 leave a residual.
                minimum = 3 if f.name == "min_observations" else 1
                object.__setattr__(self, f.name, int_parameter(f"RobotConfig.{f.name}", value,
                                                               minimum=minimum))
            elif f.name == "restitution_estimate":
                if not (isinstance(value, int | float) and 0.0 < value <= 1.0):
                    raise ValueError(f"RobotConfig.restitution_estimate must be in (0, 1]. "
                                     f"Got {value!r} instead.")
            else:
                object.__setattr__(self, f.name, positive_float_parameter(
                    f"RobotConfig.{f.name}", value))
        for name in ("joint_inertia_kgm2", "joint_acceleration_limit_radps2"):
            if min(getattr(self, name)) <= 0.0:
                raise ValueError(f"RobotConfig.{name} must be positive. "
                                 f"Got {getattr(self, name)!r} instead.")
        if min(self.joint_servo_kv_nms_per_rad) < 0.0:
            raise ValueError("RobotConfig.joint_servo_kv_nms_per_rad must be >= 0. "
                             f"Got {self.joint_servo_kv_nms_per_rad!r} instead.")
        for joint, name in ((2, "joint2_range_rad"), (3, "joint3_range_rad")):
            low, high = getattr(self, name)
            pose = self.ready_pose_rad[joint - 1]
            if not low < high:
                raise ValueError(f"RobotConfig.{name} must be (low, high) with low < high. "
                                 f"Got {(low, high)!r} instead.")
            if not low <= pose <= high:
                raise ValueError(f"RobotConfig.ready_pose_rad: joint {joint} at {pose!r} rad "
                                 f"is outside {name} {(low, high)!r}.")
        if not math.isfinite(self.joint3_gravity_torque_nm):
            raise ValueError("RobotConfig.joint3_gravity_torque_nm must be finite.")
