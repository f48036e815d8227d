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


def checked_target(target: ArrayLike, what: str = "The 'target' parameter", *,
                   paddle_size_m: float = geometry.PADDLE_SIZE_M) -> np.ndarray:
    """``target`` as a new float array (3,), or ``ValueError`` naming ``what`` unless it is a
    task the paddle can serve: three finite numbers, the landing point on the square paddle
    of side ``paddle_size_m`` (the nominal one's, unless a world's is given), |x|, |y| <=
    paddle_size_m / 2, and the apex of the ball's centre above a ball resting on it, z >
    BALL_DIAMETER_M / 2 (m). Otherwise every swing would be refused or every ball land off
    the paddle.

    The apex has no upper bound here: how high the arm can send the ball depends on the
    world and the incoming ball (on ``ideal``, targets of 1.5 and 2.0 m are served, and at
    2.5 m the second hit is refused by joint 3's acceleration limit); beyond it every swing
    is refused, each with its reason in its plan's note."""
    array = finite_vector(what, target, 3, TASK_VECTOR)
    half = 0.5 * paddle_size_m
    if max(abs(array[0]), abs(array[1])) > half:
        raise ValueError(f"{what} {array.tolist()}: the landing point (x, y) must lie on the "
                         f"paddle, |x| and |y| <= {half:g} m")
    if array[2] <= 0.5 * geometry.BALL_DIAMETER_M:
        raise ValueError(f"{what} {array.tolist()}: the apex height must be above a resting "
                         f"ball's centre, > {0.5 * geometry.BALL_DIAMETER_M:g} m")
    return array
