"""The task every hit serves, and the layout of the task-level vectors.

A hit's **target**, the **aim** a learner proposes for it and the **result** the robot measures
share one layout, ``(x_m, y_m, apex_z_m)``: where the ball should land (or did land) next on
the paddle, in paddle coordinates (m, see :mod:`juggler.geometry`), and how high the ball
centre should rise (or rose) above the paddle (m). Error = result - target.

The robot, the learners and the experiments all read the target from here, so there is one
home for it.
"""

from __future__ import annotations

TARGET: tuple[float, float, float] = (0.0, 0.0, 1.0)
"""The paper's task goal for every hit: land at the paddle centre after rising to 1.0 m
(section 3.1)."""

COMPONENTS: tuple[str, str, str] = ("x", "y", "z")
"""Names of the task vector's components, in order: landing x, landing y, apex height z."""

TASK_VECTOR = "(x_m, y_m, apex_z_m)"
"""Layout of target, aim and result, as error messages and docstrings name it."""
