"""The robot's nominal kinematics against MuJoCo's arm in the ideal world.

The ideal world realises the nominal geometry (link length 0.75 m, exact joint zeros), so the
robot's closed-form paddle pose and joint-3 rate must agree with MuJoCo's kinematic tree to
rounding. Joint order in ``lab.data.qpos[lab.physics.arm_qpos]``: joint1 (yaw, held at 0), joint2
(roll), joint3 (pitch).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from juggler.robot.kinematics import Kinematics
from juggler.world.lab import Lab

# (q2, q3) in rad: level, each joint alone, both, and near the planner's limits (+-0.6).
POSES = [(0.0, 0.0), (0.2, 0.0), (0.0, -0.3), (0.33, 0.12), (-0.45, 0.5), (0.59, -0.59)]
# Paddle-surface points in paddle-body coordinates (x, y on the top surface).
SURFACE_POINTS = [(0.0, 0.0), (0.1, -0.05), (-0.2, 0.2), (0.15, 0.22)]


@pytest.fixture(scope="module")
def kinematics() -> Kinematics:
    return Kinematics()


def _pose_arm(lab: Lab, q2: float, q3: float, q3_rate: float = 0.0) -> None:
    lab.reset(0)
    lab.data.qpos[lab.physics.arm_qpos] = (0.0, q2, q3)
    lab.data.qvel[lab.physics.arm_dof] = (0.0, 0.0, q3_rate)
    mujoco.mj_forward(lab.model, lab.data)


def test_kinematics_joint_angles_paddle_pose_round_trip(kinematics: Kinematics) -> None:
    """normal -> joint_angles -> paddle_pose's normal gives the normal back to 1e-12, for 500
    pseudo-random unit normals in the upper hemisphere (n_z >= 0.2) and the axes' edge cases."""
    rng = np.random.default_rng(3)
    normals = rng.normal(size=(2000, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals = normals[normals[:, 2] >= 0.2][:500]
    edge = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, -0.6, 0.8], [-0.36, 0.48, 0.8]])
    for n in np.vstack([normals, edge]):
        q2, q3 = kinematics.joint_angles(n)
        _, rotation = kinematics.paddle_pose(q2, q3)
        np.testing.assert_allclose(rotation[:, 2], n, rtol=0, atol=1e-12)
        # And back: the angles of the pose's normal are the same angles.
        assert kinematics.joint_angles(rotation[:, 2]) == pytest.approx((q2, q3), abs=1e-12)


def test_kinematics_paddle_pose_is_a_rotation_with_centre_on_the_arc(
        kinematics: Kinematics) -> None:
    """The pose is a proper rotation and the centre stays at the link length from the
    joint-3 axis, in the y-z plane (joint 2 rolls about the link, not moving the centre)."""
    for q2, q3 in POSES:
        centre, rotation = kinematics.paddle_pose(q2, q3)
        np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-14)
        assert np.linalg.det(rotation) == pytest.approx(1.0, abs=1e-14)
        assert np.linalg.norm(centre - kinematics.axis_point_m) == pytest.approx(0.75, abs=1e-14)
        assert centre[0] == 0.0


@pytest.mark.parametrize(("q2", "q3"), POSES)
def test_kinematics_paddle_pose_matches_mujoco(lab: Lab, kinematics: Kinematics, q2: float,
                                               q3: float) -> None:
    """Nominal paddle centre and orientation equal MuJoCo's paddle body to 1e-9."""
    _pose_arm(lab, q2, q3)
    true_centre, true_rotation = lab.truth.paddle_pose()
    centre, rotation = kinematics.paddle_pose(q2, q3)
    np.testing.assert_allclose(centre, true_centre, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rotation, true_rotation, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rotation[:, 2], lab.truth.paddle_normal(), rtol=0, atol=1e-9)


def _point_velocity(lab: Lab, point_m: np.ndarray) -> np.ndarray:
    """MuJoCo's velocity of a point fixed to the paddle body, v = v_o + w x (p - o).

    ``mjOBJ_XBODY`` gives the twist at the body frame's origin ``o = xpos``; ``mjOBJ_BODY``
    would give it at the body's centre of mass ``xipos`` (15 mm below the surface here).
    """
    twist = np.empty(6)
    body = lab.physics.paddle_body
    mujoco.mj_objectVelocity(lab.model, lab.data, mujoco.mjtObj.mjOBJ_XBODY, body, twist, 0)
    return twist[3:] + np.cross(twist[:3], point_m - lab.data.xpos[body])


@pytest.mark.parametrize(("q2", "q3"), POSES)
@pytest.mark.parametrize("normal_speed_mps", [0.3, 1.2, -0.5])
def test_kinematics_joint3_rate_gives_normal_speed_in_mujoco(
        lab: Lab, kinematics: Kinematics, q2: float, q3: float, normal_speed_mps: float) -> None:
    """With joint 3 turning at ``joint3_rate(p, n, s)``, MuJoCo's paddle point p moves along
    the normal at s (1e-9 m/s), and its whole velocity is the model's surface_velocity."""
    centre, rotation = kinematics.paddle_pose(q2, q3)
    normal = rotation[:, 2]
    for u, w in SURFACE_POINTS:
        point = centre + rotation @ np.array([u, w, 0.0])
        rate = kinematics.joint3_rate(point, normal, normal_speed_mps)
        _pose_arm(lab, q2, q3, rate)
        velocity = _point_velocity(lab, point)
        assert velocity @ lab.truth.paddle_normal() == pytest.approx(normal_speed_mps, abs=1e-9)
        np.testing.assert_allclose(velocity, kinematics.surface_velocity(point, rate),
                                   rtol=0, atol=1e-9)


def test_kinematics_joint3_rate_matches_finite_difference(lab: Lab,
                                                          kinematics: Kinematics) -> None:
    """Independent of mj_objectVelocity: move joint 3 by +-h in MuJoCo and difference the
    paddle point; along the normal, rate x dp/dq3 equals the requested speed (1e-7 m/s)."""
    q2, q3, speed = 0.33, 0.12, 0.8
    centre, rotation = kinematics.paddle_pose(q2, q3)
    point_local = np.array([0.1, -0.05, 0.0])
    point = centre + rotation @ point_local
    rate = kinematics.joint3_rate(point, rotation[:, 2], speed)
    h = 1e-6
    moved = []
    for dq in (h, -h):
        _pose_arm(lab, q2, q3 + dq)
        xmat = lab.data.xmat[lab.physics.paddle_body].reshape(3, 3)
        moved.append(lab.data.xpos[lab.physics.paddle_body] + xmat @ point_local)
    dp_dq3 = (moved[0] - moved[1]) / (2 * h)
    assert rate * dp_dq3 @ rotation[:, 2] == pytest.approx(speed, abs=1e-7)


def test_kinematics_world_truth_paddle_point_velocity_matches_model(
        lab: Lab, kinematics: Kinematics) -> None:
    """The lab's ground-truth paddle velocity under the ball (what ``Impact`` records) is the
    rigid-body velocity of that point: the model's ``surface_velocity`` (1e-9 m/s)."""
    for q2, q3 in POSES:
        _pose_arm(lab, q2, q3, 0.4)
        centre, rotation = kinematics.paddle_pose(q2, q3)
        ball = centre + rotation @ np.array([0.1, -0.05, 0.032])
        # The physics query the impact recorder uses for every Impact.
        recorded = lab.physics.paddle_point_velocity(ball)
        np.testing.assert_allclose(recorded, kinematics.surface_velocity(ball, 0.4),
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(recorded, _point_velocity(lab, ball), rtol=0, atol=1e-9)
