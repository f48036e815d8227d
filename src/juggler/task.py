"""The task every hit serves, and the layout of the task-level vectors.

A hit's **target**, the **aim** a learner proposes for it and the **result** the robot measures
share one layout, ``(x_m, y_m, apex_z_m)``: where the ball should land (or did land) next on
the paddle, in paddle coordinates (m, see :mod:`juggler.geometry`), and how high the ball
centre should rise (or rose) above the paddle (m). Error = result - target.

The robot, the learners and the experiments all read the target from here, so there is one
home for it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from juggler import geometry
from juggler.validation import finite_vector

TARGET: tuple[float, float, float] = (0.0, 0.0, 1.0)
"""The paper's task goal for every hit: land at the paddle centre after rising to 1.0 m
(section 3.1)."""

COMPONENTS: tuple[str, str, str] = ("x", "y", "z")
"""Names of the task vector's components, in order: landing x, landing y, apex height z."""

TASK_VECTOR = "(x_m, y_m, apex_z_m)"
"""Layout of target, aim and result, as error messages and docstrings name it."""


def checked_target(target: ArrayLike, what: str = "The 'target' parameter") -> np.ndarray:
    """``target`` as a new float array (3,), or ``ValueError`` naming ``what`` unless it is a
    task the paddle can serve: three finite numbers, the landing point on the (nominal,
    square) paddle, |x|, |y| <= PADDLE_SIZE_M / 2, and the apex of the ball's centre above a
    ball resting on it, z > BALL_DIAMETER_M / 2 (m). Otherwise every swing would be refused
    or every ball land off the paddle."""
    array = finite_vector(what, target, 3, TASK_VECTOR)
    half = 0.5 * geometry.PADDLE_SIZE_M
    if max(abs(array[0]), abs(array[1])) > half:
        raise ValueError(f"{what} {array.tolist()}: the landing point (x, y) must lie on the "
                         f"paddle, |x| and |y| <= {half:g} m")
    if array[2] <= 0.5 * geometry.BALL_DIAMETER_M:
        raise ValueError(f"{what} {array.tolist()}: the apex height must be above a resting "
                         f"ball's centre, > {0.5 * geometry.BALL_DIAMETER_M:g} m")
    return array
