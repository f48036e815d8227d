"""Videos of runs (``juggler.experiments.video``): files that read back with the frames and
size they claim, the same run as without the video, and one-line errors where rendering or a
window is impossible.

The rendering tests need an OpenGL context (EGL headless; ``MUJOCO_GL`` is set in
conftest.py); they skip with the reason when none can be made.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
from conftest import skip_without_gl

from juggler.experiments import video
from juggler.experiments.runner import run_episode
from juggler.learning import NoLearner
from juggler.world.lab import Lab
from juggler.world.params import load_world

# A small clip: two hits in the default world (~2.5 s of run), 160 x 120 scene, 10 frames/s.
# The seed is one whose run reaches the cap without learning.
WORLD, SEED, HITS = "lab1989", 3, 2
SCENE_W, SCENE_H, FPS = 160, 120, 10.0
# The camera panel adds two stacked images of half the scene's height beside it.
VIDEO_SHAPE = (SCENE_H, SCENE_W + SCENE_H // 2, 3)


@pytest.fixture(scope="module")
def opengl() -> None:
    try:
        video.check_rendering()
    except video.RenderUnavailable as exc:
        skip_without_gl(str(exc))


def _render(out: Path, **kwargs) -> video.VideoSummary:
    return video.render_run(WORLD, NoLearner(), hits=HITS, seed=SEED, out=out, fps=FPS,
                            width=SCENE_W, height=SCENE_H, **kwargs)


@pytest.fixture(scope="module")
def mp4(opengl: None, tmp_path_factory: pytest.TempPathFactory) -> video.VideoSummary:
    seen: list[int] = []
    summary = _render(tmp_path_factory.mktemp("video") / "run.mp4", progress=seen.append)
    assert seen == list(range(1, HITS + 1))  # progress: each new hit, once
    return summary


def _expected_frames(run) -> tuple[int, int]:
    """Bounds on the frame count: one frame per 1/FPS of the run, the run lasting at least
    until its last planned contact and at most one hit cycle (< 1.5 s) longer, then the
    held end."""
    last_contact_s = max(row.time_s for row in run.rows)
    hold = round(video.END_HOLD_S * FPS)
    return int(last_contact_s * FPS) + hold, int((last_contact_s + 1.5) * FPS) + 1 + hold


def test_video_mp4_reads_back_with_its_frames_and_size(mp4: video.VideoSummary) -> None:
    frames = [np.asarray(f) for f in imageio.get_reader(mp4.path)]
    assert len(frames) == mp4.frames
    assert {f.shape for f in frames} == {VIDEO_SHAPE}
    assert (mp4.height, mp4.width) == VIDEO_SHAPE[:2]
    assert mp4.fps == FPS and mp4.hits == HITS
    low, high = _expected_frames(mp4.run)
    assert low <= mp4.frames <= high
    # The last frame shows the ball in both camera images (white pixels in the panel).
    panel = frames[-1][:, SCENE_W + 1:]
    assert (panel[: SCENE_H // 2].max(axis=2) > 200).any()
    assert (panel[SCENE_H // 2 + 1:].max(axis=2) > 200).any()


def test_video_does_not_change_the_run(mp4: video.VideoSummary) -> None:
    """Watching through the port tap and rendering from the lab's state leave the run as it
    is without the video: same hits, same aims, same measured results."""
    plain = run_episode(Lab(load_world(WORLD)), NoLearner(), seed=SEED, max_hits=HITS)

    def rows(run):
        return [(r.hit, r.time_s, r.aim, r.result, r.true_result) for r in run.rows]

    assert plain.hits == mp4.run.hits == HITS
    assert rows(plain) == rows(mp4.run)


def test_video_gif_reads_back_with_its_frames_and_size(opengl: None, tmp_path: Path) -> None:
    summary = _render(tmp_path / "run.gif")
    frames = imageio.mimread(summary.path)
    assert len(frames) == summary.frames
    assert {np.asarray(f).shape[:2] for f in frames} == {VIDEO_SHAPE[:2]}
    assert summary.hits == HITS
    # Its frames' durations add up to the length the summary gives (a repeated frame is
    # stored once, shown longer), which the frame count alone does not tell.
    from PIL import Image

    with Image.open(summary.path) as gif:
        shown_ms = 0
        for index in range(gif.n_frames):
            gif.seek(index)
            shown_ms += gif.info["duration"]
    assert shown_ms == pytest.approx(1000 * summary.duration_s, abs=summary.frames)
    assert summary.duration_s > summary.frames / summary.fps


def test_video_rejects_other_suffixes(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"\.mp4 or \.gif, got .*run\.avi"):
        video.render_run(WORLD, NoLearner(), hits=1, seed=0, out=tmp_path / "run.avi")
    assert not (tmp_path / "run.avi").exists()


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc")
def test_video_refuses_a_file_it_cannot_write_before_the_run(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """/proc takes no new files (whoever runs the test, root included): refused before the
    run, without rendering (it rendered the whole run, then failed in the writer)."""
    rendered = []
    monkeypatch.setattr(video, "check_rendering", lambda: rendered.append(True))
    with pytest.raises(ValueError, match=r"cannot write '/proc/juggler-test\.mp4': "):
        video.render_run(WORLD, NoLearner(), hits=1, seed=0, out="/proc/juggler-test.mp4")
    assert not rendered


def test_video_probe_leaves_no_file_behind(tmp_path: Path) -> None:
    video._check_writable(tmp_path / "run.mp4")
    assert not (tmp_path / "run.mp4").exists()
    (tmp_path / "kept.gif").write_bytes(b"GIF89a")
    video._check_writable(tmp_path / "kept.gif")
    assert (tmp_path / "kept.gif").read_bytes() == b"GIF89a"  # an old file is left as it was


@pytest.mark.parametrize("fps", [0.0, -5.0, float("inf"), float("nan")])
def test_video_rejects_an_fps_that_is_not_a_finite_positive_number(fps: float) -> None:
    with pytest.raises(ValueError, match="fps must be a finite number > 0"):
        video._frame_stride(30.0, fps)


def test_video_rejects_fps_off_the_camera_rate(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"camera rate 30 Hz .* got 24"):
        video.render_run(WORLD, NoLearner(), hits=1, seed=0, out=tmp_path / "run.mp4", fps=24)


def test_video_without_opengl_fails_in_one_line_before_the_run(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(video, "_PROBE", "raise SystemExit('EGL: no device here')")
    with pytest.raises(video.RenderUnavailable) as info:
        video.render_run(WORLD, NoLearner(), hits=1, seed=0, out=tmp_path / "run.mp4")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("cannot render: no OpenGL context (set MUJOCO_GL=egl or osmesa")
    assert message.endswith("EGL: no device here")
    assert not (tmp_path / "run.mp4").exists()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="display check is Linux's")
def test_view_without_display_fails_in_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(video.NoDisplayError, match="^no display: juggler view needs a screen; "
                                                   "use juggler video --out run.mp4 instead$"):
        video.view(WORLD, NoLearner(), seed=0)


def test_video_shrink_keeps_a_one_pixel_ball() -> None:
    image = np.zeros((256, 256), dtype=bool)
    image[101, 203] = True
    small = video.shrink_binary(image, 60)
    assert small.shape == (60, 60) and small.sum() == 1
    assert np.argwhere(small).tolist() == [[101 * 60 // 256, 203 * 60 // 256]]
    assert video.shrink_binary(image, 512).sum() == 4  # enlarged: each pixel 2 x 2


def test_video_text_draws_digits_and_rejects_unknown_characters() -> None:
    canvas = np.zeros((20, 80, 3), dtype=np.uint8)
    video.draw_text(canvas, "HITS 10", row=1, col=1, scale=2, colour=(255, 0, 0))
    assert canvas[..., 0].any() and not canvas[..., 1:].any()
    assert canvas[:1].max() == 0 and canvas[16:].max() == 0  # 7 rows x 2 px from row 1
    with pytest.raises(ValueError, match="no glyph for '%'"):
        video.draw_text(canvas, "50%", row=0, col=0, scale=1, colour=(1, 1, 1))


def test_view_with_a_display_it_cannot_open_fails_in_one_line(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A display variable naming no screen: GLFW's complaint, on the same line, and no
    window attempt (that would end the process)."""
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(video, "_WINDOW_PROBE", "import sys; sys.stderr.write("
                        "\"x.py:9: GLFWError: (65550) b'X11: Failed to open display :99'\\n\");"
                        " sys.exit(3)")
    with pytest.raises(video.NoDisplayError) as info:
        video.view(WORLD, NoLearner(), seed=0)
    assert str(info.value) == (
        "no display: juggler view needs a screen; use juggler video --out run.mp4 instead "
        "(GLFW: (65550) b'X11: Failed to open display :99')")


class _FakeViewer:
    """Stands in for mujoco.viewer's passive handle (no window here): counts syncs and
    'closes' after ``close_after`` of them."""

    def __init__(self, close_after: int | None) -> None:
        import contextlib

        import mujoco

        self.cam = mujoco.MjvCamera()
        self.close_after = close_after
        self.syncs = 0
        self.texts: list = []
        self.closed = False
        self.lock = contextlib.nullcontext

    def is_running(self) -> bool:
        return self.close_after is None or self.syncs < self.close_after

    def set_texts(self, texts) -> None:
        self.texts.append(texts)

    def sync(self) -> None:
        self.syncs += 1

    def close(self) -> None:
        self.closed = True


@pytest.mark.parametrize("close_after", [None, 5])
def test_view_runs_the_episode_in_the_viewer(monkeypatch: pytest.MonkeyPatch,
                                             close_after: int | None) -> None:
    """The run plays in the window to its end (same hits as without it), or stops when the
    window is closed; the window is closed either way."""
    import mujoco.viewer

    fake = _FakeViewer(close_after)
    monkeypatch.setattr(video, "require_display", lambda: None)
    monkeypatch.setattr(mujoco.viewer, "launch_passive", lambda model, data, **kw: fake)
    result = video.view(WORLD, NoLearner(), seed=SEED, hits=HITS, realtime=False, linger=False)
    assert fake.closed
    if close_after is None:
        assert result is not None and result.hits == HITS
        assert fake.texts[-1][2] == f"hits {HITS}"  # the end, with the final count
        assert fake.cam.distance == video.SceneView().distance_m
    else:
        assert result is None and fake.syncs == close_after


def test_video_cli_headless_without_mujoco_gl_set(opengl: None, tmp_path: Path) -> None:
    """`juggler video` in a fresh process with no display and no MUJOCO_GL: the command
    chooses EGL before anything imports MuJoCo, and renders."""
    import os
    import subprocess

    env = {k: v for k, v in os.environ.items()
           if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")}
    out = tmp_path / "run.gif"
    proc = subprocess.run([sys.executable, "-m", "juggler.cli", "video", "--world", "ideal",
                           "--hits", "1", "--width", "64", "--height", "48", "--out", str(out)],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    assert len(imageio.mimread(out)) > 10


def test_video_frame_size_options_are_the_renderers_limit() -> None:
    """--width/--height stop at MAX_FRAME_PX: 100000 px was refused by OpenGL with a message
    about a missing context, the variable it named being set already."""
    from juggler.cli import main

    for name in ("width", "height"):
        option = next(p for p in main.commands["video"].params if p.name == name)
        assert (option.type.min, option.type.max) == (16, video.MAX_FRAME_PX)
    with pytest.raises(ValueError, match=r"width must be a whole number of pixels in \[16, "):
        video.render_run(WORLD, NoLearner(), hits=1, seed=0, out="run.mp4", width=100000)


def test_a_process_forked_after_opengl_refuses_to_render(monkeypatch: pytest.MonkeyPatch) -> None:
    """A child forked from a process that had made an OpenGL context hangs in MuJoCo's
    renderer (gymnasium's AsyncVectorEnv forks by default): it is refused instead, saying to
    spawn the workers. The same process may make as many as it likes."""
    from juggler.world import camera

    monkeypatch.setattr(camera, "_OPENGL_PID", None)
    video.claim_opengl()
    video.claim_opengl()  # the same process
    monkeypatch.setattr(camera.os, "getpid", lambda: camera._OPENGL_PID + 1)  # as a fork
    with pytest.raises(video.RenderUnavailable, match="context='spawn'"):
        video.claim_opengl()
    # The world's own renderer (cameras.renderer = "mujoco") is guarded alike.
    with pytest.raises(camera.ForkedOpenGLError, match="context='spawn'"):
        camera.MujocoFrameRenderer(None, 16, 0)


def test_video_summary_line_says_the_time_is_the_rendering(opengl: None, tmp_path: Path
                                                            ) -> None:
    """``(1.5 s)`` after the frame count read like the video's length (2.7 s there)."""
    from click.testing import CliRunner

    from juggler.cli import main

    out = tmp_path / "run.gif"
    result = CliRunner().invoke(main, ["video", "--world", "ideal", "--hits", "1", "--width",
                                       "64", "--height", "48", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert re.search(r"run\.gif: [\d.]+ s, \d+ frames, \d+x48 px at 30 fps; 1 hit \(rendered in "
                     r"[\d.]+ s\)", " ".join(result.stdout.split())), result.stdout


def test_video_out_naming_a_folder_is_refused(tmp_path: Path) -> None:
    """``--out run.mp4/`` wrote the file run.mp4, the slash dropped without a word."""
    from click.testing import CliRunner

    from juggler.cli import main

    result = CliRunner().invoke(main, ["video", "--out", f"{tmp_path}/run.mp4/"])
    assert result.exit_code == 2
    assert result.output.strip() == (f"juggler: error: --out '{tmp_path}/run.mp4/' names a "
                                     "folder (it ends in /): expected a video file name "
                                     "ending in .mp4 or .gif")
    assert not any(tmp_path.iterdir())


def test_an_invalid_mujoco_gl_is_one_line() -> None:
    """MuJoCo refuses an unknown MUJOCO_GL when it is first imported, deep in any command:
    that was a 40-line traceback."""
    import os
    import subprocess

    env = {**os.environ, "MUJOCO_GL": "bogus"}
    proc = subprocess.run([sys.executable, "-m", "juggler", "juggle", "--world", "ideal",
                           "--runs", "1", "--max-hits", "2"],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip() == ("juggler: error: invalid value for environment variable "
                                   "MUJOCO_GL: bogus (set MUJOCO_GL=egl or osmesa, or unset "
                                   "it)")
