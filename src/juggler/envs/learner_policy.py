"""Any juggler learner as a policy of ``juggler/PaddleAim-v0``.

The learners of :mod:`juggler.learning` and the environment speak of the same aim with
opposite signs: a learner proposes ``aim = target - Δaim`` from the robot's state estimate,
the environment takes ``action = aim - target``. :class:`LearnerPolicy` translates, so that a
registered learner (by name, with its parameters) or your own instance can be run, compared
and used as a baseline (or as the base of a residual policy: ``action = policy.act(obs) +
your offset``) in the environment:

    env = gym.make("juggler/PaddleAim-v0", world="lab1989")
    policy = LearnerPolicy("rls")                 # learns online from every measured hit
    obs, info = env.reset(seed=0)
    policy.reset(info)                            # the learner's generator for this episode
    while True:
        obs, reward, terminated, truncated, info = env.step(policy.act(obs))
        policy.observe(info)
        if terminated or truncated:
            break

It sees what the environment's observation and ``info`` give the robot: the state estimate
(observation indices 0-5), the aim the robot used (``info["aim_m"]``, after the action's
clipping) and the result it measured (``info["measured_error_m"]`` plus the target); it never
reads ``info["ground_truth"]``. It learns, like the episode runner's online learning, from a
hit that was executed and measured, and from nothing else.

``reset(info)`` after each ``env.reset`` gives the learner (:attr:`Learner.rng`) the
generator the episode runner gives a run of the same world seed (``info["world_seed"]``), so
a learner that explores draws the same numbers here as in ``juggler juggle``, and the same on
every rerun. ``act`` refuses to run before the first ``reset``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from juggler import task
from juggler.experiments.runner import choose_aim, seed_learner
from juggler.learning import Learner, make_learner
from juggler.learning.records import HitRecord, HitState
from juggler.learning.registry import CONTRACT
from juggler.validation import bool_parameter, finite_vector


class LearnerPolicy:
    """A learner driving ``juggler/PaddleAim-v0``: ``act(observation) -> action``, then
    ``observe(info)`` after the step.

    Parameters
    ----------
    learner
        A registered learner's name (``juggler learners``), ``module:Class`` or
        ``file.py:Class``, or a learner instance (used as it is, not copied).
    learn
        Update the learner from every executed, measured hit (True), or keep it frozen.
    target
        The environment's task target ``(x_m, y_m, apex_z_m)`` (its ``target`` parameter).
    **params
        The learner's parameters, when it is given by name.

    Attributes
    ----------
    learner : Learner
    aimed_at_target : int
        Hits for which the learner could not propose yet (``NotFittedError``): the action
        was 0, the aim the target itself, as in the episode runner.
    learned : int
        Records the learner was updated with.
    """

    def __init__(self, learner: Learner | str, *, learn: bool = True,
                 target: ArrayLike = task.TARGET, **params: Any) -> None:
        if isinstance(learner, str):
            learner = make_learner(learner, **params)
        elif params:
            raise ValueError("LearnerPolicy: parameters are for a learner given by name; "
                             f"got an instance and {sorted(params)}")
        # Any object with the contract's methods, as the registry accepts for a class.
        if isinstance(learner, type) or not all(hasattr(learner, m) for m in CONTRACT):
            raise TypeError(f"LearnerPolicy needs a learner (an instance with "
                            f"{', '.join(CONTRACT)}) or a learner's name, got {learner!r}")
        self.learner = learner
        self.learn = bool_parameter("learn", learn)
        self.target = task.checked_target(target)
        self.aimed_at_target = 0
        self.learned = 0
        self.world_seed: int | None = None
        """The world seed of the episode the learner was last seeded for (None: not yet)."""
        self._state: HitState | None = None

    def reset(self, info: dict[str, Any]) -> None:
        """Start an episode, from ``env.reset``'s ``info``: seed the learner's generator from
        its ``world_seed``, as the episode runner seeds a run's (``runner.seed_learner``).
        What the learner has learned is kept: online learning goes on across episodes."""
        if not isinstance(info, dict) or "world_seed" not in info:
            raise ValueError("LearnerPolicy.reset takes the info dict that env.reset returns "
                             f"(with its 'world_seed'), got {info!r}")
        self.world_seed = int(info["world_seed"])
        self._state = None
        seed_learner(self.learner, self.world_seed)

    @staticmethod
    def state_of(observation: ArrayLike) -> HitState:
        """The robot's state estimate in an observation (its indices 0-5)."""
        obs = finite_vector("a PaddleAim-v0 observation", observation, 9)
        return HitState(int(round(obs[0])), (float(obs[1]), float(obs[2])),
                        (float(obs[3]), float(obs[4]), float(obs[5])))

    def act(self, observation: ArrayLike) -> np.ndarray:
        """The action for the due hit: the learner's aim less the target (m), shape (3,)."""
        if self.world_seed is None:
            raise RuntimeError("call policy.reset(info) with env.reset's info before the "
                               "first act(): it seeds the learner for the episode")
        state = self.state_of(observation)
        self._state = state
        aim, at_target = choose_aim(self.learner, self.target, state)
        self.aimed_at_target += at_target
        return aim - self.target

    def observe(self, info: dict[str, Any]) -> HitRecord | None:
        """After ``env.step``: the hit's record (state, target, aim used, measured result),
        learned from if ``learn``; None if the hit was not executed or not measured."""
        state, self._state = self._state, None
        if state is None:
            raise RuntimeError("observe() follows act(): no hit was acted on")
        if info.get("hit") != state.hit_index:
            raise ValueError(f"info is of hit {info.get('hit')!r}, the last action was for "
                             f"hit {state.hit_index}")
        target = info.get("target_m")
        if target is not None and not np.array_equal(np.asarray(target, dtype=float),
                                                     self.target):
            # The error is the environment's result - its target: against another target
            # every record's result would be shifted, and the learner would learn that.
            raise ValueError(f"the environment's target is {np.asarray(target).tolist()}, "
                             f"this policy's {self.target.tolist()}: give LearnerPolicy "
                             "the environment's target")
        error = info.get("measured_error_m")
        if (not info.get("executed") or error is None
                or not np.all(np.isfinite(np.asarray(error, dtype=float)))):
            return None  # not executed, or nothing measured (NaN)
        record = HitRecord(state, tuple(self.target.tolist()),
                           tuple(np.asarray(info["aim_m"], dtype=float).tolist()),
                           tuple((self.target + np.asarray(error, dtype=float)).tolist()))
        if self.learn:
            self.learner.update(record)
            self.learned += 1
        return record
