"""Videos of juggling runs: ``juggler video`` (a file) and ``juggler view`` (a window).

A run is driven by the one episode runner (:func:`juggler.experiments.runner.run_episode`);
the video only watches it, through the runner's ``on_frame`` hook, which fires after every
camera frame the robot receives. Nothing in the world or the robot changes: the same seed
gives the same hits with or without the video.

Each video frame (pixels)::

    +------------------------------+---------+
    | HITS 3                       | x image |   the robot's two binary camera images, as
    |   the 3D scene               |  s x s  |   delivered to it (latency included), each
    |   (width x height)           +---------+   shrunk to s = height / 2 by a block OR, so
    |                              | y image |   the ~7 px ball stays visible
    |                              |  s x s  |
    +------------------------------+---------+

The scene is MuJoCo's offscreen renderer looking through a fixed free camera
(:class:`SceneView`) at the paddle and the ball's flight; the hit count is ground truth's
(the referee's successful hits, the number the run is scored by).

Timing: one video frame every ``k = camera_rate / fps`` camera frames, so the video plays in
real time at ``fps`` (``k`` must be a whole number); at the end the run's last state and
final count are held for ``END_HOLD_S``. MP4 keeps that rate exactly; GIF stores
frame delays in whole centiseconds, so a GIF plays in real time only when ``100 / fps`` is a
whole number (10, 20, 25, 50 fps).

Rendering needs an OpenGL context: on a machine without a screen set ``MUJOCO_GL=egl`` (or
``osmesa``) before MuJoCo is first imported. :func:`render_run` checks for a context before
the run starts and raises :class:`RenderUnavailable` if there is none.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from juggler.experiments.results import RunResult
from juggler.experiments.runner import Episode, run_episode
from juggler.interface import CameraFrame, EncoderReading, RobotPort, ServoSchedule
from juggler.learning import Learner
from juggler.seeding import SeedLike
from juggler.world import camera as world_camera
from juggler.world.lab import BALL_LOST_HEIGHT_M, Lab
from juggler.world.params import WorldParams, load_world

__all__ = [
    "SUFFIXES",
    "NoDisplayError",
    "RenderUnavailable",
    "SceneView",
    "VideoSummary",
    "check_rendering",
    "draw_text",
    "render_run",
    "require_display",
    "shrink_binary",
    "view",
]

MAX_FRAME_PX = 4096
"""The widest and tallest frame rendered (px): the offscreen buffer is enlarged to a frame,
and a far larger one fails in OpenGL with an error that does not say so."""

SUFFIXES = (".mp4", ".gif")
"""Output formats of :func:`render_run`, chosen by the file's suffix."""

END_HOLD_S = 1.0
"""The video holds the run's last state (and final hit count) this long at its end (s)."""

NO_DISPLAY = "no display: juggler view needs a screen; use juggler video --out run.mp4 instead"
"""The one-line error of :func:`view` where no window can be opened."""


class RenderUnavailable(RuntimeError):
    """No OpenGL context can be made here, so nothing can be rendered (one-line message)."""


class NoDisplayError(RuntimeError):
    """No screen to open the interactive viewer on (one-line message)."""


@dataclass(frozen=True)
class VideoSummary:
    """What :func:`render_run` wrote.

    Attributes
    ----------
    path
        The video file.
    frames
        Number of frames in the file (a GIF stores a repeated frame once, shown longer).
    width, height
        Size of each video frame (px): the scene plus the camera panel, padded to even sides.
    fps
        Playback rate (frames/s).
    duration_s
        How long the video plays (s): the run's simulated duration, then its last state held
        for ``END_HOLD_S`` (an MP4's ``frames / fps``; a GIF shows a repeated frame longer).
    hits
        The run's successful hits (ground truth's count).
    wall_s
        Wall-clock time of the whole call: simulating, rendering and encoding (s).
    run
        The run itself, as :func:`juggler.experiments.runner.run_episode` returns it.
    """

    path: Path
    frames: int
    width: int
    height: int
    fps: float
    hits: int
    wall_s: float
    run: RunResult = field(repr=False)
    duration_s: float = 0.0


@dataclass(frozen=True)
class SceneView:
    """The fixed free camera the scene is seen through (paddle coordinates).

    Attributes
    ----------
    lookat_m
        Point the camera looks at (m): between the paddle and the flight's apex, towards the
        arm's base so that both stay in view.
    distance_m
        Distance from ``lookat_m`` (m).
    azimuth_deg, elevation_deg
        Viewing direction (degrees): azimuth about z from +x, elevation below the horizon
        when negative.
    """

    lookat_m: tuple[float, float, float] = (0.0, -0.3, 0.55)
    distance_m: float = 2.8
    azimuth_deg: float = 120.0
    elevation_deg: float = -10.0

    def camera(self) -> mujoco.MjvCamera:
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = self.lookat_m
        cam.distance = self.distance_m
        cam.azimuth = self.azimuth_deg
        cam.elevation = self.elevation_deg
        return cam


# ---------------------------------------------------------------------- OpenGL probe
_PROBE = """
import mujoco
model = mujoco.MjModel.from_xml_string(
    '<mujoco><worldbody><geom type="sphere" size="0.1"/></worldbody></mujoco>')
renderer = mujoco.Renderer(model, 16, 16)
renderer.render()
renderer.close()
"""


def _unavailable(reason: str) -> RenderUnavailable:
    gl = os.environ.get("MUJOCO_GL") or "unset"
    return RenderUnavailable(
        f"cannot render: no OpenGL context (set MUJOCO_GL=egl or osmesa; MUJOCO_GL is {gl}): "
        f"{reason}")


def claim_opengl() -> None:
    """:func:`juggler.world.camera.claim_opengl`, its refusal as :class:`RenderUnavailable`:
    in a child forked from a process with an OpenGL context, MuJoCo's renderer would hang."""
    try:
        world_camera.claim_opengl()
    except world_camera.ForkedOpenGLError as exc:
        raise RenderUnavailable(str(exc)) from None


def check_rendering() -> None:
    """Raise :class:`RenderUnavailable` unless a ``mujoco.Renderer`` works here.

    Probed in a child process with this environment (~1 s): a backend that cannot start can
    abort the interpreter (GLFW without a display) rather than raise, and that must not take
    the caller with it.
    """
    try:
        probe = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                               timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise _unavailable(f"the probe did not run: {exc}") from exc
    if probe.returncode != 0:
        lines = probe.stderr.strip().splitlines()
        raise _unavailable(lines[-1] if lines else f"probe exit status {probe.returncode}")


# ---------------------------------------------------------------------- the robot's images
class _FrameTap:
    """The robot's port, passing everything through and keeping the latest frame of each
    camera: the images exactly as the robot received them (the runner builds the robot on
    ``lab.port``, so the tap sits there for the run)."""

    def __init__(self, port: RobotPort) -> None:
        self._port = port
        self.latest: dict[str, CameraFrame] = {}

    @property
    def control_period_s(self) -> float:
        return self._port.control_period_s

    @property
    def tick(self) -> int:
        return self._port.tick

    def read_encoders(self) -> EncoderReading:
        return self._port.read_encoders()

    def schedule(self, schedule: ServoSchedule) -> None:
        self._port.schedule(schedule)

    def advance(self, n_ticks: int) -> list[CameraFrame]:
        return self._keep(self._port.advance(n_ticks))

    def advance_until_frame(self, max_ticks: int) -> list[CameraFrame]:
        return self._keep(self._port.advance_until_frame(max_ticks))

    def _keep(self, frames: list[CameraFrame]) -> list[CameraFrame]:
        for frame in frames:
            self.latest[frame.camera] = frame
        return frames


# ---------------------------------------------------------------------- drawing
# A 5 x 7 bitmap font for the few characters drawn ('#' = lit).
_GLYPHS = {
    "0": (" ### ", "#   #", "#  ##", "# # #", "##  #", "#   #", " ### "),
    "1": ("  #  ", " ##  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "),
    "2": (" ### ", "#   #", "    #", "   # ", "  #  ", " #   ", "#####"),
    "3": ("#####", "   # ", "  #  ", "   # ", "    #", "#   #", " ### "),
    "4": ("   # ", "  ## ", " # # ", "#  # ", "#####", "   # ", "   # "),
    "5": ("#####", "#    ", "#### ", "    #", "    #", "#   #", " ### "),
    "6": ("  ## ", " #   ", "#    ", "#### ", "#   #", "#   #", " ### "),
    "7": ("#####", "    #", "   # ", "  #  ", " #   ", " #   ", " #   "),
    "8": (" ### ", "#   #", "#   #", " ### ", "#   #", "#   #", " ### "),
    "9": (" ### ", "#   #", "#   #", " ####", "    #", "   # ", " ##  "),
    "H": ("#   #", "#   #", "#   #", "#####", "#   #", "#   #", "#   #"),
    "I": (" ### ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "),
    "T": ("#####", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  "),
    "S": (" ####", "#    ", "#    ", " ### ", "    #", "    #", "#### "),
    "X": ("#   #", "#   #", " # # ", "  #  ", " # # ", "#   #", "#   #"),
    "Y": ("#   #", "#   #", " # # ", "  #  ", "  #  ", "  #  ", "  #  "),
    " ": ("     ",) * 7,
}
_GLYPH_MASKS = {c: np.array([[ch == "#" for ch in row] for row in rows])
                for c, rows in _GLYPHS.items()}
_GLYPH_W, _GLYPH_H = 5, 7


def draw_text(canvas: np.ndarray, text: str, *, row: int, col: int, scale: int,
              colour: tuple[int, int, int]) -> None:
    """Write ``text`` (digits, space and the letters H I S T X Y) into the RGB ``canvas``
    in place, top-left corner at pixel ``(row, col)``, each font pixel ``scale`` px square.
    Whatever falls outside the canvas is cut off."""
    h, w = canvas.shape[:2]
    for k, char in enumerate(text.upper()):
        mask = _GLYPH_MASKS.get(char)
        if mask is None:
            raise ValueError(f"draw_text has no glyph for {char!r}; it draws "
                             f"{''.join(sorted(_GLYPHS)).strip()!r} and space")
        big = np.kron(mask, np.ones((scale, scale), dtype=bool))
        r0, c0 = row, col + k * (_GLYPH_W + 1) * scale
        r1, c1 = min(r0 + big.shape[0], h), min(c0 + big.shape[1], w)
        if r1 <= r0 or c1 <= c0:
            continue
        canvas[r0:r1, c0:c1][big[:r1 - r0, :c1 - c0]] = colour


def shrink_binary(image: np.ndarray, side_px: int) -> np.ndarray:
    """A binary image resampled to ``side_px`` square: a target pixel is lit when any source
    pixel under it is (block OR), so a ball a few pixels wide never vanishes; enlarged by
    repeating pixels when ``side_px`` exceeds the image."""
    n_rows, n_cols = image.shape
    rows = (np.arange(side_px) * n_rows) // side_px
    cols = (np.arange(side_px) * n_cols) // side_px
    if side_px >= n_rows and side_px >= n_cols:
        return image[rows][:, cols]
    return np.logical_or.reduceat(np.logical_or.reduceat(image, rows, axis=0), cols, axis=1)


_TEXT = (255, 220, 60)
_LABEL = (140, 140, 140)
_RULE = (70, 70, 70)


class _Composer:
    """Lays out one video frame: scene, the two camera images, the hit count."""

    def __init__(self, width: int, height: int) -> None:
        self.scene_w, self.scene_h = width, height
        self.side = max(2 * (height // 4), 2)  # camera images: half the height, even
        # libx264's yuv420p needs even sides; GIF does not care, so both get the same frames.
        self.width = width + self.side + (width + self.side) % 2
        self.height = height + height % 2
        self.scale = max(1, round(height / 120))  # 7 px digits per 120 px
        self.canvas = np.zeros((self.height, self.width, 3), dtype=np.uint8)

    def compose(self, scene_rgb: np.ndarray, frames: dict[str, CameraFrame],
                hits: int) -> np.ndarray:
        canvas, s, w0 = self.canvas, self.side, self.scene_w
        canvas[:] = 0
        canvas[:self.scene_h, :w0] = scene_rgb
        pad = 2 * self.scale
        draw_text(canvas, f"HITS {hits}", row=pad, col=pad, scale=self.scale, colour=_TEXT)
        for k, name in enumerate(("x", "y")):
            top = k * s
            frame = frames.get(name)
            if frame is not None:
                lit = shrink_binary(frame.image, s)
                canvas[top:top + s, w0:w0 + s][lit] = 255
            draw_text(canvas, name, row=top + 2, col=w0 + 3, scale=max(1, self.scale // 2),
                      colour=_LABEL)
        canvas[:2 * s, w0] = _RULE
        canvas[s, w0:w0 + s] = _RULE
        return canvas.copy()


# ---------------------------------------------------------------------- writing
def _check_writable(out: Path) -> None:
    """Open the file for appending (nothing written) and close it: a place the writer could
    not write is refused before the run is rendered, not after."""
    existed = out.exists()
    try:
        with out.open("ab"):
            pass
    except OSError as exc:
        raise ValueError(f"cannot write {str(out)!r}: {exc.strerror or exc}") from None
    if not existed:
        out.unlink()


def _video_suffix(out: Path) -> str:
    suffix = out.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"video file must end in {' or '.join(SUFFIXES)}, got {str(out)!r}")
    return suffix


def _open_writer(out: Path, suffix: str, fps: float) -> _Mp4Writer | _GifWriter:
    """The writer of ``out`` at ``fps``; imageio is imported here, being an optional extra."""
    try:
        import imageio.v2 as imageio
        import imageio.v3 as iio
    except ImportError as exc:
        raise RuntimeError(f"juggler video needs imageio: pip install 'juggler[video]' ({exc})"
                           ) from exc
    if suffix == ".gif":
        return _GifWriter(iio, out, fps)
    try:
        import imageio_ffmpeg  # noqa: F401 - only to fail early with the right advice
    except ImportError as exc:
        raise RuntimeError(f"MP4 needs imageio-ffmpeg: pip install 'juggler[video]' ({exc})"
                           ) from exc
    # macro_block_size=1: keep the frame size (the composer already makes it even) instead
    # of imageio stretching it to a multiple of 16.
    return _Mp4Writer(imageio.get_writer(out, format="FFMPEG", mode="I", fps=fps,
                                         codec="libx264", quality=8, macro_block_size=1,
                                         ffmpeg_log_level="error"))


class _Mp4Writer:
    """H.264 through imageio-ffmpeg, streamed: every frame is stored."""

    def __init__(self, writer) -> None:
        self._writer = writer

    def append(self, frame: np.ndarray, repeat: int = 1) -> int:
        """Store ``frame`` ``repeat`` times; the number of frames added to the file."""
        for _ in range(repeat):
            self._writer.append_data(frame)
        return repeat

    def close(self) -> None:
        self._writer.close()


class _GifWriter:
    """A looping GIF, written at close. A frame equal to the one before is not stored again:
    the earlier one's delay grows instead (Pillow would merge them anyway, and this way the
    count of stored frames is known)."""

    def __init__(self, iio, out: Path, fps: float) -> None:
        self._iio, self._out = iio, out
        self._frame_ms = 1000.0 / fps
        self._frames: list[np.ndarray] = []
        self._durations_ms: list[float] = []

    def append(self, frame: np.ndarray, repeat: int = 1) -> int:
        """Add ``frame`` shown for ``repeat`` frame periods; the number of frames added."""
        if self._frames and np.array_equal(self._frames[-1], frame):
            self._durations_ms[-1] += repeat * self._frame_ms
            return 0
        self._frames.append(frame)
        self._durations_ms.append(repeat * self._frame_ms)
        return 1

    def close(self) -> None:
        if self._frames:
            self._iio.imwrite(self._out, np.stack(self._frames), plugin="pillow",
                              duration=self._durations_ms, loop=0)


def _frame_stride(camera_rate_hz: float, fps: float) -> int:
    """Camera frames per video frame, ``k = camera_rate / fps`` (a whole number >= 1)."""
    if not (np.isfinite(fps) and fps > 0.0):
        raise ValueError(f"fps must be a finite number > 0, got {fps!r}")
    k = camera_rate_hz / fps
    if round(k) < 1 or abs(k - round(k)) > 1e-6 * k:
        allowed = ", ".join(f"{camera_rate_hz / j:g}" for j in range(1, 7))
        raise ValueError(
            f"fps must be the camera rate {camera_rate_hz:g} Hz divided by a whole number "
            f"(one video frame every k-th camera frame), e.g. {allowed}; got {fps!r}")
    return round(k)


def _world_params(world: str | WorldParams) -> WorldParams:
    return world if isinstance(world, WorldParams) else load_world(world)


def make_scene_renderer(lab: Lab, width: int, height: int) -> mujoco.Renderer:
    """A renderer for the scene at ``width x height`` px, in this lab's own model (the
    video's and the Gymnasium environment's).

    The offscreen buffer is enlarged when the frame needs it, and multisampling is off while
    the context is made (software OpenGL spends most of a frame on it: 20 -> 7 ms at
    320 x 240); both are visual settings only, and the sample count is restored at once so
    that frames the world itself renders (``renderer = "mujoco"``) stay as they are.
    """
    vis = lab.model.vis
    vis.global_.offwidth = max(vis.global_.offwidth, width)
    vis.global_.offheight = max(vis.global_.offheight, height)
    samples = vis.quality.offsamples
    vis.quality.offsamples = 0
    claim_opengl()
    try:
        return mujoco.Renderer(lab.model, height, width)
    except Exception as exc:  # noqa: BLE001 - any failure here means no usable context
        raise _unavailable(f"{type(exc).__name__}: {exc}") from exc
    finally:
        vis.quality.offsamples = samples


_PADDLE_RGBA = (0.8, 0.55, 0.3, 1.0)
_ARM_RGBA = (0.6, 0.6, 0.65, 1.0)
_FLOOR_RGBA = (0.18, 0.2, 0.24, 1.0)
_FLOOR_SIZE_M = np.array([2.0, 2.0, 0.2])


def _render_scene(renderer: mujoco.Renderer, lab: Lab, camera: mujoco.MjvCamera) -> np.ndarray:
    """The scene as RGB (height, width, 3) uint8.

    The model's dark paddle on a black background is hard to see, so the scene (not the
    model) recolours the arm and adds a floor at the height where the ball counts as lost,
    for depth; the world has no floor.
    """
    renderer.update_scene(lab.data, camera=camera)
    scene = renderer.scene
    # Shadows and reflections cost 4x more than the rest of the frame in software OpenGL.
    scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    for geom in scene.geoms[:scene.ngeom]:
        if geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.objid != lab.physics.ball_geom:
            geom.rgba[:] = _PADDLE_RGBA if geom.objid == lab.physics.paddle_geom else _ARM_RGBA
    if scene.ngeom < scene.maxgeom:
        floor_m = np.array([0.0, -0.4, BALL_LOST_HEIGHT_M])
        mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_PLANE,
                            _FLOOR_SIZE_M, floor_m, np.eye(3).ravel(),
                            np.array(_FLOOR_RGBA, dtype=np.float32))
        scene.ngeom += 1
    return renderer.render()


def check_video_options(params: WorldParams, *, out: Path | str, fps: float | None,
                        hits: int, width: int, height: int) -> tuple[str, float, int]:
    """Refuse a video's options before any work (``ValueError`` naming the option): its
    ``(suffix, fps, camera frames per video frame)``. :func:`render_run` calls it first;
    the command line before it fits a stored session's learner, which takes seconds."""
    out = Path(out)
    suffix = _video_suffix(out)
    if hits < 1:
        raise ValueError(f"hits must be >= 1, got {hits}")
    for name, value in (("width", width), ("height", height)):
        if int(value) != value or not 16 <= value <= MAX_FRAME_PX:
            raise ValueError(f"{name} must be a whole number of pixels in [16, "
                             f"{MAX_FRAME_PX}], got {value!r}")
    if not out.parent.is_dir():
        parent = str(out.parent)
        why = (f"{parent!r} is a file, not a folder" if out.parent.exists()
               else f"folder {parent!r} does not exist")
        raise ValueError(f"cannot write {str(out)!r}: {why}")
    _check_writable(out)
    camera_rate_hz = params.cameras.frame_rate_hz
    fps = camera_rate_hz if fps is None else float(fps)
    stride = _frame_stride(camera_rate_hz, fps)
    return suffix, fps, stride


# ---------------------------------------------------------------------- the video
def render_run(world: str | WorldParams, learner: Learner, *, hits: int, seed: SeedLike,
               out: Path | str, fps: float | None = None, width: int = 480, height: int = 360,
               online_learning: bool = False, scene_view: SceneView | None = None,
               progress: Callable[[int], None] | None = None) -> VideoSummary:
    """Render one juggling run to a video file (MP4 or GIF, by the suffix of ``out``).

    Parameters
    ----------
    world
        A world's name or TOML file, or its parameters.
    learner
        Chooses each hit's aim (already fitted, or one that can propose without data); it is
        updated during the run only with ``online_learning``.
    hits
        The run's cap: it ends after this many successful hits, or at the first miss.
    seed
        The run's seed (as for :func:`juggler.experiments.runner.run_episode`).
    out
        The video file; its parent directory must exist. Suffix ``.mp4`` or ``.gif``.
    fps
        Playback rate (frames/s): the camera rate divided by a whole number, so the video
        plays in real time. Default: the camera rate (30 Hz in the built-in worlds).
    width, height
        Size of the 3D scene (px, >= 16); the camera panel adds ``height / 2`` columns.
    scene_view
        The scene camera; default :class:`SceneView`.
    progress
        Called with the successful hits so far each time that number grows.

    Returns
    -------
    VideoSummary

    Raises
    ------
    ValueError
        An unknown suffix (the message names ``.mp4`` and ``.gif``), an fps that does not
        divide the camera rate, a size below 16 px, ``hits < 1``, or a missing directory.
    RenderUnavailable
        No OpenGL context can be made; raised before the run starts.
    RuntimeError
        imageio (or imageio-ffmpeg for MP4) is not installed.
    """
    started = time.perf_counter()
    out = Path(out)
    params = _world_params(world)
    suffix, fps, stride = check_video_options(params, out=out, fps=fps, hits=hits, width=width,
                                              height=height)
    check_rendering()

    with ExitStack() as cleanup:  # closed in reverse order, whatever fails
        writer = _open_writer(out, suffix, fps)
        cleanup.callback(writer.close)
        lab = Lab(params)
        cleanup.callback(lab.close)
        renderer = make_scene_renderer(lab, int(width), int(height))
        cleanup.callback(renderer.close)
        camera = (scene_view or SceneView()).camera()
        composer = _Composer(int(width), int(height))
        # Video frame n shows the lab at the first camera frame at or after n k / camera_rate:
        # every k-th frame, counted by the clock (robust to a frame that comes late).
        period_ticks = stride / (params.cameras.frame_rate_hz * lab.control_period_s)
        state = {"shown": 0, "stored": 0, "hits": 0}  # frames played, frames in the file

        def write(frame: np.ndarray, repeat: int = 1) -> None:
            state["shown"] += repeat
            state["stored"] += writer.append(frame, repeat)

        def on_frame(episode: Episode) -> None:
            count = episode.referee.successful_hits()
            if count > state["hits"]:
                state["hits"] = count
                if progress is not None:
                    progress(count)
            if episode.lab.tick + 1e-6 >= state["shown"] * period_ticks:
                write(composer.compose(_render_scene(renderer, lab, camera), tap.latest, count))

        tap = _FrameTap(lab.port)
        cleanup.callback(setattr, lab, "port", lab.port)
        lab.port = tap
        result = run_episode(lab, learner, seed=seed, max_hits=hits,
                             online_learning=online_learning, on_frame=on_frame)
        # The run ends between video frames: show its end, with the final count, held.
        final = composer.compose(_render_scene(renderer, lab, camera), tap.latest, result.hits)
        write(final, repeat=max(1, round(END_HOLD_S * fps)))
    return VideoSummary(path=out, frames=state["stored"], width=composer.width,
                        height=composer.height, fps=fps, hits=result.hits,
                        wall_s=time.perf_counter() - started, run=result,
                        duration_s=state["shown"] / fps)


# ---------------------------------------------------------------------- the window
class _ViewerClosed(Exception):
    """The user closed the viewer window: end the run."""


_WINDOW_PROBE = """
import sys
import glfw
sys.exit(0 if glfw.init() else 3)
"""


def require_display() -> None:
    """Raise :class:`NoDisplayError` unless a window can be opened here.

    A display variable can name a screen that is not there; the viewer's thread then ends
    the whole process when GLFW fails to start, so GLFW is tried in a child process first.
    """
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        raise NoDisplayError(NO_DISPLAY)
    try:
        probe = subprocess.run([sys.executable, "-c", _WINDOW_PROBE], capture_output=True,
                               text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise NoDisplayError(f"{NO_DISPLAY} (the window probe did not run: {exc})") from exc
    if probe.returncode != 0:
        # GLFW's complaint comes as a warning, "<file>:<line>: GLFWError: (code) b'...'".
        marker = "GLFWError: "
        lines = [line.split(marker, 1)[1] for line in probe.stderr.splitlines()
                 if marker in line]
        lines = lines or probe.stderr.strip().splitlines() or [f"exit {probe.returncode}"]
        raise NoDisplayError(f"{NO_DISPLAY} (GLFW: {lines[-1].strip()})")


def view(world: str | WorldParams, learner: Learner, *, seed: SeedLike, hits: int = 100,
         online_learning: bool = False, realtime: bool = True, linger: bool = True,
         scene_view: SceneView | None = None) -> RunResult | None:
    """Watch one juggling run in MuJoCo's interactive viewer (a window), in real time.

    The hit count is shown in the window's corner. Closing the window ends the run.

    Parameters
    ----------
    world, learner, seed, hits, online_learning, scene_view
        As for :func:`render_run`.
    realtime
        Slow the simulation down to the wall clock (else run as fast as it goes).
    linger
        Keep the window open on the run's end, with the final count, until it is closed.

    Returns
    -------
    RunResult or None
        The run, or None when the window was closed before it ended.

    Raises
    ------
    NoDisplayError
        No screen (no ``DISPLAY`` or ``WAYLAND_DISPLAY`` on Linux, or one GLFW cannot open),
        or the viewer could not open; the one-line message points to ``juggler video``.
    """
    require_display()
    if hits < 1:
        raise ValueError(f"hits must be >= 1, got {hits}")
    import mujoco.viewer

    lab = Lab(_world_params(world))
    try:
        handle = mujoco.viewer.launch_passive(lab.model, lab.data, show_left_ui=False,
                                              show_right_ui=False)
    except Exception as exc:  # noqa: BLE001 - whatever stops the window, the advice is one
        lab.close()
        raise NoDisplayError(f"{NO_DISPLAY} ({type(exc).__name__}: {exc})") from exc
    cam = (scene_view or SceneView()).camera()
    with handle.lock():
        handle.cam.type, handle.cam.distance = cam.type, cam.distance
        handle.cam.lookat[:], handle.cam.azimuth = cam.lookat, cam.azimuth
        handle.cam.elevation = cam.elevation
    started = time.perf_counter()

    def show(count: int) -> None:
        handle.set_texts((None, None, f"hits {count}", f"t {lab.time_s:.1f} s"))
        handle.sync()  # the viewer copies the lab's state; it takes its own lock

    def on_frame(episode: Episode) -> None:
        if not handle.is_running():
            raise _ViewerClosed
        show(episode.referee.successful_hits())
        if realtime:
            ahead_s = lab.time_s - (time.perf_counter() - started)
            if ahead_s > 0.0:
                time.sleep(ahead_s)

    try:
        result = run_episode(lab, learner, seed=seed, max_hits=hits,
                             online_learning=online_learning, on_frame=on_frame)
        if handle.is_running():
            show(result.hits)
        while linger and handle.is_running():
            time.sleep(0.05)
        return result
    except _ViewerClosed:
        return None
    finally:
        handle.close()
        lab.close()
