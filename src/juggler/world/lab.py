"""The simulated lab: MuJoCo physics, joint servos, solenoid, cameras and per-impact noise.

A :class:`Lab` owns one MuJoCo model and offers two faces:

- ``lab.port`` (:class:`LabPort`): the robot's view, exactly :class:`juggler.interface.RobotPort`
  (camera frames, encoders, servo references, the passage of time);
- ``lab.truth`` (:class:`juggler.world.ground_truth.GroundTruth`): simulator ground truth, for
  evaluation only.

The paddle may be bowed (``surface_curvature_per_m``) and deader at its rim
(``restitution_edge_loss``): while the ball comes down, each tick re-shapes the contact to the
tangent plane and restitution of the paddle point under it, so that MuJoCo's flat box collides
as the warped plate would.

Randomness: ``reset(seed)`` spawns independent generators (``numpy.random.SeedSequence``) for
the solenoid, the impacts and each camera's sensor noise, so the same seed gives the same
numbers bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from juggler import geometry
from juggler.interface import CameraFrame, EncoderReading, ServoSchedule
from juggler.world.camera import MujocoFrameRenderer, TrueCamera
from juggler.world.model import build_mjcf, restitution_damping
from juggler.world.params import WorldParams

SeedLike = int | np.random.SeedSequence

BALL_LOST_HEIGHT_M = -0.6
"""Below this height (paddle coordinates) the ball has fallen past the paddle: it is lost."""
NEAR_PADDLE_M = 0.3
"""Below this ball-centre height the lab keeps the ball's state every tick (for impacts)."""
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


@dataclass
class TruthLog:
    """Everything the lab records for evaluation."""

    impacts: list[Impact] = field(default_factory=list)
    ball_lost: bool = False
    release_position_m: np.ndarray | None = None


class Lab:
    """The simulated juggling lab, configured by :class:`WorldParams`."""

    def __init__(self, params: WorldParams) -> None:
        self.params = params
        self.cameras = [TrueCamera(name, params.cameras, params.ball_radius_m)
                        for name in geometry.CAMERAS]
        self.model = mujoco.MjModel.from_xml_string(build_mjcf(params, self.cameras))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.steps_per_tick = round(params.simulation.control_period_s
                                    / params.simulation.timestep_s)
        self.control_period_s = params.simulation.control_period_s
        self._frame_period_s = 1.0 / params.cameras.frame_rate_hz
        joint_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
                     for n in ("joint1", "joint2", "joint3")]
        self.arm_qpos = np.array([m.jnt_qposadr[j] for j in joint_ids])
        self.arm_dof = np.array([m.jnt_dofadr[j] for j in joint_ids])
        ball_joint = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ball")
        self.ball_qpos = int(m.jnt_qposadr[ball_joint])
        self.ball_dof = int(m.jnt_dofadr[ball_joint])
        self.ball_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ball")
        self.paddle_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "paddle")
        self.paddle_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "paddle")
        self.pair = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_PAIR, "ball_paddle")
        self._paddle_quat = m.geom_quat[self.paddle_geom].copy()
        # The per-impact surface tilt rotates the paddle geom within its body; MuJoCo's
        # compiler marked it as sharing a frame with the body and would skip geom_quat.
        m.geom_sameframe[self.paddle_geom] = 0
        self._paddle_geom_pos = m.geom_pos[self.paddle_geom].copy()
        paddle = params.paddle
        self._curvature = np.asarray(paddle.surface_curvature_per_m, dtype=float)
        # A warped paddle or one with a dead rim: the contact is re-shaped as the ball comes.
        self._shaped = bool(np.any(self._curvature != 0.0) or paddle.restitution_edge_loss > 0.0)
        self.zero_offset_rad = np.asarray(params.arm.joint_zero_offset_rad, dtype=float)
        self._mj_renderer: MujocoFrameRenderer | None = None
        self.port = LabPort(self)
        from juggler.world.ground_truth import GroundTruth

        self.truth = GroundTruth(self)
        self.reset(0)

    # ------------------------------------------------------------------ reset and noise
    def reset(self, seed: SeedLike, *,
              arm_positions_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Start a run: the arm at rest at ``arm_positions_rad`` (encoder angles) held by its
        servos with gravity compensation, and the ball just released by the solenoid."""
        seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        release_seq, impact_seq, camera_seq = seq.spawn(3)
        self._impact_rng = np.random.default_rng(impact_seq)
        self._camera_rngs = [np.random.default_rng(s) for s in camera_seq.spawn(2)]
        release_rng = np.random.default_rng(release_seq)
        m, d, p = self.model, self.data, self.params
        mujoco.mj_resetData(m, d)
        q_true = np.asarray(arm_positions_rad, dtype=float) + self.zero_offset_rad
        d.qpos[self.arm_qpos] = q_true
        release = np.array([*(np.asarray(p.release.position_m)
                              + release_rng.normal(0.0, p.release.position_std_m, 2)),
                            p.release.height_m])
        b = self.ball_qpos
        d.qpos[b:b + 3] = release
        d.qpos[b + 3:b + 7] = (1.0, 0.0, 0.0, 0.0)
        d.qvel[self.ball_dof:self.ball_dof + 3] = release_rng.normal(
            0.0, p.release.velocity_std_mps, 3)
        mujoco.mj_forward(m, d)
        # Park the arm: hold the pose with the true gravity torque as feed-forward.
        hold = np.zeros(9)
        hold[0:3] = q_true
        hold[6:9] = d.qfrc_bias[self.arm_dof]
        d.ctrl[:] = hold
        self._ctrl_rows = hold[None, :]
        self._schedule_start = 0
        self.tick = 0
        self._in_contact = False
        self._pre_contact = (0, *self._ball_state())
        self._apex_m = -math.inf
        self._next_exposure = 0
        self._next_capture_tick = 0
        self._pending: list[tuple[int, CameraFrame]] = []
        self.log = TruthLog(release_position_m=release.copy())
        self._draw_impact()

    def _draw_impact(self) -> None:
        """Draw the next impact's restitution and contact-normal tilt (applied to the model)."""
        p = self.params.paddle
        rng = self._impact_rng
        self._drawn_restitution = float(np.clip(rng.normal(p.restitution, p.restitution_std),
                                                0.3, 0.95))
        self._drawn_tilt = rng.normal(0.0, p.surface_tilt_std_rad, 2)
        self._apply_contact(0.0, 0.0)

    def _apply_contact(self, x_m: float, y_m: float) -> None:
        """Set the contact for a touch at (x, y) on the paddle (paddle body frame, m).

        The surface there is the tangent plane of the (possibly warped) paddle: its normal is
        tilted from the paddle's by the random tilt plus the warp's slope,

            about x: t_x + atan(c_y y),   about y: t_y - atan(c_x x),

        and the plane passes through the warped surface point (x, y, (c_x x^2 + c_y y^2) / 2).
        The restitution is the drawn one less the rim's loss, e - loss (x^2 + y^2) / half^2.
        """
        p = self.params.paddle
        m = self.model
        cx, cy = self._curvature
        half = 0.5 * p.size_m
        e = max(self._drawn_restitution - p.restitution_edge_loss * (x_m * x_m + y_m * y_m)
                / (half * half), 0.05)
        m.pair_solref[self.pair, 1] = -restitution_damping(e, p.contact_stiffness)
        rotvec = np.array([self._drawn_tilt[0] + math.atan(cy * y_m),
                           self._drawn_tilt[1] - math.atan(cx * x_m), 0.0])
        angle = float(np.linalg.norm(rotvec))
        quat = np.empty(4)
        mujoco.mju_axisAngle2Quat(quat, rotvec / max(angle, 1e-300), angle)
        out = np.empty(4)
        mujoco.mju_mulQuat(out, quat, self._paddle_quat)
        m.geom_quat[self.paddle_geom] = out
        if self._shaped:
            # Move the box along its normal so that its top face is the tangent plane.
            rotation = np.empty(9)
            mujoco.mju_quat2Mat(rotation, out)
            normal = rotation.reshape(3, 3)[:, 2]
            surface = np.array([x_m, y_m, 0.5 * (cx * x_m * x_m + cy * y_m * y_m)])
            shift = float(normal @ (surface - self._paddle_geom_pos)) - 0.5 * p.thickness_m
            m.geom_pos[self.paddle_geom] = self._paddle_geom_pos + shift * normal
        self._next_restitution = e
        self._next_tilt = (float(rotvec[0]), float(rotvec[1]))

    def _shape_contact(self) -> None:
        """Shape the contact for where the approaching ball is over the paddle."""
        d = self.data
        body = self.paddle_body
        b = self.ball_qpos
        local = d.xmat[body].reshape(3, 3).T @ (d.qpos[b:b + 3] - d.xpos[body])
        if local[2] < 0.0:
            return  # below the paddle's plane: past it (a miss), it cannot meet the face
        half = 0.5 * self.params.paddle.size_m
        self._apply_contact(min(max(float(local[0]), -half), half),
                            min(max(float(local[1]), -half), half))

    # ------------------------------------------------------------------ time
    @property
    def time_s(self) -> float:
        return self.tick * self.control_period_s

    def set_schedule(self, schedule: ServoSchedule) -> None:
        n = len(schedule.positions_rad)
        for name in ("positions_rad", "velocities_radps", "torques_nm"):
            shape = np.shape(getattr(schedule, name))
            if shape != (n, 3):
                raise ValueError(f"ServoSchedule.{name} must have shape ({n}, 3), got {shape}")
        if n == 0:
            raise ValueError("ServoSchedule must have at least one row")
        rows = np.empty((n, 9))
        rows[:, 0:3] = np.asarray(schedule.positions_rad) + self.zero_offset_rad
        rows[:, 3:6] = schedule.velocities_radps
        rows[:, 6:9] = schedule.torques_nm
        self._ctrl_rows = rows
        self._schedule_start = int(schedule.start_tick)
        if self._schedule_start <= self.tick:
            k = min(self.tick - self._schedule_start, n - 1)
            self.data.ctrl[:] = rows[k]

    def run_ticks(self, n_ticks: int, *, cameras: bool = True) -> None:
        """The hot loop: servo references, physics, contact events, camera exposures.

        Kept lean on purpose (locals, no allocation on ordinary ticks): its overhead over bare
        ``mj_step`` is what ``juggler bench`` measures.
        """
        m, d = self.model, self.data
        step = mujoco.mj_step
        nstep = self.steps_per_tick
        rows, start = self._ctrl_rows, self._schedule_start
        n_rows = len(rows)
        ctrl, qpos = d.ctrl, d.qpos
        z_index = self.ball_qpos + 2
        near = NEAR_PADDLE_M
        capture = self._next_capture_tick if cameras else math.inf
        shaped = self._shaped
        apex = self._apex_m
        in_contact = self._in_contact
        tick = self.tick
        for _ in range(n_ticks):
            k = tick - start
            if 0 <= k < n_rows:
                ctrl[:] = rows[k]
            step(m, d, nstep)
            tick += 1
            z = qpos[z_index]
            if z > apex:
                apex = z
            if (d.ncon > 0) != in_contact:
                self.tick, self._apex_m = tick, apex
                self._contact_edge()
                in_contact, apex = self._in_contact, self._apex_m
            elif z < near and not in_contact:
                # Near the paddle keep the last free-flight state: a contact is first seen a
                # tick after it began, when the ball has already slowed.
                self._pre_contact = (tick, *self._ball_state())
                if shaped:
                    self._shape_contact()
            if tick >= capture:
                self.tick = tick
                self._expose()
                capture = self._next_capture_tick
        self.tick, self._apex_m = tick, apex
        if qpos[z_index] < BALL_LOST_HEIGHT_M:
            self.log.ball_lost = True

    def _ball_state(self) -> tuple[np.ndarray, np.ndarray]:
        b, v = self.ball_qpos, self.ball_dof
        return self.data.qpos[b:b + 3].copy(), self.data.qvel[v:v + 3].copy()

    def _contact_edge(self) -> None:
        self._in_contact = not self._in_contact
        impacts = self.log.impacts
        if self._in_contact:
            tick, position, velocity = self._pre_contact
            last = impacts[-1] if impacts else None
            if last is not None and last.end_time_s is not None and (
                    self.time_s - last.end_time_s < REBOUND_MERGE_S):
                last.end_time_s = None  # the same hit goes on
                return
            if last is not None:
                last.apex_after_m = self._apex_m
            v_point = self._paddle_point_velocity(position)
            tau = self._time_to_surface(position, velocity, v_point)
            # Carry the last free-flight state forward to the moment of touch.
            position = position + velocity * tau
            position[2] -= 0.5 * geometry.GRAVITY_MPS2 * tau * tau
            velocity = velocity.copy()
            velocity[2] -= geometry.GRAVITY_MPS2 * tau
            impacts.append(Impact(time_s=tick * self.control_period_s + tau, position_m=position,
                                  incoming_velocity_mps=velocity, paddle_velocity_mps=v_point,
                                  restitution=self._next_restitution, tilt_rad=self._next_tilt))
        else:
            position, velocity = self._ball_state()
            v_point = self._paddle_point_velocity(position)
            # Carry the state back to the moment of separation (at most a tick ago).
            tau = -self._time_to_surface(position, velocity, v_point, backwards=True)
            velocity[2] -= geometry.GRAVITY_MPS2 * tau
            last = impacts[-1]
            last.outgoing_velocity_mps = velocity
            last.end_time_s = self.time_s + tau
            self._apex_m = position[2]
            self._draw_impact()

    def _paddle_point_velocity(self, ball_m: np.ndarray) -> np.ndarray:
        """Velocity of the paddle point under the ball: v = v_origin + w x (p - origin)."""
        d = self.data
        twist = np.empty(6)
        mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_XBODY, self.paddle_body,
                                 twist, 0)
        return twist[3:] + np.cross(twist[:3], ball_m - d.xpos[self.paddle_body])

    def _time_to_surface(self, ball_m: np.ndarray, ball_mps: np.ndarray, paddle_mps: np.ndarray,
                         *, backwards: bool = False) -> float:
        """Time (s, within one tick) for the ball to reach the paddle surface (or, backwards,
        since it left it), from the gap along the normal and the relative normal speed."""
        d = self.data
        normal = d.geom_xmat[self.paddle_geom].reshape(3, 3)[:, 2]
        top = d.geom_xpos[self.paddle_geom] + 0.5 * self.params.paddle.thickness_m * normal
        gap = float(normal @ (ball_m - top)) - self.params.ball_radius_m
        speed = float(normal @ (ball_mps - paddle_mps))
        speed = -speed if not backwards else speed
        if speed <= 0.0:
            return 0.0
        return float(np.clip(gap / speed, 0.0, self.control_period_s))

    # ------------------------------------------------------------------ cameras
    def _expose(self) -> None:
        """Expose both cameras at the exposure instant just passed and queue the frames."""
        t_exposure = self._next_exposure * self._frame_period_s
        position, velocity = self._ball_state()
        dt = self.time_s - t_exposure
        # Back to the exposure instant (at most one tick ago) along the ballistic path.
        ball = position - velocity * dt
        ball[2] -= 0.5 * geometry.GRAVITY_MPS2 * dt * dt
        cams = self.params.cameras
        stamp = t_exposure + cams.timestamp_offset_s
        delivery_tick = math.ceil((t_exposure + cams.latency_s) / self.control_period_s - 1e-9)
        for cam, rng in zip(self.cameras, self._camera_rngs, strict=True):
            if cams.renderer == "mujoco":
                image = self._render_mujoco(cam.name, ball)
            else:
                image = cam.render(ball, rng)
            self._pending.append((delivery_tick, CameraFrame(cam.name, stamp, image)))
        self._next_exposure += 1
        next_time = self._next_exposure * self._frame_period_s
        self._next_capture_tick = math.ceil(next_time / self.control_period_s - 1e-9)

    def _render_mujoco(self, camera: str, ball: np.ndarray) -> np.ndarray:
        if self._mj_renderer is None:
            self._mj_renderer = MujocoFrameRenderer(self.model, self.params.cameras.resolution_px,
                                                    self.ball_geom)
        d = self.data
        b = self.ball_qpos
        saved = d.qpos[b:b + 3].copy()
        d.qpos[b:b + 3] = ball
        mujoco.mj_kinematics(self.model, d)
        image = self._mj_renderer.render(d, f"camera_{camera}")
        d.qpos[b:b + 3] = saved
        mujoco.mj_kinematics(self.model, d)
        return image

    def take_delivered(self) -> list[CameraFrame]:
        """Frames whose delivery time has come, in order, removed from the queue."""
        ready = [f for tick, f in self._pending if tick <= self.tick]
        if ready:
            self._pending = [(tick, f) for tick, f in self._pending if tick > self.tick]
        return ready

    def next_delivery_tick(self) -> int:
        if self._pending:
            return min(tick for tick, _ in self._pending)
        t = self._next_exposure * self._frame_period_s + self.params.cameras.latency_s
        # Exposures are taken on the tick after their instant, so never less than one tick.
        return max(math.ceil(t / self.control_period_s - 1e-9), self._next_capture_tick,
                   self.tick + 1)

    # ------------------------------------------------------------------ encoders
    def read_encoders(self) -> EncoderReading:
        d = self.data
        return EncoderReading(d.qpos[self.arm_qpos] - self.zero_offset_rad,
                              d.qvel[self.arm_dof].copy())

    def close(self) -> None:
        if self._mj_renderer is not None:
            self._mj_renderer.close()
            self._mj_renderer = None


class LabPort:
    """The robot's side of the lab (:class:`juggler.interface.RobotPort`): frames, encoders,
    servo references and time; nothing else."""

    __slots__ = ("_lab",)

    def __init__(self, lab: Lab) -> None:
        self._lab = lab

    @property
    def control_period_s(self) -> float:
        return self._lab.control_period_s

    @property
    def tick(self) -> int:
        return self._lab.tick

    def read_encoders(self) -> EncoderReading:
        return self._lab.read_encoders()

    def schedule(self, schedule: ServoSchedule) -> None:
        self._lab.set_schedule(schedule)

    def advance(self, n_ticks: int) -> list[CameraFrame]:
        if n_ticks < 0:
            raise ValueError(f"n_ticks must be >= 0, got {n_ticks}")
        self._lab.run_ticks(n_ticks)
        return self._lab.take_delivered()

    def advance_until_frame(self, max_ticks: int) -> list[CameraFrame]:
        lab = self._lab
        n = min(max(lab.next_delivery_tick() - lab.tick, 0), max_ticks)
        lab.run_ticks(n)
        return lab.take_delivered()
