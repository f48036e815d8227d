"""MuJoCo's OpenGL renderer against the analytic rasterizer: same ball, same centroid.

Needs an OpenGL context (EGL headless; ``MUJOCO_GL`` is set in conftest.py before MuJoCo is
first imported); the tests skip with the reason when a ``mujoco.Renderer`` cannot be made.

Measured: at the six positions below the centroids differ by at most 0.089 px (most images
are identical; the others differ by one edge pixel). Over 200 random positions x 2 cameras
the largest difference was 0.141 px (lab1989, orthographic), 0.167 px (lab1989,
perspective), 0.166 px (ideal, orthographic) and 0.206 px (ideal, perspective), with no mean
offset (< 0.006 px): row order, pixel centres and the camera axes agree. The residual is
MuJoCo's tessellated sphere (28 slices, 16 stacks by default): its polygonal silhouette lies
inside the true circle (0.3 px less area on average); with ``<quality numslices="128"
numstacks="64"/>`` in the model's ``<visual>`` it drops to 0.085 px (ideal, 100 positions).
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from conftest import skip_without_gl

from juggler.interface import CameraFrame  # noqa: E402
from juggler.world.camera import centroid_px  # noqa: E402
from juggler.world.lab import Lab  # noqa: E402
from juggler.world.params import load_world  # noqa: E402

AGREEMENT_PX = 0.2

# Ball centres over the paddle, in view of both cameras, on the axis and far off it.
POSITIONS_M = [
    (0.0, 0.0, 0.75),
    (0.1, -0.2, 1.0),
    (-0.3, 0.25, 1.6),
    (0.4, 0.4, 0.2),
    (-0.45, -0.35, 0.5),
    (0.23, -0.41, 1.31),
]


_PROBE = """
import mujoco
model = mujoco.MjModel.from_xml_string(
    '<mujoco><worldbody><geom type="sphere" size="0.1"/></worldbody></mujoco>')
renderer = mujoco.Renderer(model, 32, 32)
renderer.render()
renderer.close()
"""


@pytest.fixture(scope="module")
def opengl() -> None:
    """Skip unless a mujoco.Renderer can be made and used. Probed in a child process first:
    a broken backend can crash the interpreter (GLFW without a display aborts), not raise."""
    gl = os.environ.get("MUJOCO_GL")
    probe = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                           timeout=120)
    if probe.returncode != 0:
        reason = (probe.stderr.strip().splitlines() or [f"exit status {probe.returncode}"])[-1]
        skip_without_gl(f"no OpenGL context for mujoco.Renderer (MUJOCO_GL={gl!r}): {reason}")
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><geom type="sphere" size="0.1"/></worldbody></mujoco>')
    try:
        mujoco.Renderer(model, 32, 32).close()
    except Exception as exc:  # noqa: BLE001 - any failure means no usable OpenGL here
        skip_without_gl(f"no OpenGL context for mujoco.Renderer (MUJOCO_GL={gl!r}): {exc}")


@pytest.fixture(scope="module", params=["perspective", "orthographic"])
def mujoco_lab(request: pytest.FixtureRequest, opengl: None) -> Lab:
    """lab1989 (pose errors included) rendered by MuJoCo, in either projection."""
    p = load_world("lab1989")
    cams = dataclasses.replace(p.cameras, renderer="mujoco", projection=request.param)
    lab = Lab(dataclasses.replace(p, cameras=cams))
    yield lab
    lab.close()


def _frames_of_ball_at(lab: Lab, position_m: tuple[float, float, float]) -> list[CameraFrame]:
    """The lab's first frames (exposed at t = 0) with the ball placed at ``position_m``, at
    rest: the exposure extrapolates back from the first tick, within ~1e-6 m."""
    lab.reset(0)
    lab.data.qpos[lab.physics.ball_qpos:lab.physics.ball_qpos + 3] = position_m
    lab.data.qvel[lab.physics.ball_dof:lab.physics.ball_dof + 6] = 0.0
    frames = lab.port.advance_until_frame(1000)
    assert {f.camera for f in frames} == {"x", "y"}
    assert all(f.timestamp_s == lab.params.cameras.timestamp_offset_s for f in frames)
    return frames


@pytest.mark.parametrize("position_m", POSITIONS_M)
def test_renderer_mujoco_centroid_matches_analytic(mujoco_lab: Lab,
                                                   position_m: tuple[float, float, float]
                                                   ) -> None:
    """The centroid of the MuJoCo-rendered frame is within 0.2 px of the analytic image's
    (noise-free), and both show about the same number of pixels."""
    cameras = {c.name: c for c in mujoco_lab.cameras}
    for frame in _frames_of_ball_at(mujoco_lab, position_m):
        analytic = cameras[frame.camera].render(np.array(position_m), None)
        assert frame.image.shape == analytic.shape and frame.image.dtype == bool
        c_mujoco, c_analytic = centroid_px(frame.image), centroid_px(analytic)
        assert c_mujoco is not None and c_analytic is not None
        assert np.abs(c_mujoco - c_analytic).max() < AGREEMENT_PX, (
            f"camera {frame.camera}: mujoco {c_mujoco}, analytic {c_analytic}")
        assert abs(int(frame.image.sum()) - int(analytic.sum())) <= 3


def test_renderer_mujoco_without_opengl_is_one_line_exit_2(monkeypatch) -> None:
    """Where MuJoCo cannot make a context the world's renderer failed deep in the first
    frame, with OpenGL's or MuJoCo's traceback; each backend fails its own way, so any error
    of ``mujoco.Renderer`` stands for one here (the test needs no OpenGL of its own)."""
    from click.testing import CliRunner
    from conftest import assert_one_line_error

    from juggler.cli import main

    def no_context(*args, **kwargs):
        raise mujoco.FatalError("an OpenGL platform library has not been loaded into this "
                                "process")

    monkeypatch.setattr(mujoco, "Renderer", no_context)
    result = CliRunner().invoke(main, [
        "juggle", "--set", "cameras.renderer=mujoco", "--runs", "1", "--max-hits", "2",
        "--jobs", "1"])
    assert_one_line_error(result, "cameras.renderer = 'mujoco' cannot render",
                          "no OpenGL context", "FatalError: an OpenGL platform library")
