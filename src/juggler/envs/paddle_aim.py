"""``juggler/PaddleAim-v0``: choose the aim of every hit, see only what the robot sees.

One step is one hit of the juggling run driven by :class:`juggler.experiments.runner.Episode`:

    reset  ->  drop the ball; the robot watches until hit 1 is due  ->  observation of hit 1
    step(a)  ->  the robot swings with aim = target + a, measures the result with its
                 cameras, watches until the next hit is due  ->  observation of that hit

The action ``a = (dx_m, dy_m, dz_m)`` is the offset of the aim from the task target
(:data:`juggler.task.TARGET`): the robot's models are asked to send the ball to
``target + a``. (The learners in :mod:`juggler.learning` write the same correction with the
other sign, ``aim = target - Δaim``.)

The observation is the robot's own knowledge only (its state estimate from vision and the
result it measured), never the simulator's ground truth. The reward is not: its bonus per
hit is the referee's count of the hits that came down on the paddle (ground truth, as a
person watching the real lab would count them), and ``terminated`` is the referee's end of
the run; only its error term is the robot's own measurement. A policy trained on it has
learned from that count as well, where the learners of :mod:`juggler.learning` learn from
the measured results alone. ``info`` carries the count under ``"ground_truth"``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike

from juggler import task
from juggler.experiments import paper
from juggler.experiments.runner import Episode
from juggler.experiments.video import MAX_FRAME_PX
from juggler.learning.records import HitState
from juggler.robot.controller import HitLog
from juggler.validation import finite_vector, int_parameter, positive_float_parameter
from juggler.world.lab import Lab
from juggler.world.params import WorldParams, world_argument

AIM_OFFSET_BOUND_M = (0.3, 0.3, 0.3)
"""Largest offset of the aim from the target, per component (m).

x, y: lab1989's first hit misses by about (-0.22, +0.25) m on average (up to 0.35 m in y for
a ball met behind the centre; the paper's was (-0.26, +0.46)), so the correction must reach
past a quarter metre; a constant offset (0.22, -0.25, -0.12) m lifts lab1989's mean run from
about 2 to about 9 hits. Past about 0.3 m in y the swing runs into joint 3's position and
acceleration limits and is refused, so a larger box would only offer refused swings.
apex z: aims from 0.7 to 1.3 m; the lab's apex errors are about 0.1-0.2 m, and a lower apex
shortens the flight below the ~0.75 s the robot needs to see, fit and plan the next hit.
"""
BOUNCE_SPREAD_M = paper.BOUNCE_STD_M
"""The reward's unit of task error (m): the spread of a hit's result at a fixed aim.

These are the paper's measured per-hit spreads (landing x and y, apex height), which lab1989's
``paddle.surface_tilt_std_rad`` and ``paddle.restitution_std`` are tuned to reproduce (see
``world/worlds/lab1989.toml``). The world files hold those spreads as an angle and a
restitution, not in metres, and the ideal world has none, so every world uses this fixed
scale: an error of one unit is as close as the noise of the real lab lets a hit come.
"""
ERROR_CAP = 25.0
"""Most one hit's squared error can cost, in squared units of ``BOUNCE_SPREAD_M`` (5 units):
a hit that far off is simply bad, and a bounded penalty keeps the hit bonus meaningful."""
HIT_BONUS = 50.0
"""Reward per hit that came down on the paddle: twice ``ERROR_CAP``, so that a hit that comes
down always earns more than its error can cost, and losing the ball early never pays."""
DEFAULT_MAX_HITS = 100
"""The episode's own cap on hits (the registered TimeLimit is the same)."""

# Observation layout and bounds. The bounds are far beyond what a ball kept on the 0.46 m
# paddle produces (contact within 0.23 m of the centre, incoming speed ~4.4 m/s for a 1 m
# apex); a stray estimate beyond them is clipped so that every observation lies in the space.
OBSERVATION_FIELDS = ("hit_index", "contact_x_m", "contact_y_m",
                      "incoming_vx_mps", "incoming_vy_mps", "incoming_vz_mps",
                      "last_error_x_m", "last_error_y_m", "last_error_z_m")
"""Names of the observation's components, in order."""
_CONTACT_BOUND_M = 1.0
_HORIZONTAL_SPEED_BOUND_MPS = 5.0
_FALL_SPEED_BOUND_MPS = 10.0
_ERROR_BOUND_M = 2.0

RENDER_CAMERA = {"lookat": (0.0, -0.2, 0.5), "distance": 2.8, "azimuth": 120.0,
                 "elevation": -12.0}
"""The free camera of ``render()``: the paddle and the ball's flight up to ~1.3 m, from the
front right and a little above."""


class PaddleAimEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """Juggle by choosing where to aim each hit; ``juggler/PaddleAim-v0``.

    **Action** ``Box(-b, b, (3,), float64)`` with ``b = AIM_OFFSET_BOUND_M = (0.3, 0.3, 0.3)``
    m: the aim's offset from the target, ``aim = target + action`` in ``(x_m, y_m,
    apex_z_m)``. Actions outside the box are clipped to it; a non-finite action raises.

    **Observation** ``Box((9,), float64)``, the robot's own knowledge when the hit is due
    (``OBSERVATION_FIELDS``):

    ====  ====================  ===============  ==========================================
    idx   field                 bounds           meaning
    ====  ====================  ===============  ==========================================
    0     hit_index             [1, max_hits]    1 for the dropped ball's hit, then 2, ...
    1-2   contact_x/y_m         [-1, 1] m        predicted contact point on the paddle
    3-4   incoming_vx/vy_mps    [-5, 5] m/s      estimated ball velocity at contact
    5     incoming_vz_mps       [-10, 0] m/s     (falling: negative)
    6-8   last_error_x/y/z_m    [-2, 2] m        last measured result - target (0 before
                                                 the first measurement)
    ====  ====================  ===============  ==========================================

    Indices 1-5 are the robot's state estimate (:class:`juggler.learning.records.HitState`,
    from its cameras and forward ballistics); 6-8 come from its measurement of the previous
    hit's flight. After the last step the last hit's state is repeated with its measured error.
    While juggling, 6-7 equal 1-2 less the target's (x, y): the robot measures a hit's landing
    with the same fit of the flight that predicts the next contact.

    **Reward** of the step that swings hit ``k``:

        r_k = bonus * s_k - min(sum_i ((m_k,i - target_i) / sigma_i)^2, cap)

    where ``m_k`` is hit ``k``'s result as the robot measured it (next landing x, y and apex
    height, m), ``sigma = error_scale_m`` (default ``BOUNCE_SPREAD_M`` = (0.07, 0.07, 0.01) m,
    the lab's per-hit spread), ``cap = error_cap`` (default 25) is charged in full when the
    robot measured nothing of the hit, and ``s_k`` is the number of hits the referee saw come
    down on the paddle during the step (``bonus = hit_bonus``, default 50). A hit's ball comes
    down during the *next* step (the step returns when the next hit is due, ~0.25 s before
    contact), except for the capped last hit, whose landing ends the episode; so the return of
    an episode is ``bonus * hits - sum of capped squared errors``.

    **Episode end**: *terminated* when the run fails: the referee says the ball is lost (or
    the robot sees it fall past the paddle first, a swing could not be planned at all, or the
    ball sat unhit until the run's time-out);
    *truncated* when hit ``max_hits`` has come down on the paddle (the episode's own cap; the
    robot swings no more after that hit), or by the TimeLimit wrapper of the registration
    (``max_episode_steps``, default 100).

    **info**: ``hit``, ``aim_m``, ``executed`` and ``note`` (the robot's plan for the hit),
    ``target_m`` (the task's target, which ``measured_error_m`` is taken from),
    ``measured`` (whether the robot measured the hit's result), ``measured_error_m`` (NaN
    where it did not), and ``ground_truth`` (for evaluation only,
    never in the observation): ``successful_hits`` and ``ball_lost``. ``reset`` gives the
    ``world`` name and the ``world_seed`` it drew.

    **Seeding**: ``reset(seed=s)`` reseeds ``np_random``; each reset draws the world seed of
    its episode from ``np_random``, so the same ``s`` gives the same episode bit for bit and
    successive resets give different ones (in a world with random terms: ``ideal`` has none,
    so all its episodes are the same). ``options={"world_seed": n}`` replays the runner's
    episode with seed ``n`` instead.

    Parameters
    ----------
    world
        A built-in world's name (``"lab1989"``, ``"ideal"``, ``"workshop"``), a world file, or
        parameters.
    max_hits
        The episode's own cap on hits (>= 2).
    render_mode
        None, or ``"rgb_array"`` for MuJoCo's offscreen renderer (needs OpenGL: headless,
        set ``MUJOCO_GL=egl`` before MuJoCo is first imported; the default path never
        touches OpenGL).
    hit_bonus, error_cap, error_scale_m
        The reward's terms, above.
    target
        The task target ``(x_m, y_m, apex_z_m)``.
    width, height
        Size of a rendered frame (px), each at most MAX_FRAME_PX (the offscreen buffer is
        enlarged to fit).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(self, world: str | WorldParams = "lab1989", *,
                 max_hits: int = DEFAULT_MAX_HITS, render_mode: str | None = None,
                 hit_bonus: float = HIT_BONUS, error_cap: float = ERROR_CAP,
                 error_scale_m: ArrayLike = BOUNCE_SPREAD_M, target: ArrayLike = task.TARGET,
                 width: int = 640, height: int = 480) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"The 'render_mode' parameter must be None or one of "
                             f"{self.metadata['render_modes']}. Got {render_mode!r} instead.")
        if isinstance(hit_bonus, bool) or not isinstance(hit_bonus, numbers.Real) or not (
                math.isfinite(hit_bonus) and hit_bonus >= 0):
            raise ValueError(f"The 'hit_bonus' parameter must be a finite float >= 0. "
                             f"Got {hit_bonus!r} instead.")
        scale = finite_vector("The 'error_scale_m' parameter", error_scale_m, 3, task.TASK_VECTOR)
        if np.any(scale <= 0):
            raise ValueError(f"The 'error_scale_m' parameter must be three numbers > 0 (m). "
                             f"Got {error_scale_m!r} instead.")
        self.params = world_argument(world)  # a name, a file or WorldParams; else a TypeError
        # The TimeLimit check in check_env needs at least two steps before a truncation.
        self.max_hits = int_parameter("max_hits", max_hits, minimum=2)
        self.render_mode = render_mode
        self.hit_bonus = float(hit_bonus)
        self.error_cap = positive_float_parameter("error_cap", error_cap)
        self.error_scale_m = scale
        self.target = task.checked_target(target, paddle_size_m=self.params.paddle.size_m)
        self.width = int_parameter("width", width, minimum=1, maximum=MAX_FRAME_PX)
        self.height = int_parameter("height", height, minimum=1, maximum=MAX_FRAME_PX)

        bound = np.array(AIM_OFFSET_BOUND_M)
        self.action_space = spaces.Box(-bound, bound, dtype=np.float64)
        low = np.array([1.0, -_CONTACT_BOUND_M, -_CONTACT_BOUND_M,
                        -_HORIZONTAL_SPEED_BOUND_MPS, -_HORIZONTAL_SPEED_BOUND_MPS,
                        -_FALL_SPEED_BOUND_MPS, -_ERROR_BOUND_M, -_ERROR_BOUND_M,
                        -_ERROR_BOUND_M])
        high = np.array([float(self.max_hits), _CONTACT_BOUND_M, _CONTACT_BOUND_M,
                         _HORIZONTAL_SPEED_BOUND_MPS, _HORIZONTAL_SPEED_BOUND_MPS, 0.0,
                         _ERROR_BOUND_M, _ERROR_BOUND_M, _ERROR_BOUND_M])
        self.observation_space = spaces.Box(low, high, dtype=np.float64)

        self.lab = Lab(self.params)
        self.episode: Episode | None = None
        """The runner's episode being stepped. It holds ground truth (its referee, its lab):
        read it for evaluation only, e.g. ``env.unwrapped.episode.result()`` once the
        episode has terminated or reached ``max_hits`` (a run cut by the TimeLimit wrapper
        is not over: ``result()`` then raises)."""
        self._state: HitState | None = None  # the due hit's state estimate
        self._error = np.zeros(3)  # the last measured error (m)
        self._successes = 0  # hits the referee has seen come down, so far
        self._renderer: mujoco.Renderer | None = None
        self._render_unavailable: Exception | bool | None = None  # None: not probed yet
        self._camera: mujoco.MjvCamera | None = None

    # ------------------------------------------------------------------ the Gymnasium API
    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Drop the ball and watch until hit 1 is due; its observation and the world seed."""
        super().reset(seed=seed)
        if options is None:
            options = {}
        if not isinstance(options, Mapping):
            raise TypeError(f"reset options must be a dict (or None), e.g. {{'world_seed': 3}}. "
                            f"Got {options!r} instead.")
        unknown = set(options) - {"world_seed"}
        if unknown:
            raise ValueError(f"reset options: unknown key(s) {sorted(unknown)}: expected "
                             f"'world_seed'")
        # Drawn even when the caller names the world seed, so that np_random advances alike.
        world_seed = int(self.np_random.integers(2**63 - 1))
        if "world_seed" in options:
            world_seed = int_parameter("world_seed", options["world_seed"], minimum=0)
        self.episode = Episode(self.lab, seed=world_seed, max_hits=self.max_hits,
                               target=self.target)
        self._error = np.zeros(3)
        self._successes = 0
        seen = self.episode.next_hit()
        if seen is None:  # the drop never came due: the world is broken, not the policy
            raise RuntimeError(f"world {self.params.name!r}, world seed {world_seed}: the "
                               "dropped ball never came due for a first hit (the robot saw "
                               "too little of its fall: see cameras.frame_rate_hz and "
                               "cameras.field_of_view_m against release.height_m)")
        self.episode.take_measured()  # nothing is measured before the first hit
        self._state = seen.state
        # What ran, as every output of juggler records it: the env's id stays, while a
        # built-in world's numbers change with its version.
        return self._observation(), {"world": self.params.name,
                                     "world_version": self.params.version,
                                     "world_hash": self.params.parameter_hash(),
                                     "world_seed": world_seed}

    def step(self, action: ArrayLike) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Swing at the due ball with ``aim = target + action``; watch until the next hit."""
        episode = self.episode
        if episode is None or episode.over or self._state is None:
            raise RuntimeError("no hit is due: call reset() first (and again after the "
                               "episode has terminated or reached its own cap of max_hits; "
                               "after a TimeLimit wrapper's truncation the episode itself "
                               "could go on, but reset() is what Gymnasium expects)")
        offset = finite_vector("The action", action, 3, "(dx_m, dy_m, dz_m)")
        offset = np.clip(offset, self.action_space.low, self.action_space.high)
        index = self._state.hit_index
        plan = episode.hit(self.target + offset)
        if index >= self.max_hits:
            episode.stop()  # the cap: swing no more, let this hit's ball come down
        seen = episode.next_hit()
        measured = _result_of(episode.take_measured(), index)
        error = None if measured is None else measured - self.target
        if error is not None:
            self._error = error
        if seen is not None:
            self._state = seen.state

        referee = episode.referee
        successes = referee.successful_hits()
        new_successes, self._successes = successes - self._successes, successes
        penalty = (self.error_cap if error is None else
                   min(float(np.sum((error / self.error_scale_m) ** 2)), self.error_cap))
        reward = self.hit_bonus * new_successes - penalty

        truncated = episode.over and successes >= referee.max_hits
        terminated = episode.over and not truncated
        info = {
            "hit": index,
            "aim_m": np.array(plan.aim, dtype=float),
            "target_m": self.target.copy(),
            "executed": plan.executed,
            "note": plan.note,
            # Always three floats (NaN where nothing was measured): a vector env stacks one
            # dtype whichever of its environments answers first.
            "measured": error is not None,
            "measured_error_m": np.full(3, np.nan) if error is None else error.copy(),
            "ground_truth": {"successful_hits": successes,
                             "ball_lost": bool(episode.lab.truth.ball_lost)},
        }
        return self._observation(), float(reward), bool(terminated), bool(truncated), info

    def render(self) -> np.ndarray | None:
        """An RGB frame (height, width, 3) of the lab now, from ``RENDER_CAMERA``; None
        unless ``render_mode="rgb_array"``.

        Raises
        ------
        juggler.experiments.video.RenderUnavailable
            Where no OpenGL context can be made (set ``MUJOCO_GL=egl`` on a headless
            machine); again on every later call, without retrying.
        """
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            # Made on first use: only rendering needs an OpenGL context. Probed first, in a
            # child process, once per environment: without one, MuJoCo's renderer raises a
            # FatalError and a second attempt can abort the interpreter.
            from juggler.experiments.video import (
                RenderUnavailable,
                check_rendering,
                claim_opengl,
                make_scene_renderer,
            )

            claim_opengl()  # a forked child of a rendering process would hang below
            if self._render_unavailable is None:
                try:
                    check_rendering()
                except RenderUnavailable as exc:
                    self._render_unavailable = exc
                else:
                    self._render_unavailable = False
            if self._render_unavailable:
                raise RenderUnavailable(str(self._render_unavailable))
            self._renderer = make_scene_renderer(self.lab, self.width, self.height)
            self._camera = mujoco.MjvCamera()
            self._camera.lookat[:] = RENDER_CAMERA["lookat"]
            self._camera.distance = RENDER_CAMERA["distance"]
            self._camera.azimuth = RENDER_CAMERA["azimuth"]
            self._camera.elevation = RENDER_CAMERA["elevation"]
        self._renderer.update_scene(self.lab.data, camera=self._camera)
        return self._renderer.render()

    def __getstate__(self) -> dict[str, Any]:
        """For pickle and deepcopy: everything but the renderer, a live OpenGL context that
        cannot be copied; a copy makes its own on its first ``render()``."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        state["_camera"] = None
        return state

    def close(self) -> None:
        """Release the renderer and the lab's own renderer, if any; safe to call twice."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.lab.close()
        super().close()

    # ------------------------------------------------------------------ helpers
    def _observation(self) -> np.ndarray:
        """The robot's state estimate of the due hit and its last measured error, clipped to
        the observation space (a new array every call)."""
        state = self._state
        assert state is not None
        obs = np.array([float(state.hit_index), *state.contact_xy_m,
                        *state.incoming_velocity_mps, *self._error], dtype=np.float64)
        return np.clip(obs, self.observation_space.low, self.observation_space.high)


def _result_of(logs: list[HitLog], hit_index: int) -> np.ndarray | None:
    """The measured result (m) of hit ``hit_index`` among freshly measured logs, if any."""
    for log in logs:
        if log.plan.hit_index == hit_index and log.result is not None:
            return np.asarray(log.result, dtype=float)
    return None
