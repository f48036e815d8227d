"""The lab's true cameras: pinhole (or orthographic) projection and binary image formation.

Each camera is an electronically shuttered video camera whose frames are thresholded into
binary images (white ball on black), as the paper's Datacube system did. The **true** camera
has pose errors and, in ``lab1989``, perspective; the robot's vision model knows only the
nominal orthographic camera.

Image coordinates: pixel ``(row i, column j)`` covers ``[j, j+1) x [i, i+1)`` in continuous
image coordinates ``(u, v)``, so a pixel's centre is at ``(j + 0.5, i + 0.5)``. The principal
point is the image centre ``(W/2, H/2)``.

Perspective:   u = cx + f X/Z,  v = cy + f Y/Z,  f = (H/2) / tan(fovy/2) = (H/2) D / (V/2)
Orthographic:  u = cx + X/s,    v = cy + Y/s,    s = V / H  (metres per pixel)

where (X, Y, Z) is the point in camera coordinates (image right, image down, forward), D the
camera distance and V the vertical field of view at the paddle centre (m).

Radial lens distortion (``radial_distortion`` = (k1, k2); the robot's model has none) moves
each image point along its ray from the principal point, in normalized image coordinates
x = (u - cx) / f, y = (v - cy) / f (f as above, for either projection):

    x_d = x (1 + k1 r^2 + k2 r^4),  y_d = y (1 + k1 r^2 + k2 r^4),  r^2 = x^2 + y^2

The rasterizer asks, for each pixel centre (x_d, y_d), which undistorted ray it sees: the
inverse by fixed-point iteration x = x_d / (1 + k1 r^2 + k2 r^4), r from the last iterate
(UNDISTORT_ITERATIONS; it contracts by ~3 |k1| r^2, under 0.4 over the image for |k| <= 1).
"""

from __future__ import annotations

import math
import os

import numpy as np

from juggler import geometry
from juggler.world.params import CameraParams

UNDISTORT_ITERATIONS = 8
"""Fixed-point iterations of the inverse distortion. At the image corner (r ~ 0.35, the
field of view at 5 m) with k1 = k2 = 1 each step shrinks the error ~2.7x, so 8 steps leave
under 1e-4 px; a typical lens (|k1 r^2| ~ 0.01) converges to rounding in four."""


def distort(x: np.ndarray, y: np.ndarray, k1: float, k2: float) -> tuple[np.ndarray, np.ndarray]:
    """Radially distort normalized image coordinates: (x, y) (1 + k1 r^2 + k2 r^4)."""
    r2 = x * x + y * y
    scale = 1.0 + r2 * (k1 + k2 * r2)
    return x * scale, y * scale


def undistort(x_d: np.ndarray, y_d: np.ndarray, k1: float,
              k2: float) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of :func:`distort`, by UNDISTORT_ITERATIONS fixed-point steps."""
    x, y = x_d, y_d
    for _ in range(UNDISTORT_ITERATIONS):
        r2 = x * x + y * y
        scale = 1.0 + r2 * (k1 + k2 * r2)
        x, y = x_d / scale, y_d / scale
    return x, y


def centroid_px(image: np.ndarray) -> np.ndarray | None:
    """Centroid (u, v), px, of a binary image's bright pixels, or None if there are none:
    the mean of their pixel centres, (j + 0.5, i + 0.5) for pixel (row i, column j).

    The world's own, for ground-truth evaluation of what the cameras deliver; the robot keeps
    its own (``juggler.robot.vision``), and neither may import the other's.
    """
    rows, cols = np.nonzero(image)
    if rows.size == 0:
        return None
    return np.array([cols.mean() + 0.5, rows.mean() + 0.5])


def _box(grid: np.ndarray, i0: int, i1: int, j0: int, j1: int) -> np.ndarray:
    """Rows i0:i1 and columns j0:j1 of a per-pixel grid, which may be a broadcast row (1, n)
    or column (n, 1)."""
    rows = slice(None) if grid.shape[0] == 1 else slice(i0, i1)
    cols = slice(None) if grid.shape[1] == 1 else slice(j0, j1)
    return grid[rows, cols]


def error_rotation(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Rotation of a camera's pose error in its own frame: roll about the optical axis, pitch
    about image-right, yaw about image-down (``R = Rz(roll) Rx(pitch) Ry(yaw)``)."""
    return geometry.rot_z(roll_rad) @ geometry.rot_x(pitch_rad) @ geometry.rot_y(yaw_rad)


class TrueCamera:
    """A camera of the lab as it really is: nominal pose plus pose error, true projection."""

    def __init__(self, name: str, params: CameraParams, ball_radius_m: float) -> None:
        self.name = name
        self.params = params
        self.ball_radius_m = ball_radius_m
        self.resolution_px = params.resolution_px
        error = params.pose_error_x_camera if name == "x" else params.pose_error_y_camera
        nominal_centre, nominal_rotation = geometry.camera_nominal_pose(name)
        # The nominal pose is scaled to this world's camera distance and height.
        direction = nominal_centre.copy()
        direction[2] = 0.0
        direction *= params.distance_m / np.linalg.norm(direction)
        direction[2] = params.height_m
        self.centre_m = direction + np.asarray(error[:3])
        self.rotation = nominal_rotation @ error_rotation(*error[3:])
        self.perspective = params.projection == "perspective"
        half = 0.5 * params.resolution_px
        self.principal_point_px = np.array([half, half])
        self._half_px = half
        if self.perspective:
            self.focal_px = half * params.distance_m / (0.5 * params.field_of_view_m)
        else:
            self.metres_per_px = params.field_of_view_m / params.resolution_px
        self.k1, self.k2 = params.radial_distortion
        self.distorted = bool(self.k1 or self.k2)
        # The focal length that normalizes image coordinates for the distortion (both
        # projections: the perspective camera's own).
        self.distortion_focal_px = half * params.distance_m / (0.5 * params.field_of_view_m)
        self._rays: tuple[np.ndarray, ...] | None = None  # made on the first frame

    def to_camera(self, points_m: np.ndarray) -> np.ndarray:
        """Paddle coordinates (..., 3) -> camera coordinates (..., 3): (right, down, forward)."""
        return (np.asarray(points_m) - self.centre_m) @ self.rotation

    def project(self, points_m: np.ndarray) -> np.ndarray:
        """Image coordinates (u, v) in pixels of points in paddle coordinates (..., 3)."""
        c = self.to_camera(points_m)
        if self.perspective:
            offset = self.focal_px * c[..., :2] / c[..., 2:3]
        else:
            offset = c[..., :2] / self.metres_per_px
        if self.distorted:
            f = self.distortion_focal_px
            x_d, y_d = distort(offset[..., 0] / f, offset[..., 1] / f, self.k1, self.k2)
            offset = np.stack([x_d * f, y_d * f], axis=-1)
        return self.principal_point_px + offset

    def render(self, ball_centre_m: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """Binary image of the ball: exact ray-sphere test at each pixel centre.

        A pixel's brightness is ``clip(0.5 - d, 0, 1)`` where ``d`` is the signed distance in
        pixels from the pixel centre's ray to the ball's silhouette (an anti-aliased edge);
        sensor noise is added and the result thresholded at 0.5, so noise flips edge pixels.
        Only a box around the ball is computed: the background is black.
        """
        n = self.resolution_px
        image = np.zeros((n, n), dtype=bool)
        centre_c = self.to_camera(ball_centre_m)
        cx, cy, cz = centre_c.tolist()
        if self.perspective and cz <= self.ball_radius_m:
            return image
        # The projection of :meth:`project`, on the camera coordinates already at hand (the
        # same floating-point operations, so the same image to the bit); a frame is rendered
        # 60 times a simulated second, and numpy calls on 3-vectors cost a microsecond each
        # (and numpy scalars ten times a float's arithmetic).
        u0 = v0 = self._half_px
        if self.perspective:
            f = self.focal_px
            centre_u, centre_v = u0 + f * cx / cz, v0 + f * cy / cz
            radius_px = f * self.ball_radius_m / cz
        else:
            s = self.metres_per_px
            centre_u, centre_v = u0 + cx / s, v0 + cy / s
            radius_px = self.ball_radius_m / s
        if self.distorted:
            # The ball's outline moves with the distortion: its centre by the formula, its
            # size by at most the local stretch d(r (1 + k1 r^2 + k2 r^4))/dr (or the
            # tangential stretch 1 + k1 r^2 + k2 r^4), bounded over the ball's extent.
            fd = self.distortion_focal_px
            xn, yn = (centre_u - u0) / fd, (centre_v - v0) / fd
            xd, yd = distort(xn, yn, self.k1, self.k2)
            centre_u, centre_v = u0 + xd * fd, v0 + yd * fd
            r = math.hypot(xn, yn) + radius_px / fd
            stretch = 1.0 + 3.0 * abs(self.k1) * r * r + 5.0 * abs(self.k2) * r ** 4
            radius_px *= stretch
        margin = radius_px + 3.0
        j0 = max(math.floor(centre_u - margin), 0)
        j1 = min(math.ceil(centre_u + margin), n)
        i0 = max(math.floor(centre_v - margin), 0)
        i1 = min(math.ceil(centre_v + margin), n)
        if j0 >= j1 or i0 >= i1:
            return image
        rays = self._pixel_rays()
        if self.perspective:
            # Ray through a pixel centre: (a, b, 1), a = u/f, b = v/f; the ball centre C is at
            # distance sqrt(|C|^2 - (C.r)^2) from it, with C.r = (Cx a + Cy b + Cz)/|(a, b, 1)|.
            a, b, length = [_box(ray, i0, i1, j0, j1) for ray in rays]
            along = (cx * a + cy * b + cz) / length
            off_axis = np.sqrt(np.maximum(centre_c @ centre_c - along * along, 0.0))
            signed_px = (off_axis - self.ball_radius_m) * f / along
        else:
            us, vs = [_box(ray, i0, i1, j0, j1) for ray in rays]
            off_axis = np.hypot(us - cx, vs - cy)
            signed_px = (off_axis - self.ball_radius_m) / s
        if rng is None or self.params.pixel_noise_std == 0.0:
            bright = signed_px < 0.0
        else:
            # clip(x, 0, 1) as min(max(x, 0), 1), numpy's own definition, minus its wrapper.
            level = np.minimum(np.maximum(0.5 - signed_px, 0.0), 1.0)
            level += rng.normal(0.0, self.params.pixel_noise_std, size=level.shape)
            bright = level > 0.5
        image[i0:i1, j0:j1] = bright
        return image

    def _pixel_rays(self) -> tuple[np.ndarray, ...]:
        """Each pixel centre's ray, over the whole image, made on the first frame and kept:
        they depend on the camera alone, and the undistortion's fixed point alone is ~50
        numpy operations a frame.

        With u = j + 1/2 - u0, v = i + 1/2 - v0 (undistorted first, if the lens distorts:
        (u, v) = f_d undistort(u / f_d, v / f_d)), a perspective camera's rays are
        ``(a, b, |(a, b, 1)|)`` with a = u / f, b = v / f, an orthographic camera's their
        offsets ``(u s, v s)`` in metres. Row and column broadcast, as (1, n) and (n, 1)
        arrays, where no lens couples them; slicing gives each frame's box the numbers a
        computation on the box alone would give, to the bit.
        """
        if self._rays is not None:
            return self._rays
        n = self.resolution_px
        u0, v0 = self.principal_point_px
        u = (np.arange(n) + (0.5 - u0))[None, :]
        v = (np.arange(n) + (0.5 - v0))[:, None]
        if self.distorted:
            # Each pixel centre sees the undistorted ray through undistort(its coordinates).
            fd = self.distortion_focal_px
            un, vn = undistort(u / fd, v / fd, self.k1, self.k2)
            u, v = un * fd, vn * fd
        if self.perspective:
            a, b = u / self.focal_px, v / self.focal_px
            self._rays = (a, b, np.sqrt(a * a + b * b + 1.0))
        else:
            self._rays = (u * self.metres_per_px, v * self.metres_per_px)
        return self._rays

    def mjcf_attributes(self) -> dict[str, str]:
        """Attributes of a MuJoCo ``<camera>`` with this true pose and projection.

        MuJoCo cameras look along their -z axis with +y up, so their x axis is image-right
        and their y axis is image-up (the negative of image-down).
        """
        right = self.rotation[:, 0]
        up = -self.rotation[:, 1]
        attrs = {
            "pos": " ".join(f"{x:.9g}" for x in self.centre_m),
            "xyaxes": " ".join(f"{x:.9g}" for x in (*right, *up)),
        }
        if self.perspective:
            half = 0.5 * self.params.field_of_view_m / self.params.distance_m
            attrs["fovy"] = f"{np.degrees(2.0 * np.arctan(half)):.9g}"
        else:
            attrs["projection"] = "orthographic"
            attrs["fovy"] = f"{self.params.field_of_view_m:.9g}"
        return attrs


_OPENGL_PID: int | None = None
"""The process that made juggler's first OpenGL context (None: none yet)."""

FORKED_OPENGL = (
    "cannot render: this process was forked from one that had already made an OpenGL "
    "context, and MuJoCo's renderer hangs in such a child; start the workers with 'spawn' or "
    "'forkserver' (gymnasium.vector.AsyncVectorEnv(..., context='spawn'))")


class ForkedOpenGLError(RuntimeError):
    """A renderer asked for in a child forked from a process with an OpenGL context."""


class OpenGLUnavailableError(RuntimeError):
    """``cameras.renderer = "mujoco"`` in a process where MuJoCo cannot make an OpenGL
    context (no ``MUJOCO_GL`` backend that works here)."""


def claim_opengl() -> None:
    """Called before each of juggler's renderers is made (the world's cameras, the video's
    scene, the Gymnasium environment's): raise :class:`ForkedOpenGLError` in a process
    forked (``os.fork``, multiprocessing's default on Linux) from one that had made an OpenGL
    context, where making another one hangs for ever instead of failing; else note this
    process as the one that makes them. A process spawned afresh starts with none."""
    global _OPENGL_PID
    pid = os.getpid()
    if _OPENGL_PID is not None and _OPENGL_PID != pid:
        raise ForkedOpenGLError(FORKED_OPENGL)
    _OPENGL_PID = pid


class MujocoFrameRenderer:
    """Frames from MuJoCo's OpenGL renderer (segmentation), thresholded to the ball's pixels.

    Optional and slow next to the analytic rasterizer; it needs an OpenGL context
    (``MUJOCO_GL=egl`` on a headless machine).
    """

    def __init__(self, model, resolution_px: int, ball_geom_id: int) -> None:
        import mujoco

        self._mujoco = mujoco
        claim_opengl()
        try:
            self.renderer = mujoco.Renderer(model, resolution_px, resolution_px)
        except Exception as exc:  # each backend fails its own way (FatalError, OpenGL.error)
            gl = os.environ.get("MUJOCO_GL") or "unset"
            first_line = next(iter(str(exc).strip().splitlines()), "")
            raise OpenGLUnavailableError(
                f"cameras.renderer = 'mujoco' cannot render: no OpenGL context (MUJOCO_GL is "
                f"{gl}; set MUJOCO_GL=egl, or osmesa where it is installed, or use the "
                f"default cameras.renderer = 'analytic'): {type(exc).__name__}: "
                f"{first_line}") from exc
        self.renderer.enable_segmentation_rendering()
        self.ball_geom_id = ball_geom_id

    def render(self, data, camera_name: str) -> np.ndarray:
        self.renderer.update_scene(data, camera=camera_name)
        seg = self.renderer.render()
        return (seg[..., 0] == self.ball_geom_id) & (seg[..., 1] == self._mujoco.mjtObj.mjOBJ_GEOM)

    def close(self) -> None:
        self.renderer.close()
