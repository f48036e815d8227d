"""The lab's cameras as sensors: exposures at the frame rate, and frames delivered late.

Exposure k happens at t_k = k / frame_rate. The lab steps in control ticks, so the exposure is
taken on the first tick at or after t_k, with the ball carried back to t_k along its ballistic
path (dt = t_tick - t_k < one tick):

    p(t_k) = p - v dt - (0, 0, g dt^2 / 2)

Both cameras expose at once. Each frame is stamped ``t_k + timestamp_offset_s`` and queued
for delivery on the first tick at or after ``t_k + latency_s``; the robot receives frames only
from the queue, in order.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from juggler import geometry
from juggler.interface import CameraFrame
from juggler.seeding import spawned
from juggler.world.camera import MujocoFrameRenderer, TrueCamera
from juggler.world.params import CameraParams
from juggler.world.physics import Physics

TICK_ROUNDING = 1e-9
"""Slack, in ticks, when an instant is rounded up to its tick, ceil(t / period - slack): an
instant on a tick, up to the float error of t / period (~1e-13 tick after hours), is that tick's
and not the next one's; a real instant is never this close before a tick."""


def tick_at_or_after(time_s: float, control_period_s: float) -> int:
    """The first tick at or after ``time_s``: ceil(t / period), rounding error forgiven."""
    return math.ceil(time_s / control_period_s - TICK_ROUNDING)


class CameraRig:
    """The two true cameras: exposure timing, image formation and the delivery queue.

    The lab's step loop calls :meth:`expose` once its tick reaches ``next_capture_tick``.

    Parameters
    ----------
    cameras
        The true cameras (pose and projection), one per name in ``juggler.geometry.CAMERAS``.
    params
        The world's camera parameters (frame rate, latency, stamp error, renderer).
    physics
        Where the ball is (and, for MuJoCo's renderer, the model to render).
    control_period_s
        The lab's tick, s.
    """

    def __init__(self, cameras: Sequence[TrueCamera], params: CameraParams, physics: Physics,
                 control_period_s: float) -> None:
        self.cameras = list(cameras)
        self.params = params
        self._physics = physics
        self._period_s = control_period_s
        self._frame_period_s = 1.0 / params.frame_rate_hz
        self._mj_renderer: MujocoFrameRenderer | None = None
        self.reset(np.random.SeedSequence(0))

    def reset(self, seed: np.random.SeedSequence) -> None:
        """Start a run: exposure 0 at t = 0, an empty queue, one noise generator per camera
        spawned from ``seed``."""
        self._rngs = [np.random.default_rng(s) for s in spawned(seed, len(self.cameras))]
        self._next_exposure = 0
        self.next_capture_tick = 0
        self._pending: list[tuple[int, CameraFrame]] = []

    def expose(self, tick: int) -> None:
        """Expose both cameras at the exposure instant just passed (``tick`` is the first tick
        at or after it) and queue the frames."""
        t_exposure = self._next_exposure * self._frame_period_s
        position, velocity = self._physics.ball_state()
        dt = tick * self._period_s - t_exposure
        ball = position - velocity * dt
        ball[2] -= 0.5 * geometry.GRAVITY_MPS2 * dt * dt
        cams = self.params
        stamp = t_exposure + cams.timestamp_offset_s
        delivery_tick = tick_at_or_after(t_exposure + cams.latency_s, self._period_s)
        for cam, rng in zip(self.cameras, self._rngs, strict=True):
            if cams.renderer == "mujoco":
                image = self._render_mujoco(cam.name, ball)
            else:
                image = cam.render(ball, rng)
            self._pending.append((delivery_tick, CameraFrame(cam.name, stamp, image)))
        self._next_exposure += 1
        self.next_capture_tick = tick_at_or_after(self._next_exposure * self._frame_period_s,
                                                  self._period_s)

    def _render_mujoco(self, camera: str, ball_m: np.ndarray) -> np.ndarray:
        physics = self._physics
        if self._mj_renderer is None:
            self._mj_renderer = MujocoFrameRenderer(physics.model, self.params.resolution_px,
                                                    physics.ball_geom)
        with physics.ball_placed_at(ball_m):
            return self._mj_renderer.render(physics.data, f"camera_{camera}")

    def take_delivered(self, tick: int) -> list[CameraFrame]:
        """Frames due by ``tick``, in order, removed from the queue."""
        ready = [f for due, f in self._pending if due <= tick]
        if ready:
            self._pending = [(due, f) for due, f in self._pending if due > tick]
        return ready

    def next_delivery_tick(self, tick: int) -> int:
        """The tick on which the next frame will be delivered, seen from ``tick``."""
        if self._pending:
            return min(due for due, _ in self._pending)
        t = self._next_exposure * self._frame_period_s + self.params.latency_s
        # Exposures are taken on the tick after their instant, so never less than one tick.
        return max(tick_at_or_after(t, self._period_s), self.next_capture_tick, tick + 1)

    def close(self) -> None:
        if self._mj_renderer is not None:
            self._mj_renderer.close()
            self._mj_renderer = None
