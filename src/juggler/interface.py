"""What crosses between the world and the robot: exactly what a real lab offers a controller.

The robot receives camera frames (binary images with timestamps) and joint encoder readings,
and it sends joint servo references; time passes when it asks the lab to advance. Nothing else
crosses: ball state, contact events and the true paddle pose stay behind the world's separate
ground-truth interface (``juggler.world.ground_truth``), which only evaluation code reads.

A real robot could be put behind the same :class:`RobotPort`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

JOINTS = ("joint1", "joint2", "joint3")
"""Joint order of every joint vector that crosses the interface: base yaw, roll, pitch."""


@dataclass(frozen=True)
class CameraFrame:
    """One frame as the robot receives it: a binary image and the time stamped on it (s)."""

    camera: str
    timestamp_s: float
    image: np.ndarray  # (H, W) bool, True where the ball is


@dataclass(frozen=True)
class EncoderReading:
    """Joint encoders and tachometers: angles (rad) and rates (rad/s), joints 1-3."""

    positions_rad: np.ndarray
    velocities_radps: np.ndarray


@dataclass(frozen=True)
class ServoSchedule:
    """Servo references for consecutive control ticks, starting at ``start_tick``.

    Each joint servo applies ``tau = kp (q_ref - q) + kv (qd_ref - qd) + tau_ff`` (clamped to
    its torque limit) every tick; ``q`` and ``q_ref`` are encoder angles (the drives close the
    loop on the true angle, the joint's zero offset added to the reference: the same law but
    for the encoder's quantization, ``juggler.world.lab``). Arrays have shape
    ``(n_ticks, 3)``; after the last row the last references are held.
    """

    start_tick: int
    positions_rad: np.ndarray
    velocities_radps: np.ndarray
    torques_nm: np.ndarray


class RobotPort(Protocol):
    """The controller's whole view of the lab."""

    @property
    def control_period_s(self) -> float:
        """Duration of one servo tick (s)."""
        ...

    @property
    def tick(self) -> int:
        """Number of control ticks since the lab was reset (the controller's clock)."""
        ...

    def read_encoders(self) -> EncoderReading:
        """Current joint encoder and tachometer readings."""
        ...

    def schedule(self, schedule: ServoSchedule) -> None:
        """Queue servo references from ``schedule.start_tick`` on (replaces later ones)."""
        ...

    def advance(self, n_ticks: int) -> list[CameraFrame]:
        """Let ``n_ticks`` control ticks pass; return the frames delivered meanwhile."""
        ...

    def advance_until_frame(self, max_ticks: int) -> list[CameraFrame]:
        """Let time pass until at least one frame is delivered (at most ``max_ticks``)."""
        ...
