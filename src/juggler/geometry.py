"""Paddle coordinates and the nominal arm geometry shared by the world and the robot.

Paddle coordinates (metres): origin at the centre of the paddle's top surface when the arm is
at its zero pose (joint 2 = joint 3 = 0); x to the robot's right, y forward (away from the
arm's base), z up. Gravity points along -z.

Joint 3 pitches about a horizontal axis parallel to x through ``(0, -L3, 0)`` (in the plane of
the paddle's surface, ``L3`` behind the paddle centre). Joint 2 rolls the paddle about the link,
the line from that axis through the paddle centre. With joint angles ``q2`` (roll) and ``q3``
(pitch), both in radians:

    n(q2, q3) = Rx(q3) Ry(q2) e_z = (sin q2, -sin q3 cos q2, cos q3 cos q2)

so ``q2 > 0`` tilts the paddle normal towards +x and ``q3 > 0`` raises the paddle and tilts its
normal towards -y.
"""

from __future__ import annotations

import numpy as np

GRAVITY_MPS2 = 9.81
"""Standard gravity used by the robot's models (m/s^2)."""


def rot_x(angle_rad: float) -> np.ndarray:
    """Rotation matrix about +x by ``angle_rad``."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle_rad: float) -> np.ndarray:
    """Rotation matrix about +y by ``angle_rad``."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle_rad: float) -> np.ndarray:
    """Rotation matrix about +z by ``angle_rad``."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# The lab as designed: the values the robot's models assume and the ideal world realises.
# The world's parameters (``juggler.world.params``) default to these; ``lab1989`` departs from
# them. The robot reads only these, never the world's parameters.
LINK_LENGTH_M = 0.75
"""Nominal distance from the joint-3 axis to the paddle centre (m)."""
PADDLE_SIZE_M = 0.46
"""Side of the square paddle (m)."""
BALL_DIAMETER_M = 0.064
"""Nominal platform tennis ball diameter (m)."""
BALL_MASS_KG = 0.07
"""Nominal platform tennis ball mass (kg): a sponge-rubber ball weighs about 70 g. The paper's
models leave it out (they take the arm as infinitely heavy); only the sweet-spot learner's
recoil correction uses it."""
AIR_DENSITY_KGPM3 = 1.2
"""Air at sea level and about 20 degrees C (kg/m^3)."""
BALL_DRAG_COEFFICIENT = 0.55
"""Drag coefficient of a tennis ball at juggling speeds (Reynolds number ~2e4): published
wind-tunnel figures lie between 0.5 and 0.6; this is the robot's book value, not any world's."""
BALL_DRAG_PER_M = (AIR_DENSITY_KGPM3 * BALL_DRAG_COEFFICIENT * np.pi * (0.5 * BALL_DIAMETER_M) ** 2
                   / (2.0 * BALL_MASS_KG))
"""``k`` of the nominal ball's quadratic air drag, ``a = -k |v| v`` (1/m): ``k = rho Cd A / (2 m)``,
about 0.015 1/m, which takes ~1.5 % (15 mm) off a 1 m apex. The paper's models leave drag out;
the Newton learner's model chain can use it (``juggler.robot.sensitivity``)."""
RESTITUTION = 0.72
"""Nominal (estimated) coefficient of restitution of the ball on the paddle: the robot's book
value. The paper says only that the paddle speed "can be computed using an estimated
coefficient of restitution" and gives none; the worlds' balls are livelier (docs/DESIGN.md: about
0.75-0.8), which the learners must find."""
RELEASE_HEIGHT_M = 1.5
"""Height of the ball centre above the paddle when the solenoid releases it (m)."""
CAMERA_DISTANCE_M = 5.0
"""Distance of each camera from the paddle centre (m)."""
CAMERA_HEIGHT_M = 0.75
"""Height of each camera's optical axis above the paddle (m)."""
CAMERA_RESOLUTION_PX = 256
"""Side of each (square) camera image (px)."""
CAMERA_FIELD_OF_VIEW_M = 2.2
"""Vertical extent of each camera's view at the paddle centre (m)."""
CAMERA_FRAME_RATE_HZ = 30.0
"""Camera frame rate (Hz)."""


def camera_nominal_pose(camera: str) -> tuple[np.ndarray, np.ndarray]:
    """Nominal pose of a camera: centre (3,) and rotation ``R`` whose columns are the camera's
    image-right, image-down and optical (forward) axes in paddle coordinates (OpenCV style).

    Camera ``"x"`` sits at ``(0, +D, h)`` looking along -y and sees x and z; camera ``"y"``
    sits at ``(+D, 0, h)`` looking along -x and sees y and z.
    """
    d, h = CAMERA_DISTANCE_M, CAMERA_HEIGHT_M
    if camera == "x":
        centre = np.array([0.0, d, h])
        axes = [[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]]
    elif camera == "y":
        centre = np.array([d, 0.0, h])
        axes = [[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]]
    else:
        raise ValueError(f"camera must be 'x' or 'y', got {camera!r}")
    return centre, np.array(axes).T


CAMERAS = ("x", "y")
