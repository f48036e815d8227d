"""The paddle's surface as the ball meets it: per-impact draws and the contact's shape.

Each impact draws its own coefficient of restitution and a small random tilt of the contact
normal (ball and paddle irregularity). The paddle may also be bowed
(``surface_curvature_per_m``: height ``(c_x x^2 + c_y y^2) / 2``), dented and bumped
(``bumps``: Gaussian height deviations), deader towards its rim (``restitution_edge_loss``),
and the ball deader at higher impact speed (``restitution_speed_slope_s_per_m``). MuJoCo
collides the ball with a flat box, so while the ball comes down the box is re-posed within the
paddle body to the tangent plane of the warped surface under the ball, and the contact pair's
damping set to the restitution there:

    h(x, y) = (c_x x^2 + c_y y^2) / 2 + sum_i a_i exp(-|p - c_i|^2 / (2 w_i^2))
    tilt about x: t_x + atan(dh/dy),   tilt about y: t_y - atan(dh/dx)
    e_v = clip(e_drawn - k (|v_n| - v_0), RESTITUTION_RANGE)          (k > 0 only)
    e(x, y) = max(e_v - loss (x^2 + y^2) / half^2, MIN_CONTACT_RESTITUTION)

with (t_x, t_y) the drawn tilt, half the paddle's half side, (c_i, a_i, w_i) each bump's
centre, amplitude and width, and |v_n| the ball's approach speed along the paddle's normal
relative to the paddle point under it, taken on the last tick before the touch. A single
slope dh/dx = s tilts the normal by exactly atan(s); for slopes in both directions the two
tilts compose as one rotation vector (to first order in the slopes, the surface normal).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from juggler.world.model import restitution_damping
from juggler.world.params import RESTITUTION_RANGE, PaddleParams
from juggler.world.physics import BoundViews, Physics

MIN_CONTACT_RESTITUTION = 0.05
"""Floor of the restitution at a point of the paddle. The damping needs ln e finite, and the
rim's loss can take a low draw below zero: the parameter checks keep the *configured*
restitution at the corners >= RESTITUTION_RANGE[0], not every draw. At 0.05 the ball keeps
0.25 % of its drop height (e^2): dead, as any lower value would be."""
TINY_ANGLE_RAD = 1e-300
"""Stands in for a zero tilt angle when normalising the rotation axis: the axis of a zero
rotation is arbitrary, and dividing by this keeps it finite (the rotation is still zero)."""


class PaddleSurface(BoundViews):
    """The ball-paddle contact of one lab: draws each impact's restitution and tilt, and poses
    the contact geom and its damping for where the ball will touch.

    After :meth:`draw` or :meth:`shape_under_ball`, ``restitution`` and ``tilt_rad`` are what
    the next touch will get (the impact recorder logs them). ``seed`` starts the draws as
    :meth:`reset` does.
    """

    # Set by reset() -> draw() -> apply_at(): this impact's draws and the next touch's contact.
    _drawn_restitution: float
    _drawn_tilt: list[float]
    restitution: float
    tilt_rad: tuple[float, float]

    def __init__(self, physics: Physics, params: PaddleParams, *,
                 seed: np.random.SeedSequence | int = 0) -> None:
        self._physics = physics
        self.params = params
        m = physics.model
        geom = physics.paddle_geom
        self._paddle_quat = m.geom_quat[geom].copy()
        # The per-impact surface tilt rotates the paddle geom within its body; MuJoCo's
        # compiler marked it as sharing a frame with the body and would skip geom_quat.
        m.geom_sameframe[geom] = 0
        self._paddle_geom_pos = m.geom_pos[geom].copy()
        self._bind_views()
        self._curvature = np.asarray(params.surface_curvature_per_m, dtype=float)
        self._curvature_xy = tuple(self._curvature.tolist())
        self._half_m = 0.5 * params.size_m
        # Bumps as columns: centres x, y, amplitudes, widths (None: a paddle without any).
        self._bumps = np.array(params.bumps, dtype=float).T if params.bumps else None
        self._bump_inv_w2 = None if self._bumps is None else 1.0 / (self._bumps[3]
                                                                    * self._bumps[3])
        self._speed_slope = params.restitution_speed_slope_s_per_m
        self.shaped = bool(np.any(self._curvature != 0.0) or params.restitution_edge_loss > 0.0
                           or self._bumps is not None or self._speed_slope > 0.0)
        """Whether the contact depends on where (or how fast) the ball touches: a warp, bumps,
        a dead rim or a speed-dependent restitution."""
        self.reset(seed)

    _VIEWS = ("_quat", "_rotation", "_normal", "_rotvec", "_axis", "_surface", "_shifted",
              "_geom_quat", "_geom_pos", "_solref")

    def _bind_views(self) -> None:
        """Buffers MuJoCo's quaternion functions write into, and views of the model's rows
        that :meth:`apply_at` sets: it runs on every tick the ball is near the paddle, and
        each attribute access of MjModel makes a new numpy view."""
        m, geom = self._physics.model, self._physics.paddle_geom
        self._quat, self._rotation = np.empty(4), np.empty(9)
        self._normal = self._rotation.reshape(3, 3)[:, 2]  # a strided view, as it was made
        self._rotvec, self._axis = np.zeros(3), np.empty(3)
        self._surface, self._shifted = np.empty(3), np.empty(3)
        self._geom_quat = m.geom_quat[geom]
        self._geom_pos = m.geom_pos[geom]
        self._solref = m.pair_solref[self._physics.ball_paddle_pair]

    def reset(self, seed: np.random.SeedSequence | int) -> None:
        """Start a run: a new generator for the impacts' draws, and the first impact's draw."""
        self._rng = np.random.default_rng(seed)
        self.draw()

    def draw(self) -> None:
        """Draw the next impact's restitution, e ~ N(e, std) clipped to RESTITUTION_RANGE (the
        range a world may configure: a tail draw stays a ball the world could ask for), and its
        normal tilt (t_x, t_y) ~ N(0, tilt_std) rad; pose the contact for a touch at the
        paddle centre."""
        p = self.params
        self._drawn_restitution = float(np.clip(self._rng.normal(p.restitution,
                                                                 p.restitution_std),
                                                *RESTITUTION_RANGE))
        self._drawn_tilt = self._rng.normal(0.0, p.surface_tilt_std_rad, 2).tolist()
        self.apply_at(0.0, 0.0)

    def shape_under_ball(self) -> None:
        """Pose the contact for the paddle point under the approaching ball (clamped to the
        paddle's face); nothing once the ball is below the surface plane (past it, a miss:
        it cannot meet the face any more)."""
        physics = self._physics
        local = physics.ball_in_paddle_frame()
        if local[2] < 0.0:
            return
        half = self._half_m
        speed = None
        if self._speed_slope > 0.0:
            position, velocity = physics.ball_state()
            speed = abs(float(physics.paddle_normal()
                              @ (velocity - physics.paddle_point_velocity(position))))
        self.apply_at(min(max(float(local[0]), -half), half),
                      min(max(float(local[1]), -half), half), normal_speed_mps=speed)

    def bump_height_and_slope(self, x_m: float, y_m: float) -> tuple[float, float, float]:
        """The bumps' height h_b (m) at (x, y) and its slopes (dh_b/dx, dh_b/dy):

            h_b = sum_i a_i g_i,  dh_b/dx = -sum_i a_i g_i (x - c_ix) / w_i^2,
            g_i = exp(-((x - c_ix)^2 + (y - c_iy)^2) / (2 w_i^2))

        (0, 0, 0) on a paddle without bumps."""
        if self._bumps is None:
            return 0.0, 0.0, 0.0
        cx, cy, a, _ = self._bumps
        dx, dy = x_m - cx, y_m - cy
        inv_w2 = self._bump_inv_w2
        ag = a * np.exp(-0.5 * (dx * dx + dy * dy) * inv_w2)
        return (float(ag.sum()), float(-(ag * dx * inv_w2).sum()),
                float(-(ag * dy * inv_w2).sum()))

    def apply_at(self, x_m: float, y_m: float, *,
                 normal_speed_mps: float | None = None) -> None:
        """Set the contact for a touch at (x, y) on the paddle (paddle body frame, m), by a
        ball approaching at ``normal_speed_mps`` (None: the reference speed, e undrifted).

        The surface there is the tangent plane of the (possibly warped) paddle: its normal is
        tilted from the paddle's by the random tilt plus the surface's slope (module
        docstring), and the plane passes through the surface point (x, y, h(x, y)).
        """
        # Python floats and preallocated arrays where the old code made numpy scalars and
        # new arrays: the same operations in the same order (the dot products still numpy's,
        # on arrays of the same layout), so the same numbers to the bit.
        p = self.params
        cx, cy = self._curvature_xy
        half = self._half_m
        e = self._drawn_restitution
        if normal_speed_mps is not None:
            e = min(max(e - self._speed_slope * (normal_speed_mps
                                                 - p.restitution_reference_speed_mps),
                        RESTITUTION_RANGE[0]), RESTITUTION_RANGE[1])
        e = max(e - p.restitution_edge_loss * (x_m * x_m + y_m * y_m)
                / (half * half), MIN_CONTACT_RESTITUTION)
        self._solref[1] = -restitution_damping(e, p.contact_stiffness)
        tilt_x, tilt_y = self._drawn_tilt
        if self._bumps is None:
            bump_height = 0.0
            rotvec_x = tilt_x + math.atan(cy * y_m)
            rotvec_y = tilt_y - math.atan(cx * x_m)
        else:
            bump_height, slope_x, slope_y = self.bump_height_and_slope(x_m, y_m)
            rotvec_x = tilt_x + math.atan(cy * y_m + slope_y)
            rotvec_y = tilt_y - math.atan(cx * x_m + slope_x)
        rotvec = self._rotvec  # its z stays 0
        rotvec[0], rotvec[1] = rotvec_x, rotvec_y
        # |rotvec| as np.linalg.norm computes it (sqrt of the dot product), minus its wrapper.
        angle = math.sqrt(rotvec.dot(rotvec))
        quat, rotation, out = self._quat, self._rotation, self._geom_quat
        np.divide(rotvec, max(angle, TINY_ANGLE_RAD), out=self._axis)
        mujoco.mju_axisAngle2Quat(quat, self._axis, angle)
        mujoco.mju_mulQuat(out, quat, self._paddle_quat)  # into the model's geom_quat
        if self.shaped:
            # Move the box along its normal so that its top face is the tangent plane.
            mujoco.mju_quat2Mat(rotation, out)
            normal = self._normal
            surface = self._surface
            pos = self._paddle_geom_pos
            surface[0] = x_m - pos[0]
            surface[1] = y_m - pos[1]
            surface[2] = (0.5 * (cx * x_m * x_m + cy * y_m * y_m) + bump_height) - pos[2]
            shift = float(normal @ surface) - 0.5 * p.thickness_m
            np.multiply(normal, shift, out=self._shifted)
            np.add(pos, self._shifted, out=self._geom_pos)
        self.restitution = e
        self.tilt_rad = (rotvec_x, rotvec_y)
