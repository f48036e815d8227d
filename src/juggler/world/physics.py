"""The lab's physics: the MuJoCo model and data, and every geometric query about them.

One home for "where is the ball, how is the paddle posed, how fast is the paddle point under
the ball, when does the ball reach the surface": the lab's step loop, its impact recorder,
its cameras and the evaluation's ground truth all ask :class:`Physics`, none reads MuJoCo's
arrays by index itself.

Frames: positions are in paddle coordinates (``juggler.geometry``), metres; velocities m/s.
The paddle body's origin is the centre of its top surface, its z axis the surface normal.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence

import mujoco
import numpy as np

from juggler.world.camera import TrueCamera
from juggler.world.model import build_mjcf
from juggler.world.params import WorldParams

ARM_JOINTS = ("joint1", "joint2", "joint3")
"""The arm's hinge joints in the order of every joint vector (encoders, servo references)."""
CONTACT_INTEGRATOR = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
"""The integrator of the fine step (and of the whole fixed-step world): the one the contact's
restitution was measured with (``juggler.world.model``)."""
FLIGHT_INTEGRATORS = {
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
}
"""``simulation.flight_integrator`` names to MuJoCo's integrators."""


class BoundViews:
    """For objects that keep numpy views of MuJoCo's arrays (and scratch buffers beside them),
    made by ``_bind_views`` and named in ``_VIEWS``: a copy or pickle leaves them out and
    binds its own again. Copied, a view would become an array of its own that no longer
    follows the new model or data."""

    _VIEWS: tuple[str, ...] = ()

    def _bind_views(self) -> None:
        raise NotImplementedError

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._bind_views()


STEP_RATE_LIMIT = 1.0
"""Largest ``|λ| dt`` of the stiffest servo mode for one step of the adaptive step's flight
integrator (RK4 is stable to 2.8 on the negative real axis; at 1 it is accurate too: the
built-in worlds' joint 2 takes 0.8 in an 8 ms held step). Servos too stiff for one flight
step a tick make the adaptive step the fixed one (``Lab``): RK4 would need a step every few
microseconds, where the fine implicitfast step takes the velocity gain implicitly."""


def servo_rate_per_s(model: mujoco.MjModel, arm_dofs: Sequence[int],
                     kp_nm_per_rad: Sequence[float], kv_nms_per_rad: Sequence[float]) -> float:
    """The fastest joint servo mode, 1/s: the largest ``|λ|`` over the joints of ``I λ² + kv λ
    + kp = 0``, ``I`` the joint's diagonal of the mass matrix (armature included) at the
    model's reference pose. The built-in worlds' is joint 2's, 98 1/s (a double root
    near -100: kp 400, kv 8 on 0.0415 kg m²); a velocity gain of 100 makes it ~2400 1/s."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    rate = 0.0
    for dof, kp, kv in zip(arm_dofs, kp_nm_per_rad, kv_nms_per_rad, strict=True):
        inertia = float(mass[dof, dof])
        roots = np.roots([inertia, kv, kp]) if kp or kv else np.zeros(1)
        rate = max(rate, float(np.max(np.abs(roots))))
    return rate


class Physics(BoundViews):
    """The MuJoCo model (``model``) and state (``data``) of one lab, with named queries.

    Parameters
    ----------
    params
        The world: the model is built from it (``juggler.world.model.build_mjcf``).
    cameras
        The true cameras, placed in the model for MuJoCo's renderer.
    """

    def __init__(self, params: WorldParams, cameras: Sequence[TrueCamera]) -> None:
        self.model = mujoco.MjModel.from_xml_string(build_mjcf(params, list(cameras)))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.ball_radius_m = params.ball_radius_m
        self.paddle_thickness_m = params.paddle.thickness_m
        joint_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ARM_JOINTS]
        self.arm_qpos = np.array([m.jnt_qposadr[j] for j in joint_ids])
        self.arm_dof = np.array([m.jnt_dofadr[j] for j in joint_ids])
        ball_joint = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ball")
        self.ball_qpos = int(m.jnt_qposadr[ball_joint])
        self.ball_dof = int(m.jnt_dofadr[ball_joint])
        self.ball_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ball")
        self.paddle_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "paddle")
        self.paddle_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "paddle")
        self.ball_paddle_pair = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_PAIR, "ball_paddle")
        self._bind_views()
        sim = params.simulation
        self.fine_timestep_s = sim.timestep_s
        self.servo_rate_per_s = servo_rate_per_s(m, self.arm_dof, params.arm.servo_kp_nm_per_rad,
                                                 params.arm.servo_kv_nms_per_rad)
        self.flight_timestep_s = sim.control_period_s
        self.flight_integrator = FLIGHT_INTEGRATORS[sim.flight_integrator]
        self.fine_disableflags = int(m.opt.disableflags)
        self.flight_disableflags = self.fine_disableflags | int(
            mujoco.mjtDisableBit.mjDSBL_CONTACT)
        """A flight step skips collision detection: the ball is then farther from the paddle
        than it can close in one step (``juggler.world.lab.fine_gap_m``), so it would find
        no contact, and MuJoCo's collision pass is ~6 % of a step (4 of them per RK4 step).
        With no contact either way, the step's numbers are the same to the bit."""

    _VIEWS = ("_ball_pos", "_ball_vel", "_paddle_xpos", "_paddle_xmat", "_paddle_xmat_t",
              "_paddle_normal", "_geom_xpos", "_geom_normal", "_twist")

    def _bind_views(self) -> None:
        """Views into MuJoCo's arrays, made once: the queries below run on every tick the ball
        is near the paddle, and each attribute access of MjData makes a new numpy view. The
        arrays are never reallocated (a reset rewrites them in place), and a view has the
        layout of the expression it stands for, so the same numbers come out to the bit."""
        d = self.data
        self._ball_pos = d.qpos[self.ball_qpos:self.ball_qpos + 3]
        self._ball_vel = d.qvel[self.ball_dof:self.ball_dof + 3]
        self._paddle_xpos = d.xpos[self.paddle_body]
        self._paddle_xmat = d.xmat[self.paddle_body].reshape(3, 3)
        self._paddle_xmat_t = self._paddle_xmat.T
        self._paddle_normal = self._paddle_xmat[:, 2]
        self._geom_xpos = d.geom_xpos[self.paddle_geom]
        self._geom_normal = d.geom_xmat[self.paddle_geom, 2::3]
        self._twist = np.empty(6)

    # ------------------------------------------------------------------ the step
    def use_fine_step(self) -> None:
        """Step at ``simulation.timestep_s`` with implicitfast and collision detection on:
        contacts, and a fixed-step world throughout (the model's own options, as built)."""
        opt = self.model.opt
        opt.timestep = self.fine_timestep_s
        opt.integrator = CONTACT_INTEGRATOR
        opt.disableflags = self.fine_disableflags

    def use_flight_step(self) -> None:
        """Step one control period at a time with ``simulation.flight_integrator``: free
        flight, where only smooth forces act (gravity, drag, the servos, joint friction), with
        collision detection off.
        MuJoCo reads both options afresh at every ``mj_step``, and the solver's warm start is
        an acceleration, so switching between steps needs nothing else."""
        opt = self.model.opt
        opt.timestep = self.flight_timestep_s
        opt.integrator = self.flight_integrator
        opt.disableflags = self.flight_disableflags

    # ------------------------------------------------------------------ ball
    def ball_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Ball-centre position (3,) in m and linear velocity (3,) in m/s, both copies."""
        return self._ball_pos.copy(), self._ball_vel.copy()

    def ball_position_m(self) -> np.ndarray:
        return self.ball_state()[0]

    def ball_velocity_mps(self) -> np.ndarray:
        return self.ball_state()[1]

    def ball_angular_velocity_radps(self) -> np.ndarray:
        """Spin of the ball (3,), rad/s, in the world frame."""
        v = self.ball_dof
        return self.data.qvel[v + 3:v + 6].copy()

    def ball_in_paddle_frame(self) -> np.ndarray:
        """Ball centre in the paddle body's frame (3,), m: p_local = R^T (p - o), with o the
        top-surface centre and R the paddle's rotation. z is the height above the surface
        plane (of a flat paddle)."""
        return self._paddle_xmat_t @ (self._ball_pos - self._paddle_xpos)

    @contextlib.contextmanager
    def ball_placed_at(self, position_m: np.ndarray) -> Iterator[None]:
        """Within the block the ball's pose (and its kinematics) is at ``position_m``; after,
        where it was. Only positions are recomputed (``mj_kinematics``), nothing is stepped."""
        d, b = self.data, self.ball_qpos
        saved = d.qpos[b:b + 3].copy()
        d.qpos[b:b + 3] = position_m
        mujoco.mj_kinematics(self.model, d)
        try:
            yield
        finally:
            d.qpos[b:b + 3] = saved
            mujoco.mj_kinematics(self.model, d)

    # ------------------------------------------------------------------ arm and paddle
    def joint_positions_rad(self) -> np.ndarray:
        """True joint angles (3,), rad, joints 1-3 (encoder reading plus zero offset)."""
        return self.data.qpos[self.arm_qpos].copy()

    def joint_velocities_radps(self) -> np.ndarray:
        """Joint rates (3,), rad/s, joints 1-3."""
        return self.data.qvel[self.arm_dof].copy()

    def paddle_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position of the paddle's top-surface centre (3,), m, and its rotation (3, 3)."""
        return self._paddle_xpos.copy(), self._paddle_xmat.copy()

    def paddle_point_velocity(self, point_m: np.ndarray) -> np.ndarray:
        """Velocity (3,), m/s, of the paddle's material point at ``point_m``:
        v = v_o + w x (p - o), with o the paddle body's origin, v_o its velocity and w the
        paddle's angular velocity."""
        twist = self._twist  # (angular, linear), in the world frame (flag 0)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_XBODY,
                                 self.paddle_body, twist, 0)
        w0, w1, w2, v0, v1, v2 = twist.tolist()
        o0, o1, o2 = self._paddle_xpos.tolist()
        r0, r1, r2 = point_m[0] - o0, point_m[1] - o1, point_m[2] - o2
        # w x r written out: np.cross computes each component the same way (two products,
        # then their difference), at ten times the cost of these scalars.
        return np.array([v0 + (w1 * r2 - w2 * r1), v1 + (w2 * r0 - w0 * r2),
                         v2 + (w0 * r1 - w1 * r0)])

    def paddle_normal(self) -> np.ndarray:
        """The paddle's surface normal (3,), its z axis in the world frame: a live view of
        MuJoCo's rotation (the next step changes it), not a copy."""
        return self._paddle_normal

    # ------------------------------------------------------------------ contact
    def ball_gap_m(self) -> float:
        """Distance, m, from the ball's surface to the plane of the contact geom's top face,
        along its normal n (negative once the ball is below that plane):

            gap = n . (p - c) - t / 2 - r

        with c the paddle box's centre, t its thickness and r the ball's radius. The box lies
        wholly below that plane, so a ball with gap > 0 cannot touch it.
        """
        # The normal is the third column of the row-major rotation (a strided view).
        return (float(self._geom_normal @ (self._ball_pos - self._geom_xpos))
                - 0.5 * self.paddle_thickness_m - self.ball_radius_m)

    def ball_touches_paddle(self) -> bool:
        """Whether MuJoCo has a contact this step: only the ball-paddle pair can collide (every
        other geom has contype = conaffinity = 0), so any contact is that one."""
        return self.data.ncon > 0

    def time_to_surface(self, ball_m: np.ndarray, ball_mps: np.ndarray,
                        paddle_mps: np.ndarray, *, within_s: float,
                        backwards: bool = False) -> float:
        """Time, s, for the ball to reach the paddle's contact surface, or with ``backwards``
        since it left it, at constant relative speed along the surface normal n:

            tau = gap / (-n . (v_ball - v_paddle)),  gap = n . (p - top) - r

        with ``top`` the centre of the contact geom's upper face. Clipped to
        ``[0, within_s]``; 0 if the ball is not closing (or, backwards, not separating).
        """
        d = self.data
        normal = d.geom_xmat[self.paddle_geom].reshape(3, 3)[:, 2]
        top = d.geom_xpos[self.paddle_geom] + 0.5 * self.paddle_thickness_m * normal
        gap = float(normal @ (ball_m - top)) - self.ball_radius_m
        speed = float(normal @ (ball_mps - paddle_mps))
        speed = -speed if not backwards else speed
        if speed <= 0.0:
            return 0.0
        return float(np.clip(gap / speed, 0.0, within_s))
