"""Simulator ground truth: for evaluation code only, never for the robot.

The robot package (``juggler.robot``) must not import this module; a test checks it. What the
robot knows it measures itself through :class:`juggler.interface.RobotPort`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from juggler.world.lab import Impact, Lab


class GroundTruth:
    """Read-only view of the lab's true state and its record of impacts."""

    def __init__(self, lab: Lab) -> None:
        self._lab = lab

    @property
    def time_s(self) -> float:
        return self._lab.time_s

    def ball_position_m(self) -> np.ndarray:
        return self._lab._ball_state()[0]

    def ball_velocity_mps(self) -> np.ndarray:
        return self._lab._ball_state()[1]

    def ball_angular_velocity_radps(self) -> np.ndarray:
        v = self._lab.ball_dof
        return self._lab.data.qvel[v + 3:v + 6].copy()

    def joint_positions_rad(self) -> np.ndarray:
        """True joint angles (encoder reading plus zero offset), joints 1-3."""
        return self._lab.data.qpos[self._lab.arm_qpos].copy()

    def paddle_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position of the paddle's top-surface centre (3,) and its rotation matrix (3, 3)."""
        d, body = self._lab.data, self._lab.paddle_body
        return d.xpos[body].copy(), d.xmat[body].reshape(3, 3).copy()

    def paddle_normal(self) -> np.ndarray:
        return self.paddle_pose()[1][:, 2]

    @property
    def impacts(self) -> list[Impact]:
        return self._lab.log.impacts

    @property
    def ball_lost(self) -> bool:
        return self._lab.log.ball_lost

    def in_contact(self) -> bool:
        return self._lab._in_contact

    def on_paddle(self, position_m: np.ndarray, *, margin_m: float = 0.0) -> bool:
        """Whether a ball-centre position lies over the paddle's footprint (level paddle)."""
        half = 0.5 * self._lab.params.paddle.size_m + margin_m
        return bool(abs(position_m[0]) <= half and abs(position_m[1]) <= half)
