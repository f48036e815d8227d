"""The robot's configuration: checked where it is built, and its dynamics numbers are the
design's (the ideal world realises the design, so its MuJoCo mass matrix is the reference)."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from juggler import geometry
from juggler.robot.config import RobotConfig
from juggler.world.lab import Lab


def _design_dynamics(lab: Lab) -> tuple[np.ndarray, float]:
    """Joint inertias (joints 1-3, kg m^2) and joint 3's gravity torque (N m) at the zero
    pose, from MuJoCo's mass matrix and bias forces of the ideal world."""
    physics = lab.physics
    model, data = physics.model, physics.data
    data.qpos[:] = 0.0
    data.qpos[physics.ball_qpos:physics.ball_qpos + 4] = (3.0, 3.0, 1.0, 1.0)  # out of reach
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    dof = [model.jnt_dofadr[model.joint(f"joint{i}").id] for i in (1, 2, 3)]
    return np.array([full[d, d] for d in dof]), float(data.qfrc_bias[dof[2]])


def test_robot_config_dynamics_are_the_design_rounded(lab: Lab) -> None:
    """The calibration sheet's inertias and gravity torque are the design's to three figures
    (measured: 1.8017, 0.04152, 3.2865 kg m^2 and 24.1326 N m)."""
    inertia, gravity = _design_dynamics(lab)
    config = RobotConfig()
    np.testing.assert_allclose(config.joint_inertia_kgm2, inertia, rtol=2e-3)
    assert config.joint3_gravity_torque_nm == pytest.approx(gravity, rel=2e-4)
    link_centre_m = 0.5 * (geometry.LINK_LENGTH_M - 0.5 * geometry.PADDLE_SIZE_M)
    assert gravity == pytest.approx(geometry.GRAVITY_MPS2 * (
        lab.params.arm.link_mass_kg * link_centre_m
        + lab.params.paddle.mass_kg * geometry.LINK_LENGTH_M), rel=1e-9)


def test_robot_config_servo_and_contact_are_the_designs(lab: Lab) -> None:
    """The drives' velocity gains are the design's, and the ball's contact lasts the half
    period of the design's contact spring, pi / sqrt(k) (to 1 %, the sheet's 5.7 ms)."""
    config = RobotConfig()
    assert config.joint_servo_kv_nms_per_rad == tuple(lab.params.arm.servo_kv_nms_per_rad)
    assert config.ball_contact_s == pytest.approx(
        np.pi / np.sqrt(lab.params.paddle.contact_stiffness), rel=0.01)


@pytest.mark.parametrize(("change", "message"), [
    (dict(joint_inertia_kgm2=(1.8, 0.04)), r"joint_inertia_kgm2 must be 3 finite"),
    (dict(joint_inertia_kgm2=(1.8, -0.04, 3.3)), r"joint_inertia_kgm2 must be positive"),
    (dict(joint_servo_kv_nms_per_rad=(150.0, -8.0, 200.0)),
     r"joint_servo_kv_nms_per_rad must be >= 0"),
    (dict(ball_contact_s=0.0), r"ball_contact_s"),
    (dict(speedup_s=0.0), r"speedup_s"),
    (dict(min_observations=2), r"min_observations"),
    (dict(restitution_estimate=1.5), r"restitution_estimate must be in \(0, 1\]"),
    (dict(joint3_range_rad=(0.6, -0.6)), r"low < high"),
    (dict(ready_pose_rad=(0.0, 0.0, -0.9)), r"joint 3 at -0.9 rad is outside"),
    (dict(ready_pose_rad=(0.0, float("nan"), 0.0)), r"not finite"),
])
def test_robot_config_checked_when_built(change: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        RobotConfig(**change)
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(RobotConfig(), **change)


def test_robot_config_defaults_are_plain_floats() -> None:
    config = RobotConfig()
    assert all(type(v) is float for v in config.joint_inertia_kgm2)
    assert all(type(v) is float for v in config.ready_pose_rad)
