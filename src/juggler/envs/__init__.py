"""Gymnasium environments on the episode runner (needs the ``gym`` extra).

``juggler/PaddleAim-v0`` (:class:`juggler.envs.paddle_aim.PaddleAimEnv`): one step is one hit,
the action is the offset of the aim from the task target. Importing this package registers it
(import it before Gymnasium, which loads NumPy: juggler pins NumPy's kernels as it loads)::

    import juggler.envs  # noqa: F401  (registers the ids)
    import gymnasium as gym

    env = gym.make("juggler/PaddleAim-v0", world="lab1989")

Any juggler learner drives it through :class:`juggler.envs.learner_policy.LearnerPolicy`.

A behaviour change of an environment gets a new version id (``-v1``), never a silent edit.
"""

from __future__ import annotations

try:
    import gymnasium
except ModuleNotFoundError as exc:
    if exc.name != "gymnasium":
        raise
    raise ModuleNotFoundError(
        "juggler.envs needs gymnasium, which is not installed: pip install 'juggler[gym]'"
    ) from None

from juggler.envs.learner_policy import LearnerPolicy
from juggler.envs.paddle_aim import PaddleAimEnv
from juggler.experiments.video import RenderUnavailable

__all__ = ["ENV_ID", "LearnerPolicy", "MAX_EPISODE_STEPS", "PaddleAimEnv", "RenderUnavailable"]

ENV_ID = "juggler/PaddleAim-v0"
MAX_EPISODE_STEPS = 100
"""Hits per episode before the TimeLimit wrapper truncates it: enough for a learned policy to
show a long run (the paper's learned runs reached tens of hits), short enough to step through
in seconds (100 steps of ideal, resets included: 1.0 s of wall time on the faster machine of
earlier stops, 1.9 s on an AMD EPYC (Zen 1) of 2026-12-22, zero actions)."""

if ENV_ID not in gymnasium.registry:  # a re-import (importlib.reload) must not warn
    gymnasium.register(id=ENV_ID, entry_point="juggler.envs.paddle_aim:PaddleAimEnv",
                       max_episode_steps=MAX_EPISODE_STEPS)
