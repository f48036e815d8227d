"""The robot's vision model against the world's true cameras.

The robot locates the ball from the centroids of the two binary images with the nominal
**orthographic** camera model (``juggler.robot.vision.Vision``). In the ideal world the true
cameras are exactly that model, so the only error left is pixel quantisation of the centroid
(8.6 mm pixels, the ball 7.4 px across); in ``lab1989`` the true cameras have
perspective and pose errors that the model does not know, a real imperfection of the 1989 lab.

Frames are rendered without sensor noise (``rng=None``) so the comparison isolates the
projection model.

Measured (grid x, y in [-0.5, 0.5] m, z in [0, 1.6] m, 5 x 5 x 5 points):
ideal world max 1.95 mm, mean 1.24 mm (50 random points in a wider box: max 2.11 mm);
lab1989 max 122 mm, median 48 mm, mean 54 mm; 37 mm at the landing point (0, 0, r) and 35 mm
at (0, 0, 1 m), so the lab1989 robot misjudges even a ball over the paddle centre by ~4 cm.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from juggler.robot.config import RobotConfig
from juggler.robot.vision import Vision, centroid_px
from juggler.world import camera as world_camera
from juggler.world.lab import Lab

GRID = np.array(list(itertools.product(np.linspace(-0.5, 0.5, 5), np.linspace(-0.5, 0.5, 5),
                                       np.linspace(0.0, 1.6, 5))))


@pytest.fixture(scope="module")
def vision() -> Vision:
    return Vision(RobotConfig())


def _located_errors(lab: Lab, vision: Vision, points: np.ndarray) -> np.ndarray:
    """|Vision.locate(centroids of rendered frames) - true position| (m) for each point."""
    errors = []
    for p in points:
        centroids = {cam.name: centroid_px(cam.render(p, None)) for cam in lab.cameras}
        assert all(c is not None for c in centroids.values()), f"ball not seen at {p}"
        errors.append(np.linalg.norm(vision.locate(centroids) - p))
    return np.array(errors)


def test_vision_ideal_world_locates_ball_within_3mm(ideal_lab: Lab, vision: Vision) -> None:
    """Orthographic true cameras without pose error: within 3 mm over the whole grid (measured
    max 1.95 mm: centroid quantisation only)."""
    errors = _located_errors(ideal_lab, vision, GRID)
    assert errors.max() < 0.003, f"max error {errors.max() * 1e3:.2f} mm"
    assert errors.mean() < 0.0015  # measured 1.24 mm


def test_vision_ideal_world_error_is_below_one_pixel_everywhere(ideal_lab: Lab,
                                                                vision: Vision) -> None:
    """Finer check off the grid: 50 pseudo-random points in the view, each within a third of
    a pixel (2.9 mm) of the truth (measured max 2.11 mm)."""
    rng = np.random.default_rng(7)
    points = rng.uniform((-0.8, -0.8, -0.2), (0.8, 0.8, 1.7), size=(50, 3))
    errors = _located_errors(ideal_lab, vision, points)
    pixel = RobotConfig().camera_field_of_view_m / RobotConfig().camera_resolution_px
    assert errors.max() < pixel / 3.0, f"max error {errors.max() * 1e3:.2f} mm"


def test_vision_lab1989_perspective_and_pose_errors_exceed_5mm(lab1989_lab: Lab,
                                                               vision: Vision) -> None:
    """The robot's orthographic model is wrong in lab1989: the error exceeds 5 mm somewhere
    (measured max 122 mm, median 48 mm over the grid) and is much larger than in the ideal
    world, yet still bounded (the ball is found within 0.2 m)."""
    errors = _located_errors(lab1989_lab, vision, GRID)
    assert errors.max() > 0.005
    assert np.median(errors) > 0.02
    assert errors.max() < 0.2


def test_vision_add_frame_pairs_both_cameras_of_an_instant(ideal_lab: Lab,
                                                           vision: Vision) -> None:
    """Frames delivered by the port: the pair of one exposure gives one position, equal to
    locating their centroids, and within 3 mm of the ball's true position then."""
    ideal_lab.reset(0)
    vision.reset()
    seen = []
    while len(seen) < 3:
        frames = ideal_lab.port.advance_until_frame(100)
        assert {f.camera for f in frames} == {"x", "y"}
        results = [vision.add_frame(f) for f in frames]
        assert results[0] is None and results[1] is not None
        seen.append(results[1])
    t, p = seen[-1]
    # The ideal world has no latency: the last exposure is the current tick's instant.
    assert t == pytest.approx(ideal_lab.truth.time_s, abs=ideal_lab.control_period_s)
    true_p = ideal_lab.truth.ball_position_m()
    v = ideal_lab.truth.ball_velocity_mps()
    dt = ideal_lab.truth.time_s - t
    at_exposure = true_p - v * dt
    assert np.linalg.norm(p - at_exposure) < 0.003


def test_centroid_is_the_mean_of_the_bright_pixels_to_the_last_bit() -> None:
    """The counting centroid equals the mean of the bright pixels' indices exactly (so a faster
    centroid changes no result), and an empty image has none."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        image = np.zeros((256, 256), dtype=bool)
        i, j = rng.integers(0, 250, 2)
        h, w = rng.integers(1, 40, 2)
        block = image[i:i + h, j:j + w]
        block[...] = rng.random(block.shape) < 0.8
        block[0, 0] = True
        rows, cols = np.nonzero(image)
        expected = np.array([cols.mean() + 0.5, rows.mean() + 0.5])
        assert np.array_equal(centroid_px(image), expected)
    assert centroid_px(np.zeros((256, 256), dtype=bool)) is None


def test_vision_robot_centroid_equals_the_worlds() -> None:
    """The robot's fast centroid (sums per row and column) against the world's obvious one
    (mean of the bright pixel centres): the same to 1e-12 px on random images, both None on a
    black one. They are two implementations on purpose: neither half imports the other."""
    rng = np.random.default_rng(5)
    for _ in range(100):
        image = rng.random((48, 64)) < rng.uniform(0.0, 0.05)
        robot, world = centroid_px(image), world_camera.centroid_px(image)
        assert (robot is None) == (world is None)
        if robot is not None:
            np.testing.assert_allclose(robot, world, rtol=0, atol=1e-12)
    assert centroid_px(np.zeros((8, 8), bool)) is None
    assert world_camera.centroid_px(np.zeros((8, 8), bool)) is None


@pytest.mark.parametrize("resolution_px", [128, 512])
def test_vision_reads_the_pixels_per_side_off_its_images(resolution_px: int) -> None:
    """Cameras of another resolution: the robot scaled their centroids as 256-px images and
    placed the ball a metre off (no hit at 128 or 512 px); the images say their size."""
    from juggler.experiments.juggle import juggle
    from juggler.experiments.parallel import Executor
    from juggler.interface import CameraFrame
    from juggler.learning import NoLearner
    from juggler.world.params import apply_settings, load_world

    world = apply_settings(load_world("ideal"), (f"cameras.resolution_px={resolution_px}",))
    runs = juggle(world, NoLearner, runs=2, max_hits=5, seed=0, executor=Executor(1))
    assert [run.hits for run in runs] == [5, 5]
    vision = Vision(RobotConfig())
    frame = CameraFrame("x", 0.0, np.zeros((resolution_px, resolution_px), dtype=bool))
    vision.add_frame(frame)
    assert vision.metres_per_px == RobotConfig().camera_field_of_view_m / resolution_px
