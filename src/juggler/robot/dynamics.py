"""Dynamics and feedback: simplified feed-forward torques plus position-velocity feedback.

The paper's simplified dynamics model computes feed-forward torques from the acceleration
profiles; here with the nominal (diagonal) joint inertias and, beyond the paper (which names
only the accelerations), the nominal gravity torque of the pitch joint, which a servo would
otherwise hold with a steady position error:

    tau_ff,i = I_i q''_ref,i  (+ G3 cos q3_ref for joint 3)

Coupling, friction and the true masses are left out on purpose, and so is the gravity torque
of the link's centre of mass below the pitch axis (``m g d sin q3`` with ``m g d`` ~3.5 N m,
about 2 N m at the joint's limits of +-0.6 rad, against ``G3`` = 24 N m). The position-velocity
feedback ``kp (q_ref - q) + kv (q'_ref - q')`` runs in the joint servos each tick; the robot
sends them ``(q_ref, q'_ref, tau_ff)`` (``juggler.interface.ServoSchedule``).
"""

from __future__ import annotations

import numpy as np

from juggler.interface import ServoSchedule
from juggler.robot.config import RobotConfig


class FeedforwardDynamics:
    """Feed-forward torques (N m) from reference accelerations, nominal model."""

    def __init__(self, config: RobotConfig) -> None:
        self.inertia_kgm2 = np.asarray(config.joint_inertia_kgm2, dtype=float)
        self.gravity3_nm = config.joint3_gravity_torque_nm

    def torques(self, q: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """tau_ff (..., 3) for reference positions and accelerations (..., 3)."""
        tau = np.asarray(qdd) * self.inertia_kgm2
        tau[..., 2] += self.gravity3_nm * np.cos(np.asarray(q)[..., 2])
        return tau

    def schedule(self, start_tick: int, q: np.ndarray, qd: np.ndarray,
                 qdd: np.ndarray) -> ServoSchedule:
        """Servo references for consecutive ticks from sampled joint trajectories."""
        return ServoSchedule(start_tick=start_tick, positions_rad=np.asarray(q),
                             velocities_radps=np.asarray(qd), torques_nm=self.torques(q, qdd))

    def hold(self, start_tick: int, pose: np.ndarray) -> ServoSchedule:
        """Hold a pose at rest."""
        q = np.asarray(pose, dtype=float)[None, :]
        return self.schedule(start_tick, q, np.zeros_like(q), np.zeros_like(q))
