"""The lab's true cameras: pinhole and orthographic projection, binary images, frame timing."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from juggler import geometry
from juggler.world.camera import TrueCamera, centroid_px
from juggler.world.lab import Lab
from juggler.world.params import CameraParams, WorldParams, load_world

G = 9.81
CENTROID_MAX_OFFSET_PX = 0.32
"""Bound on |centroid of the rendered disc - projected ball centre| per axis. The ball is a
disc of radius ~3.4-3.9 px, so which edge pixels' centres fall inside it moves the centroid:
over 40 000 random in-view positions the largest offset measured was 0.237 px (ideal,
orthographic) and 0.309 px (lab1989, perspective, smaller disc at the far side); the seeded
sample of this test reaches 0.230 / 0.300 px. The sphere's perspective silhouette is an ellipse
whose centre is off the projected centre by only ~(r/Z)^2 of the image offset, < 0.01 px."""
CENTROID_MAX_MEAN_PX = 0.02
"""Bound on the mean signed offset over the sample: quantization averages out, a convention
error (pixel centres at index instead of index + 0.5, a flipped axis) would not."""


def _cameras(params: WorldParams) -> list[TrueCamera]:
    return [TrueCamera(name, params.cameras, params.ball_radius_m) for name in geometry.CAMERAS]


def _random_points(n: int, seed: int) -> np.ndarray:
    """Ball centres over the paddle, from just above it to above the release height."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n),
                            rng.uniform(0.1, 1.7, n)])


def _pinhole(camera: TrueCamera, cams: CameraParams, point: np.ndarray) -> np.ndarray:
    """u = cx + f X/Z, v = cy + f Y/Z (perspective) or cx + X/s (orthographic), written out
    from the camera's centre and axes; f and s come from the world parameters."""
    d = np.asarray(point, dtype=float) - camera.centre_m
    right, down, forward = (camera.rotation[:, i] for i in range(3))
    x, y, z = (sum(d[k] * axis[k] for k in range(3)) for axis in (right, down, forward))
    half = cams.resolution_px / 2
    if cams.projection == "perspective":
        f = half * cams.distance_m / (cams.field_of_view_m / 2)
        return np.array([half + f * x / z, half + f * y / z])
    s = cams.field_of_view_m / cams.resolution_px
    return np.array([half + x / s, half + y / s])


@pytest.mark.parametrize("world", ["ideal", "lab1989"])
def test_camera_projection_matches_pinhole_model(world: str) -> None:
    """TrueCamera.project agrees with the pinhole (or orthographic) model within 0.1 px."""
    params = load_world(world)
    for camera in _cameras(params):
        for point in _random_points(50, seed=1):
            np.testing.assert_allclose(camera.project(point),
                                       _pinhole(camera, params.cameras, point), atol=0.1)


def test_camera_nominal_orthographic_projection_by_hand() -> None:
    """Ideal camera x sits at (0, 5, 0.75) looking along -y, image right = -x, image down =
    -z; with 2.2 m over 256 px the point (0.1, 0, 0.95) is 0.1 m left of and 0.2 m above the
    image centre. Camera y at (5, 0, 0.75) sees +y to the right."""
    params = load_world("ideal")
    cam_x, cam_y = _cameras(params)
    s = 2.2 / 256
    np.testing.assert_allclose(cam_x.project(np.array([0.1, 0.0, 0.95])),
                               [128 - 0.1 / s, 128 - 0.2 / s], atol=1e-9)
    np.testing.assert_allclose(cam_y.project(np.array([0.0, 0.1, 0.95])),
                               [128 + 0.1 / s, 128 - 0.2 / s], atol=1e-9)


def test_camera_pose_error_applied_as_documented() -> None:
    """lab1989's cameras: centre = nominal + position error, R = R_nominal Rz(roll) Rx(pitch)
    Ry(yaw), a proper rotation."""
    params = load_world("lab1989")
    errors = {"x": params.cameras.pose_error_x_camera, "y": params.cameras.pose_error_y_camera}
    for camera in _cameras(params):
        centre, rotation = geometry.camera_nominal_pose(camera.name)
        error = np.asarray(errors[camera.name])
        assert np.any(error != 0.0)
        np.testing.assert_allclose(camera.centre_m, centre + error[:3], atol=1e-12)
        roll, pitch, yaw = error[3:]
        expected = (rotation @ geometry.rot_z(roll) @ geometry.rot_x(pitch)
                    @ geometry.rot_y(yaw))
        np.testing.assert_allclose(camera.rotation, expected, atol=1e-12)
        np.testing.assert_allclose(camera.rotation.T @ camera.rotation, np.eye(3), atol=1e-12)
        assert np.linalg.det(camera.rotation) == pytest.approx(1.0)


@pytest.mark.parametrize("world", ["ideal", "lab1989"])
def test_camera_centroid_of_rendered_ball_matches_projection(world: str) -> None:
    """The centroid of the noise-free binary image of the ball lies within
    CENTROID_MAX_OFFSET_PX of the projection of its centre, without bias."""
    params = load_world(world)
    offsets = []
    for camera in _cameras(params):
        for point in _random_points(500, seed=2):
            centroid = centroid_px(camera.render(point, None))
            assert centroid is not None, f"ball at {point} not seen by camera {camera.name}"
            offsets.append(centroid - camera.project(point))
    offsets = np.array(offsets)
    assert np.abs(offsets).max() < CENTROID_MAX_OFFSET_PX
    assert np.abs(offsets.mean(axis=0)).max() < CENTROID_MAX_MEAN_PX


def test_camera_render_ball_area_matches_disc() -> None:
    """The number of bright pixels is the disc's area pi R^2 (R = r / s px) within a few
    pixels, and a ball out of view gives a black image."""
    params = load_world("ideal")
    camera = _cameras(params)[0]
    radius_px = params.ball_radius_m / (params.cameras.field_of_view_m / 256)
    areas = [camera.render(p, None).sum() for p in _random_points(200, seed=3)]
    assert np.mean(areas) == pytest.approx(np.pi * radius_px**2, abs=1.0)
    assert not camera.render(np.array([0.0, 0.0, 5.0]), None).any()
    assert centroid_px(camera.render(np.array([0.0, 0.0, 5.0]), None)) is None


# --------------------------------------------------------------------------- frame timing
@pytest.fixture(scope="module")
def frames_lab1989() -> tuple[Lab, list[tuple[float, object]]]:
    """lab1989 run tick by tick for 1 s; each frame with the lab time of its delivery."""
    lab = Lab(load_world("lab1989"))
    lab.reset(0)
    delivered = []
    for _ in range(round(1.0 / lab.port.control_period_s)):
        for frame in lab.port.advance(1):
            delivered.append((lab.port.tick * lab.port.control_period_s, frame))
    return lab, delivered


def test_camera_frames_arrive_at_30_hz(frames_lab1989) -> None:
    """Each camera's stamps are 1/30 s apart (to the control tick); both cameras expose
    together; 1 s gives 30 frames per camera less those still in flight (latency 17 ms)."""
    lab, delivered = frames_lab1989
    dt = lab.port.control_period_s
    period = 1.0 / lab.params.cameras.frame_rate_hz
    assert period == pytest.approx(1 / 30)
    stamps = {name: np.array([f.timestamp_s for _, f in delivered if f.camera == name])
              for name in geometry.CAMERAS}
    np.testing.assert_array_equal(stamps["x"], stamps["y"])
    assert len(stamps["x"]) == 30
    gaps = np.diff(stamps["x"])
    assert np.all(np.abs(gaps - period) <= dt)
    assert stamps["x"][0] - lab.params.cameras.timestamp_offset_s == pytest.approx(0.0, abs=dt)
    for _, frame in delivered:
        assert frame.image.shape == (256, 256) and frame.image.dtype == bool


def test_camera_frames_delivered_after_latency(frames_lab1989) -> None:
    """A frame stamped t is delivered at t - timestamp_offset + latency at the earliest, and
    within the following control tick."""
    lab, delivered = frames_lab1989
    cams = lab.params.cameras
    assert cams.latency_s > 0.0 and cams.timestamp_offset_s != 0.0  # lab1989 has both
    dt = lab.port.control_period_s
    for delivery_s, frame in delivered:
        exposure_s = frame.timestamp_s - cams.timestamp_offset_s
        assert delivery_s >= exposure_s + cams.latency_s - 1e-9
        assert delivery_s < exposure_s + cams.latency_s + dt + 1e-9


def test_camera_advance_until_frame_stops_at_delivery() -> None:
    """advance_until_frame returns at the first tick a frame is due, with that frame."""
    lab = Lab(load_world("lab1989"))
    cams, dt = lab.params.cameras, lab.port.control_period_s
    for _ in range(3):
        frames = lab.port.advance_until_frame(1000)
        assert {f.camera for f in frames} == set(geometry.CAMERAS)
        lateness = lab.port.tick * dt - (frames[0].timestamp_s - cams.timestamp_offset_s
                                         + cams.latency_s)
        assert -1e-9 <= lateness < dt


def test_camera_frame_shows_ball_at_exposure_time() -> None:
    """A frame's image shows the ball where it was at exposure (stamp - offset), not at
    delivery nor at the stamp: ideal world with 17 ms latency and a 10 ms stamp error, the
    ball falling from 1.5 m (3 m/s at 0.3 s: 5 cm = 6 px per 17 ms, 3.5 px per 10 ms)."""
    ideal = load_world("ideal")
    cams = dataclasses.replace(ideal.cameras, latency_s=0.017, timestamp_offset_s=0.01)
    lab = Lab(dataclasses.replace(ideal, cameras=cams))
    cameras = {c.name: c for c in lab.cameras}
    z0 = ideal.release.height_m
    checked = 0
    while lab.port.tick * lab.port.control_period_s < 0.5:
        for frame in lab.port.advance(7):
            t = frame.timestamp_s - cams.timestamp_offset_s
            ball = np.array([0.0, 0.0, z0 - 0.5 * G * t * t])
            offset = centroid_px(frame.image) - cameras[frame.camera].project(ball)
            # quantization (CENTROID_MAX_OFFSET_PX) + the integrator's lag, < 0.1 px here;
            # measured at most 0.24 px, against up to 5 px for the ball at the stamp time
            assert np.abs(offset).max() < CENTROID_MAX_OFFSET_PX + 0.1
            checked += 1
    assert checked >= 2 * 14


def _distorted_camera(projection: str, k: tuple[float, float]) -> tuple[TrueCamera, TrueCamera]:
    """The x camera of the ideal world with ``projection``, without and with distortion k."""
    cams = dataclasses.replace(load_world("ideal").cameras, projection=projection)
    radius = geometry.BALL_DIAMETER_M / 2
    return (TrueCamera("x", cams, radius),
            TrueCamera("x", dataclasses.replace(cams, radial_distortion=k), radius))


@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
def test_camera_distortion_moves_a_point_by_the_radial_formula(projection: str) -> None:
    """A point's pixel displacement is (u - c) (k1 r^2 + k2 r^4), r = |u - c| / f,
    f = (H/2) D / (V/2), to 1e-9 px; the principal point does not move."""
    k1, k2 = 0.2, -0.3
    plain, lens = _distorted_camera(projection, (k1, k2))
    cams = lens.params
    f = 0.5 * cams.resolution_px * cams.distance_m / (0.5 * cams.field_of_view_m)
    centre = np.full(2, 0.5 * cams.resolution_px)
    for point in _random_points(20, seed=3):
        offset = plain.project(point) - centre
        r2 = float(offset @ offset) / f**2
        expected = offset * (k1 * r2 + k2 * r2 * r2)
        np.testing.assert_allclose(lens.project(point) - plain.project(point), expected,
                                   atol=1e-9)
    on_axis = plain.centre_m + 3.0 * plain.rotation[:, 2]
    np.testing.assert_allclose(lens.project(on_axis), centre, atol=1e-9)


@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
def test_camera_distorted_render_centroid_follows_the_distorted_projection(
        projection: str) -> None:
    """The rasterizer images each pixel through the inverse distortion: the rendered ball's
    centroid is at the distorted projection (CENTROID_MAX_OFFSET_PX), and with a strong
    lens (k1 = 1: up to 2 px at these points) it is well away from the undistorted one."""
    plain, lens = _distorted_camera(projection, (1.0, 0.5))
    moved = []
    for point in _random_points(40, seed=4):
        image = lens.render(point, None)
        c = centroid_px(image)
        if c is None:
            continue
        assert np.abs(c - lens.project(point)).max() < CENTROID_MAX_OFFSET_PX
        moved.append(np.abs(lens.project(point) - plain.project(point)).max())
    assert len(moved) > 30 and max(moved) > 1.0


@pytest.mark.parametrize("k", [(1.0, 1.0), (1.0, 0.5), (-0.3, 0.1), (0.01, 0.0)])
def test_undistort_inverts_distort_over_the_image(k) -> None:
    """Over lab1989's image, out to its corners (each pixel centre is a distorted point the
    rasterizer undistorts): distort(undistort(q)) = q to under 1e-4 px
    (UNDISTORT_ITERATIONS), and along a ray the inverse agrees with a root finder's."""
    from scipy.optimize import brentq

    from juggler.world.camera import distort, undistort

    k1, k2 = k
    camera = TrueCamera("x", load_world("lab1989").cameras, 0.032)
    focal_px, half = camera.distortion_focal_px, 0.5 * camera.resolution_px
    grid = np.linspace(-half, half, 17) / focal_px
    x_d, y_d = np.meshgrid(grid, grid)
    x, y = undistort(x_d, y_d, k1, k2)
    x_back, y_back = distort(x, y, k1, k2)
    assert max(np.abs(x_back - x_d).max(), np.abs(y_back - y_d).max()) * focal_px < 1e-4
    # along a ray to the corner: the undistorted radius r solves r (1 + k1 r^2 + k2 r^4) = r_d
    r_d = math.hypot(grid[-1], grid[-1])
    r = brentq(lambda r: r * (1.0 + k1 * r * r + k2 * r**4) - r_d, 0.0, 1.0, xtol=1e-14)
    assert math.hypot(x[-1, -1], y[-1, -1]) * focal_px == pytest.approx(r * focal_px, abs=1e-4)


def test_camera_distortion_is_refused_with_the_opengl_renderer() -> None:
    cams = load_world("ideal").cameras
    with pytest.raises(ValueError, match="radial_distortion"):
        dataclasses.replace(cams, renderer="mujoco", radial_distortion=(0.1, 0.0))


def _brute_force_image(camera: TrueCamera, point: np.ndarray) -> np.ndarray:
    """The ball's noiseless image, pixel by pixel over the whole frame: the undistorted ray of
    each pixel centre (perspective: through the camera centre; orthographic: along the axis)
    and whether it passes within one ball radius of the ball's centre."""
    n = camera.resolution_px
    centre = camera.to_camera(point)
    jj, ii = np.meshgrid(np.arange(n) + 0.5 - n / 2, np.arange(n) + 0.5 - n / 2)
    fd = camera.distortion_focal_px
    x, y = jj / fd, ii / fd
    if camera.distorted:
        from juggler.world.camera import undistort

        x, y = undistort(x, y, camera.k1, camera.k2)
    if camera.perspective:
        rays = np.stack([x * fd / camera.focal_px, y * fd / camera.focal_px, np.ones_like(x)],
                        axis=-1)
        rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
        along = rays @ centre
        distance = np.sqrt(np.maximum(centre @ centre - along**2, 0.0))
    else:
        s = camera.metres_per_px
        distance = np.hypot(x * fd * s - centre[0], y * fd * s - centre[1])
    return distance < camera.ball_radius_m


@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
@pytest.mark.parametrize("k", [(0.0, 0.0), (-0.15, 0.0), (1.0, 0.5)])
def test_camera_render_matches_a_whole_frame_brute_force(projection: str, k) -> None:
    """The rasterizer (per-pixel rays made once per camera, a box around the ball per frame)
    makes the image a whole-frame, pixel-by-pixel ray test makes; the second frame of a
    camera (its rays kept) as well as its first."""
    _, camera = _distorted_camera(projection, k)
    differing = []
    for point in _random_points(30, seed=7):
        image = camera.render(point, None)
        expected = _brute_force_image(camera, point)
        # A pixel centre within rounding of the silhouette may go either way.
        differing.append(int((image != expected).sum()))
        assert image.sum() > 10 or not expected.any()
    assert sum(differing) <= 2, differing
