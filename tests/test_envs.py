"""The Gymnasium environment ``juggler/PaddleAim-v0`` on the episode runner.

Checked: Gymnasium's own env checker (no warnings); seeding (same seed, same episode bit for
bit; unseeded resets differ); the rule that the agent sees only the robot's knowledge; the
reward formula; termination on a lost ball and truncation at the caps; the import message
without gymnasium; the rgb_array frame (skipped without an OpenGL context) and a default
path that never touches OpenGL. The ideal world keeps the ball up with aim = target, so it
serves the long episodes; lab1989 loses it within a few hits.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym  # the [test] extra installs it: broken, it fails
import numpy as np
import pytest
from conftest import skip_without_gl
from gymnasium.utils.env_checker import check_env

from juggler import task
from juggler.envs import ENV_ID, MAX_EPISODE_STEPS, PaddleAimEnv
from juggler.envs.paddle_aim import BOUNCE_SPREAD_M, ERROR_CAP, HIT_BONUS


@pytest.fixture(scope="module")
def ideal_env() -> PaddleAimEnv:
    env = PaddleAimEnv("ideal", max_hits=6)
    yield env
    env.close()


@pytest.fixture(scope="module")
def lab_env() -> PaddleAimEnv:
    env = PaddleAimEnv("lab1989")
    yield env
    env.close()


def _rollout(env: PaddleAimEnv, seed: int | None, steps: int, *, action_seed: int = 0,
             after_step=None) -> tuple[list[np.ndarray], list[float], list[dict]]:
    """Observations, rewards and infos of up to ``steps`` steps with seeded random actions."""
    env.action_space.seed(action_seed)
    obs, info = env.reset(seed=seed)
    observations, rewards, infos = [obs], [], [info]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(0.2 * env.action_space.sample())
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
        if after_step is not None:
            after_step(env)
        if terminated or truncated:
            break
    return observations, rewards, infos


def _step_to_end(env: PaddleAimEnv, seed: int, max_steps: int) -> tuple[int, tuple]:
    """Reset with ``seed`` and step with aim = target until the episode ends (or
    ``max_steps``); the number of steps and the last step's return value."""
    env.reset(seed=seed)
    for step in range(1, max_steps + 1):
        last = env.step(np.zeros(3))
        if last[2] or last[3]:
            return step, last
    return max_steps, last


@pytest.mark.parametrize("world", ["lab1989", "ideal"])
def test_envs_check_env_passes_without_warnings(world: str) -> None:
    """Gymnasium's checker (spaces, reset/step types, seeding, step determinism, returned data
    not reused, double close) passes and warns about nothing. The render check needs OpenGL
    and is left to the render test below."""
    env = gym.make(ENV_ID, world=world)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_envs_registration_has_the_time_limit() -> None:
    spec = gym.spec(ENV_ID)
    assert spec.entry_point == "juggler.envs.paddle_aim:PaddleAimEnv"
    assert spec.max_episode_steps == MAX_EPISODE_STEPS == 100


def test_envs_same_seed_same_episode(ideal_env: PaddleAimEnv, lab_env: PaddleAimEnv) -> None:
    """The same reset seed and actions give the same observations and rewards bit for bit, in
    both worlds, even after other episodes in between; a different seed differs (lab1989's
    release jitter and noise)."""
    for env in (ideal_env, lab_env):
        first = _rollout(env, 7, 4)
        _rollout(env, 8, 2)
        again = _rollout(env, 7, 4)
        assert len(first[0]) == len(again[0])
        for a, b in zip(first[0], again[0], strict=True):
            assert a.dtype == np.float64 and np.array_equal(a, b)
        assert first[1] == again[1]
        assert first[2][0]["world_seed"] == again[2][0]["world_seed"]
    other = _rollout(lab_env, 9, 1)
    assert not np.array_equal(other[0][0], first[0][0])


def test_envs_unseeded_resets_differ(lab_env: PaddleAimEnv) -> None:
    """Successive resets without a seed continue ``np_random``: new world seeds, new drops."""
    lab_env.reset(seed=3)
    seeds, drops = set(), []
    for _ in range(3):
        obs, info = lab_env.reset()
        seeds.add(info["world_seed"])
        drops.append(obs)
    assert len(seeds) == 3
    assert not np.array_equal(drops[0], drops[1])


def test_envs_replays_a_runner_seed(ideal_env: PaddleAimEnv) -> None:
    """``options={"world_seed": n}`` gives the episode the runner would run with seed n."""
    obs, info = ideal_env.reset(seed=1, options={"world_seed": 5})
    assert info["world_seed"] == 5
    # Which world ran, as every output records it: the env's id stays across world versions.
    from juggler.world.params import load_world

    ideal = load_world("ideal")
    assert (info["world"], info["world_version"], info["world_hash"]) == (
        "ideal", ideal.version, ideal.parameter_hash())
    again, _ = ideal_env.reset(seed=2, options={"world_seed": 5})
    assert np.array_equal(obs, again)
    for bad in ("world_seed", [], 5):  # a string was read as a set of unknown keys
        with pytest.raises(TypeError, match="reset options must be a dict"):
            ideal_env.reset(seed=0, options=bad)


def test_envs_observation_is_the_robots_own_knowledge(ideal_env: PaddleAimEnv) -> None:
    """Every observation is built from the robot's records alone: the state estimate it
    planned the hit with, and its vision's measured result of the hit before."""
    observations, _, _ = _rollout(ideal_env, 11, 5)
    logs = ideal_env.episode.robot.hits
    target = np.array(task.TARGET)
    for k, obs in enumerate(observations[:len(logs)]):
        state = logs[k].plan.state
        assert obs[0] == state.hit_index == k + 1
        assert np.array_equal(obs[1:3], state.contact_xy_m)
        assert np.array_equal(obs[3:6], state.incoming_velocity_mps)
        expected = np.zeros(3) if k == 0 else logs[k - 1].result - target
        assert np.array_equal(obs[6:9], expected)
    assert all(ideal_env.observation_space.contains(obs) for obs in observations)


def test_envs_observation_unchanged_when_ground_truth_is_perturbed(
        ideal_env: PaddleAimEnv) -> None:
    """Rewriting ground truth's record of every impact (where, how fast, how high) after each
    step changes nothing the agent sees or is paid: the environment reads no ground-truth
    value, only the referee's count of hits."""

    def perturb(env: PaddleAimEnv) -> None:
        for impact in env.episode.lab.truth.impacts:
            impact.position_m = impact.position_m + 0.3
            impact.incoming_velocity_mps = impact.incoming_velocity_mps * 2.0
            impact.apex_after_m = 5.0

    clean = _rollout(ideal_env, 12, 5)
    perturbed = _rollout(ideal_env, 12, 5, after_step=perturb)
    for a, b in zip(clean[0], perturbed[0], strict=True):
        assert np.array_equal(a, b)
    assert clean[1] == perturbed[1]


def test_envs_reward_is_bonus_minus_capped_squared_error(ideal_env: PaddleAimEnv) -> None:
    """r = 50 per hit that came down - min(sum((error / (0.07, 0.07, 0.01) m)^2), 25); the
    episode's return is 50 x hits - the penalties."""
    _, rewards, infos = _rollout(ideal_env, 13, 10)
    counted = 0
    penalties = []
    for reward, info in zip(rewards, infos[1:], strict=True):
        error = info["measured_error_m"]
        assert error.shape == (3,) and info["measured"] == bool(np.all(np.isfinite(error)))
        penalty = ERROR_CAP if not info["measured"] else min(
            float(np.sum((error / np.array(BOUNCE_SPREAD_M)) ** 2)), ERROR_CAP)
        hits = info["ground_truth"]["successful_hits"]
        assert reward == pytest.approx(HIT_BONUS * (hits - counted) - penalty, abs=1e-9)
        counted = hits
        penalties.append(penalty)
    assert sum(rewards) == pytest.approx(HIT_BONUS * counted - sum(penalties))


def test_envs_terminates_when_the_ball_is_lost(lab_env: PaddleAimEnv) -> None:
    """lab1989 with aim = target (seed 0) loses the ball after the first hit (measured: 2
    steps, no hit down): terminated, not truncated, and the referee says lost."""
    step, (obs, _, terminated, truncated, info) = _step_to_end(lab_env, 0, 10)
    assert terminated and not truncated, step
    assert info["ground_truth"]["ball_lost"]
    assert lab_env.observation_space.contains(obs)
    assert info["ground_truth"]["successful_hits"] == lab_env.episode.result().hits
    with pytest.raises(RuntimeError, match="call reset"):
        lab_env.step(np.zeros(3))


def test_envs_truncates_at_the_episode_cap(ideal_env: PaddleAimEnv) -> None:
    """At max_hits = 6 the sixth step swings the last hit and ends when its ball has come
    down: truncated, with all six hits counted by the referee."""
    step, (_, _, terminated, truncated, info) = _step_to_end(ideal_env, 14, 8)
    assert step == 6 and truncated and not terminated
    assert info["ground_truth"]["successful_hits"] == 6 == ideal_env.episode.result().hits


def test_envs_time_limit_truncates() -> None:
    env = gym.make(ENV_ID, world="ideal", max_episode_steps=2)
    env.reset(seed=0)
    assert env.step(np.zeros(3))[3] is False
    _, _, terminated, truncated, _ = env.step(np.zeros(3))
    assert truncated and not terminated
    env.close()


def test_envs_actions_are_clipped_and_checked(ideal_env: PaddleAimEnv) -> None:
    ideal_env.reset(seed=15)
    *_, info = ideal_env.step([5.0, -5.0, 0.0])
    assert np.allclose(info["aim_m"], np.array(task.TARGET) + [0.3, -0.3, 0.0])
    with pytest.raises(ValueError, match="The action must be 3 finite numbers"):
        ideal_env.step([np.nan, 0.0, 0.0])
    # Not numbers: numpy would read the strings and the flags as floats (True: 1 m, clipped
    # to 0.3), and take the complex number's real part.
    for action in (["0.1", "0", "0"], [True, False, False], [0.1 + 1j, 0.0, 0.0]):
        with pytest.raises(ValueError, match=r"The action must be 3 finite numbers .*"
                                             r"\(not numbers\) instead"):
            ideal_env.step(action)
    ideal_env.step(np.zeros(3, dtype=np.float32))  # any real dtype is an action


def test_envs_parameters_are_validated() -> None:
    with pytest.raises(ValueError, match="'max_hits' parameter must be an int >= 2"):
        PaddleAimEnv("ideal", max_hits=1)
    with pytest.raises(ValueError, match="'render_mode' parameter"):
        PaddleAimEnv("ideal", render_mode="human")
    with pytest.raises(ValueError, match="'error_scale_m' parameter"):
        PaddleAimEnv("ideal", error_scale_m=(0.07, 0.0, 0.01))
    for bad in (3, None):  # was "unknown world '3'", as if 3 were a name
        with pytest.raises(TypeError, match="The world must be a WorldParams, a built-in "):
            PaddleAimEnv(bad)


def test_envs_import_without_gymnasium_names_the_extra() -> None:
    """Without gymnasium, importing juggler.envs fails with one line naming the extra."""
    code = ("import sys; sys.modules['gymnasium'] = None\n"
            "try:\n    import juggler.envs\n"
            "except ModuleNotFoundError as exc:\n    print(exc)\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    message = out.stdout.strip()
    assert "\n" not in message and "pip install 'juggler[gym]'" in message, message


def test_envs_default_path_needs_no_opengl(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without a render mode nothing makes a renderer: reset, step, render and close work
    with mujoco.Renderer unusable."""

    def no_renderer(*args, **kwargs):
        raise AssertionError("the default path made a mujoco.Renderer")

    monkeypatch.setattr("mujoco.Renderer", no_renderer)
    env = PaddleAimEnv("ideal")
    env.reset(seed=0)
    env.step(np.zeros(3))
    assert env.render() is None
    env.close()


_GL_PROBE = """
import mujoco
model = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size="0.1"/></worldbody></mujoco>')
renderer = mujoco.Renderer(model, 16, 16)
renderer.render()
renderer.close()
"""


def test_envs_render_rgb_array() -> None:
    """An (height, width, 3) uint8 frame that shows something, from MuJoCo's offscreen
    renderer, and the checker's render checks; skipped when no OpenGL context can be made
    (probed in a child process: a broken backend can abort the interpreter, not raise)."""
    probe = subprocess.run([sys.executable, "-c", _GL_PROBE], capture_output=True, text=True,
                           timeout=120)
    if probe.returncode != 0:
        reason = (probe.stderr.strip().splitlines() or [f"exit {probe.returncode}"])[-1]
        skip_without_gl(f"no OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}): "
                        f"{reason}")
    env = gym.make(ENV_ID, world="ideal", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 0  # not a blank image
    env.step(np.zeros(3))
    assert not np.array_equal(env.render(), frame)  # the ball has moved
    # A rendering environment copies (its renderer, a live context, did not), and the copy
    # renders the same frame with its own renderer, its episode going on alike.
    import copy
    import pickle

    twin = copy.deepcopy(env.unwrapped)
    assert np.array_equal(twin.render(), env.render())
    assert twin._renderer is not env.unwrapped._renderer
    assert np.array_equal(twin.step(np.zeros(3))[0], env.step(np.zeros(3))[0])
    pickle.loads(pickle.dumps(env.unwrapped)).close()
    twin.close()
    # Wider than the model's 640 x 480 buffer: enlarged to fit.
    wide = gym.make(ENV_ID, world="ideal", render_mode="rgb_array", width=800, height=600)
    wide.reset(seed=0)
    assert wide.render().shape == (600, 800, 3)
    wide.close()
    with pytest.raises(ValueError, match=r"'width' parameter must be an int in \[1, 4096\]"):
        gym.make(ENV_ID, world="ideal", width=5000)
    env.close()
    env.close()
    # With a context, Gymnasium's checker also renders every declared mode.
    env = gym.make(ENV_ID, world="ideal", render_mode="rgb_array", width=160, height=120)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_envs_cem_example_runs_with_a_tiny_budget() -> None:
    """The example's smoke test: one iteration of two candidates, prints before and after."""
    script = Path(__file__).resolve().parents[1] / "examples" / "cem_linear_policy.py"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    out = subprocess.run([sys.executable, str(script), "--iterations", "1", "--population",
                          "2", "--episodes", "1", "--eval-episodes", "1", "--max-hits", "3",
                          "--world", "ideal", "--seed", "0"],
                         capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "before (aim = target): hits per episode [3]: mean 3.00 (no CI: one run)" in (
        out.stdout), out.stdout
    assert "1 of 1 run reached the cap of 3" in out.stdout, out.stdout
    assert "after: hits per episode" in out.stdout, out.stdout
    refused = subprocess.run([sys.executable, str(script), "--max-hits", "1"],
                             capture_output=True, text=True, env=env, timeout=120)
    assert refused.returncode == 2 and "--max-hits must be >= 2, got 1" in refused.stderr


# ---------------------------------------------------------------------- learners as policies
def _drive(env, policy, world_seed: int) -> tuple[list[np.ndarray], dict]:
    obs, info = env.reset(seed=0, options={"world_seed": world_seed})
    policy.reset(info)
    aims = []
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        aims.append(info["aim_m"])
        policy.observe({k: v for k, v in info.items() if k != "ground_truth"})
        if terminated or truncated:
            return aims, info


def test_learner_policy_drives_the_env_as_the_runner_does() -> None:
    """rls learning online through the env makes the runner's aims to the bit on the same
    world seed (no action there reaches the box's edge), and the same hits."""
    from juggler.envs import LearnerPolicy
    from juggler.experiments.runner import run_episode
    from juggler.learning import make_learner
    from juggler.world.lab import Lab
    from juggler.world.params import load_world

    env = PaddleAimEnv("lab1989", max_hits=30)
    policy = LearnerPolicy("rls")
    aims, info = _drive(env, policy, world_seed=5)
    env.close()
    run = run_episode(Lab(load_world("lab1989")), make_learner("rls"), seed=5, max_hits=30,
                      online_learning=True)
    # The two agree; 9 pins their number (measured), so that a change in either shows.
    assert run.hits == info["ground_truth"]["successful_hits"] == 9
    np.testing.assert_array_equal(np.array(aims), np.array([row.aim for row in run.rows]))
    assert policy.learned == sum(row.executed and row.result is not None for row in run.rows)


def test_learner_policy_seeds_an_exploring_learner_as_the_runner_does(tmp_path,
                                                                    monkeypatch) -> None:
    """A learner drawing from ``self.rng`` makes the runner's aims to the bit through the env,
    once ``policy.reset(info)`` has given it the episode's generator; two episodes of other
    world seeds draw other numbers, and the same world seed again the same ones."""
    from conftest import EXPLORING_LEARNER

    from juggler.envs import LearnerPolicy
    from juggler.experiments.runner import run_episode
    from juggler.learning import make_learner
    from juggler.world.lab import Lab
    from juggler.world.params import load_world

    (tmp_path / "exploring_env.py").write_text(EXPLORING_LEARNER)
    monkeypatch.syspath_prepend(str(tmp_path))
    env = PaddleAimEnv("lab1989", max_hits=6)
    episodes = {}
    for world_seed in (3, 4, 3):
        policy = LearnerPolicy("exploring_env:Exploring", learn=False)
        episodes.setdefault(world_seed, []).append(np.array(_drive(env, policy, world_seed)[0]))
    env.close()
    run = run_episode(Lab(load_world("lab1989")), make_learner("exploring_env:Exploring"),
                      seed=3, max_hits=6)
    # The env stops at its cap of 6 hits; the runner's run goes on to the hit after.
    assert len(episodes[3][0]) == 6 and run.hits == 6
    np.testing.assert_array_equal(episodes[3][0], np.array([row.aim for row in run.rows[:6]]))
    np.testing.assert_array_equal(episodes[3][0], episodes[3][1])
    assert not np.array_equal(episodes[3][0][0], episodes[4][0][0])


def test_learner_policy_frozen_and_checked() -> None:
    from juggler.envs import LearnerPolicy
    from juggler.learning import ConstantCorrectionLearner

    learner = ConstantCorrectionLearner(initial_correction=(0.05, -0.02, 0.0))
    policy = LearnerPolicy(learner, learn=False)
    env = PaddleAimEnv("ideal", max_hits=4)
    obs, reset_info = env.reset(seed=1)
    with pytest.raises(RuntimeError, match=r"call policy.reset\(info\)"):
        policy.act(obs)
    with pytest.raises(ValueError, match="takes the info dict that env.reset returns"):
        policy.reset({"world": "ideal"})
    policy.reset(reset_info)
    np.testing.assert_allclose(policy.act(obs), (-0.05, 0.02, 0.0))
    _, _, _, _, info = env.step(policy.act(obs))
    record = policy.observe(info)
    assert record is not None and policy.learned == 0
    np.testing.assert_array_equal(learner.correction_, (0.05, -0.02, 0.0))  # not updated
    env.close()
    with pytest.raises(RuntimeError, match="follows act"):
        policy.observe(info)
    with pytest.raises(ValueError, match="parameters are for a learner given by name"):
        LearnerPolicy(learner, min_records=3)
    with pytest.raises(ValueError, match="Unknown learner"):
        LearnerPolicy("nonesuch")
    with pytest.raises(ValueError, match="observation must be 9 finite numbers"):
        policy.act(np.zeros(4))
    with pytest.raises(ValueError, match="observation must be 9 finite numbers.*not finite"):
        policy.act(np.full(9, np.nan))
    with pytest.raises(ValueError, match="apex height must be above"):
        LearnerPolicy("rls", target=(0.0, 0.0, 0.0))
    with pytest.raises(TypeError, match="needs a learner"):
        LearnerPolicy(ConstantCorrectionLearner)  # the class, not an instance
    # A policy on another target than the environment's would learn shifted results.
    other = LearnerPolicy("none", target=(0.0, 0.0, 1.2))
    other.reset(reset_info)
    other.act(obs)
    with pytest.raises(ValueError, match=r"environment's target is \[0.0, 0.0, 1.0\], this "
                                         r"policy's \[0.0, 0.0, 1.2\]"):
        other.observe(info)


def test_learner_policy_takes_a_learner_that_only_has_the_contracts_methods() -> None:
    """As the registry does for a class: no subclassing of Learner needed."""
    from types import SimpleNamespace

    from juggler.envs import LearnerPolicy

    duck = SimpleNamespace(is_fitted=True, update=None, reset=None, fit=None,
                           propose_aim=lambda target, state: np.subtract(target, (0.01, 0, 0)))
    policy = LearnerPolicy(duck)
    policy.reset({"world_seed": 0})  # a duck has no generator to seed: left as it is
    np.testing.assert_allclose(policy.act(np.r_[1.0, np.zeros(8)]), (-0.01, 0.0, 0.0))


def test_envs_impossible_targets_are_refused_when_made() -> None:
    with pytest.raises(ValueError, match="apex height must be above a resting ball's centre"):
        PaddleAimEnv("ideal", target=(0.0, 0.0, -1.0))
    with pytest.raises(ValueError, match="landing point .x, y. must lie on the paddle"):
        PaddleAimEnv("ideal", target=(5.0, 5.0, 1.0))
    # The world's paddle, not the nominal one: on a 0.2 m paddle x = 0.15 m lands off it.
    from juggler.world.params import load_world

    small = load_world("ideal").with_value("paddle.size_m", 0.2)
    with pytest.raises(ValueError, match=r"\|x\| and \|y\| <= 0.1 m"):
        PaddleAimEnv(small, target=(0.15, 0.0, 1.0))
    assert PaddleAimEnv("ideal", target=(0.15, 0.0, 1.0)).target[0] == 0.15


def test_envs_render_without_opengl_raises_one_clear_error_every_time(monkeypatch) -> None:
    """The renderer is probed (in a child process) before MuJoCo's is made, once: without a
    context every call raises RenderUnavailable naming MUJOCO_GL, and none retries (a
    second attempt at a broken backend can abort the interpreter)."""
    from juggler.experiments import video

    probes = []

    def no_gl() -> None:
        probes.append(1)
        raise video._unavailable("no context here")

    def no_renderer(*args, **kwargs):
        raise AssertionError("a mujoco.Renderer was made without a working context")

    monkeypatch.setattr(video, "check_rendering", no_gl)
    monkeypatch.setattr("mujoco.Renderer", no_renderer)
    env = PaddleAimEnv("ideal", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(2):
        with pytest.raises(video.RenderUnavailable, match="set MUJOCO_GL=egl"):
            env.render()
    assert len(probes) == 1
    env.close()


@pytest.mark.parametrize(("preset", "expected"), [
    ({}, "egl"), ({"DISPLAY": ":0"}, "unset"), ({"MUJOCO_GL": "osmesa"}, "osmesa")])
def test_importing_juggler_names_egl_headless_as_the_command_line_does(preset, expected) -> None:
    """Without a screen, the Python API picks EGL as ``juggler`` does (videos rendered from
    the command line, then ``env.render()`` failing in Python, was the trap); a screen or a
    user's own MUJOCO_GL is left alone."""
    from juggler.envs import RenderUnavailable  # where the README says it is

    assert issubclass(RenderUnavailable, Exception)
    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    env.update(preset, PYTHONPATH=os.pathsep.join(sys.path))
    code = "import os, juggler; print(os.environ.get('MUJOCO_GL', 'unset'))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == expected
