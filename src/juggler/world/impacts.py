"""Ground truth of the hits: each ball-paddle contact as an :class:`Impact`, in the truth log.

MuJoCo reports a contact only once the ball has penetrated, a physics step or more after the
touch, and the lab looks once per control tick. So the recorder keeps the ball's last
free-flight state near the paddle and, on the contact's rising edge, carries it forward to
the moment of touch along the ballistic path (gravity only, at most one tick):

    p(tau) = p + v tau - (0, 0, g tau^2 / 2),   v(tau) = v - (0, 0, g tau)

with tau the time for the gap to close at the relative normal speed
(:meth:`juggler.world.physics.Physics.time_to_surface`). On the falling edge it carries the
state back, alike, to the moment of separation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from juggler import geometry
from juggler.world.physics import Physics

REBOUND_MERGE_S = 0.03
"""Contacts closer together than this are one hit (the ball chattering on the paddle)."""


@dataclass
class Impact:
    """Ground truth of one hit: the ball at first touch and as it leaves the paddle."""

    time_s: float
    position_m: np.ndarray
    incoming_velocity_mps: np.ndarray
    paddle_velocity_mps: np.ndarray
    outgoing_velocity_mps: np.ndarray | None = None
    end_time_s: float | None = None
    apex_after_m: float | None = None  # highest ball-centre height of the following flight
    restitution: float = math.nan  # this impact's coefficient (drawn, less the rim's loss)
    # This impact's surface tilt about x and y: the drawn one plus the warp's local slope.
    tilt_rad: tuple[float, float] = (0.0, 0.0)
    # Where the ball really met the paddle: its centre in the paddle body's frame at the first
    # tick of contact, (x, y) on the face (m). The robot cannot see this; evaluation can.
    paddle_xy_m: tuple[float, float] | None = None


@dataclass
class TruthLog:
    """Everything the lab records for evaluation."""

    impacts: list[Impact] = field(default_factory=list)
    ball_lost: bool = False
    release_position_m: np.ndarray | None = None


class ImpactRecorder:
    """Turns the contact's edges into impacts: :meth:`touched` on the rising edge,
    :meth:`left` on the falling one.

    ``apex_m`` is the highest ball-centre height since the ball last left the paddle; the lab's
    step loop keeps it up to date (it is the following flight's apex of the last impact).
    """

    def __init__(self, physics: Physics, control_period_s: float) -> None:
        self._physics = physics
        self._period_s = control_period_s
        self.log = TruthLog()
        self.in_contact = False
        self.apex_m = -math.inf
        self._pre_contact = (0, *physics.ball_state())

    def reset(self, release_position_m: np.ndarray) -> None:
        """Start a run's log: the ball just released at ``release_position_m``, in flight."""
        self.in_contact = False
        self.keep_free_flight(0)
        self.apex_m = -math.inf
        self.log = TruthLog(release_position_m=release_position_m.copy())

    def keep_free_flight(self, tick: int) -> None:
        """Remember the ball's state at ``tick``, before any contact (it is close to the
        paddle: a contact may begin by the next tick)."""
        self._pre_contact = (tick, *self._physics.ball_state())

    def touched(self, tick: int, *, restitution: float, tilt_rad: tuple[float, float]) -> None:
        """The contact began during the tick that ends at ``tick``: log a new impact (with the
        surface's ``restitution`` and ``tilt_rad`` for it), or resume the last one if the ball
        left it less than REBOUND_MERGE_S ago."""
        self.in_contact = True
        impacts = self.log.impacts
        pre_tick, position, velocity = self._pre_contact
        last = impacts[-1] if impacts else None
        if last is not None and last.end_time_s is not None and (
                tick * self._period_s - last.end_time_s < REBOUND_MERGE_S):
            last.end_time_s = None  # the same hit goes on
            return
        if last is not None:
            last.apex_after_m = self.apex_m
        physics = self._physics
        v_point = physics.paddle_point_velocity(position)
        # Known bias, ground truth only: the ball's state is the tick before's but the
        # paddle's pose the contact tick's, so under a paddle moving up along its normal the
        # touch comes out early, by ~0.13 ms at 0.75 m/s and ~0.23 ms at 1.5 m/s (the
        # impact's z ~1 mm off). Kept, for now, so that the truth logs keep their numbers.
        tau = physics.time_to_surface(position, velocity, v_point, within_s=self._period_s)
        # Carry the last free-flight state forward to the moment of touch.
        position = position + velocity * tau
        position[2] -= 0.5 * geometry.GRAVITY_MPS2 * tau * tau
        velocity = velocity.copy()
        velocity[2] -= geometry.GRAVITY_MPS2 * tau
        impacts.append(Impact(time_s=pre_tick * self._period_s + tau, position_m=position,
                              incoming_velocity_mps=velocity, paddle_velocity_mps=v_point,
                              restitution=restitution, tilt_rad=tilt_rad,
                              paddle_xy_m=tuple(physics.ball_in_paddle_frame()[:2].tolist())))

    def left(self, tick: int) -> None:
        """The contact ended during the tick that ends at ``tick``: the last impact's outgoing
        velocity and end time, and a new flight (its apex starts at the ball's height)."""
        self.in_contact = False
        physics = self._physics
        position, velocity = physics.ball_state()
        v_point = physics.paddle_point_velocity(position)
        # Carry the state back to the moment of separation (at most a tick ago).
        tau = -physics.time_to_surface(position, velocity, v_point, within_s=self._period_s,
                                       backwards=True)
        velocity[2] -= geometry.GRAVITY_MPS2 * tau
        last = self.log.impacts[-1]
        last.outgoing_velocity_mps = velocity
        last.end_time_s = tick * self._period_s + tau
        self.apex_m = position[2]
