"""Simulator ground truth: for evaluation code only, never for the robot.

The robot package (``juggler.robot``) must not import this module; a test checks it. What the
robot knows it measures itself through :class:`juggler.interface.RobotPort`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from juggler.world.impacts import Impact
    from juggler.world.lab import Lab


class GroundTruth:
    """Read-only view of the lab's true state and its record of impacts.

    The state comes from the lab's :class:`juggler.world.physics.Physics`, the impacts from its
    :class:`juggler.world.impacts.ImpactRecorder`: the same queries the lab itself uses.
    """

    def __init__(self, lab: Lab) -> None:
        self._lab = lab
        self._physics = lab.physics
        self._half_paddle_m = 0.5 * lab.params.paddle.size_m

    @property
    def time_s(self) -> float:
        return self._lab.time_s

    def ball_position_m(self) -> np.ndarray:
        return self._physics.ball_position_m()

    def ball_velocity_mps(self) -> np.ndarray:
        return self._physics.ball_velocity_mps()

    def ball_angular_velocity_radps(self) -> np.ndarray:
        return self._physics.ball_angular_velocity_radps()

    def joint_positions_rad(self) -> np.ndarray:
        """True joint angles (encoder reading plus zero offset), joints 1-3."""
        return self._physics.joint_positions_rad()

    def paddle_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position of the paddle's top-surface centre (3,) and its rotation matrix (3, 3)."""
        return self._physics.paddle_pose()

    def paddle_normal(self) -> np.ndarray:
        return self.paddle_pose()[1][:, 2]

    @property
    def impacts(self) -> list[Impact]:
        return self._lab.impacts.log.impacts

    @property
    def ball_lost(self) -> bool:
        return self._lab.impacts.log.ball_lost

    def in_contact(self) -> bool:
        """Whether the lab has seen the contact begin and not yet end (as logged)."""
        return self._lab.impacts.in_contact

    def on_paddle(self, position_m: np.ndarray, *, margin_m: float = 0.0) -> bool:
        """Whether a ball-centre position lies over the paddle's footprint (level paddle)."""
        half = self._half_paddle_m + margin_m
        return bool(abs(position_m[0]) <= half and abs(position_m[1]) <= half)
