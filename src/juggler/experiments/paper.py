"""The numbers of Aboaf, Drucker & Atkeson (1989) that a run of the protocol is compared with.

All from "Task-Level Robot Learning: Juggling a Tennis Ball More Accurately" (IEEE ICRA 1989);
positions in metres in paddle coordinates, the task vector is ``(x, y, z)`` = where the ball
lands next on the paddle and how high it rises.

- Section 3.1 ("Experiments"): the bounce variability ``BOUNCE_STD_M`` of a ball dropped from
  ``DROP_HEIGHT_M`` onto the still paddle, used as the convergence threshold; the first hit's
  ``TARGET``, ``FIRST_HIT_TRIALS`` averaged trials per iteration and the rows of Figure 2
  (``FIRST_HIT_ROWS``, plotted in Figure 3), ending at ``FIRST_HIT_LEARNED_AIM``.
- Section 3.2: the second hit starts from ``SECOND_HIT_START_AIM`` (the first hit's learned
  aim), takes ``SECOND_HIT_ITERATIONS`` iterations (errors in Figure 4, not tabulated) and ends
  at ``SECOND_HIT_FINAL_AIM``.
- Sections 3 (opening) and 4: juggling statistics ``JUGGLING`` of the three conditions: no
  learning, the learned constant first- and second-hit aims (20 runs), the state-based
  polynomial correction.
- Section 4 ("State-Based, Task-Level Learning Experiments"): the polynomial coefficients
  ``STATE_MODEL_COEFFICIENTS`` of Δaim(x, y) over ``STATE_MODEL_TERMS``, their R²
  ("fitting coefficients") ``STATE_MODEL_R2``, fitted to ``STATE_MODEL_SAMPLES`` hits.
- Section 4 and Figure 5: the error maps' 4 x 4 cells of ``ERROR_MAP_CELL_M`` over
  ``ERROR_MAP_EDGES_M`` and the paper's reading of them, ``ERROR_MAP_NOTES``.
- Section 2: the square paddle of side ``PADDLE_SIDE_M``.

The extracted text of Figure 2 lost the result of the last row; it is restored here from the
table's own arithmetic, result = target + error = (0.00, 0.01, 0.99). The other rows satisfy
aim_{n+1} = aim_n - error_n (equations 4-6) to the printed two decimals.
"""

from __future__ import annotations

from typing import NamedTuple

from juggler import geometry, task
from juggler.learning.polynomial import TERMS

Vec3 = tuple[float, float, float]

PADDLE_SIDE_M = geometry.PADDLE_SIZE_M
"""Side of the square paddle (m), 0.46; section 2 (the design value the lab is built to)."""

DROP_HEIGHT_M = 1.5
"""Height the solenoid drops the ball from (m); sections 3.1 and 3.2."""

BOUNCE_STD_M: Vec3 = (0.07, 0.07, 0.01)
"""One standard deviation of the next landing x, y and of the bounce height z (m) after a
1.5 m drop onto the still paddle; section 3.1. The learning stops when every error component
is below it."""

TARGET: Vec3 = task.TARGET
"""The task goal of every hit: land at the paddle centre after rising to 1.0 m; section 3.1
(the default task, ``juggler.task.TARGET``)."""

FIRST_HIT_TRIALS = 5
"""Trials averaged per learning iteration of the first hit; section 3.1."""


class PaperIteration(NamedTuple):
    """One row of the paper's Figure 2: the aim used and the averaged result and error (m)."""

    aim: Vec3
    result: Vec3
    error: Vec3


FIRST_HIT_ROWS: tuple[PaperIteration, ...] = (
    PaperIteration((0.00, 0.00, 1.00), (-0.26, 0.46, 1.21), (-0.26, 0.46, 0.21)),
    PaperIteration((0.26, -0.46, 0.79), (0.15, -0.23, 1.12), (0.15, -0.23, 0.12)),
    PaperIteration((0.11, -0.23, 0.67), (-0.02, -0.07, 1.00), (-0.02, -0.07, 0.00)),
    PaperIteration((0.13, -0.16, 0.67), (0.00, 0.01, 0.99), (0.00, 0.01, -0.01)),
)
"""Figure 2, "Learning the First Hit" (errors plotted in Figure 3): four iterations of five
averaged trials; the last result is restored as target + error (see the module docstring)."""

FIRST_HIT_LEARNED_AIM: Vec3 = (0.13, -0.16, 0.67)
"""The aim learned for the first hit, "backward, to the right, and low"; section 3.1."""

SECOND_HIT_START_AIM: Vec3 = FIRST_HIT_LEARNED_AIM
"""The second hit started from the first hit's learned aim; section 3.2."""

SECOND_HIT_ITERATIONS = 9
"""Learning iterations of the second hit (single trials for seven, then three averaged);
section 3.2, Figure 4."""

SECOND_HIT_FINAL_AIM: Vec3 = (0.06, -0.12, 0.84)
"""The final aim of the second hit, also used for all later hits; section 3.2."""


class PaperJuggling(NamedTuple):
    """Hits per juggling run reported by the paper; ``None`` where it does not say."""

    runs: int | None
    mean: float
    min: int | None
    max: int | None
    approximate: bool = False


JUGGLING: dict[str, PaperJuggling] = {
    "none": PaperJuggling(runs=None, mean=2, min=None, max=4, approximate=True),
    "constant": PaperJuggling(runs=20, mean=8, min=3, max=23),
    "state_based": PaperJuggling(runs=None, mean=21, min=7, max=70),
}
"""Hits per run: "none" (section 3: "only averages about two hits", "maximum ... is four"),
"constant" (section 4, "Initial Juggling Performance": learned first- and second-hit aims,
20 runs, mean 8, low 3, high 23), "state_based" (section 4, "State-Based, Task-Level Learning
Experiments": mean 21, low 7, high 70; the number of runs is not given)."""

CONDITION_LABELS: dict[str, str] = {
    "none": "no learning",
    "constant": "constant correction",
    "state_based": "state-based polynomial",
}
"""Readable names of the juggling conditions."""

STATE_MODEL_TERMS: tuple[str, ...] = TERMS
"""Terms of the second-order polynomial Δaim(x, y), in the order of the coefficients;
section 4 (the polynomial learner's, ``juggler.learning.polynomial.TERMS``)."""

STATE_MODEL_COEFFICIENTS: dict[str, tuple[float, ...]] = {
    "x": (-0.089, 0.037, -0.426, -0.772, 1.385, -0.603),
    "y": (0.092, 0.188, -1.020, -1.812, 0.037, 7.517),
    "z": (0.196, -0.534, 0.212, -1.648, -2.344, -2.886),
}
"""Coefficients of Δaim_x, Δaim_y, Δaim_z (x, y in m); section 4, the equations after
"State-Based, Task-Level Learning Experiments"."""

STATE_MODEL_R2: dict[str, float] = {"x": 0.24, "y": 0.60, "z": 0.76}
"""Coefficients of determination of the three fits ("24%, 60%, and 76%"); section 4."""

STATE_MODEL_SAMPLES = 160
"""Hits the polynomials were fitted to: the 160 hits of the 20 constant-aim runs; section 4."""

ERROR_MAP_CELL_M = 0.125
"""Side of the 16 square cells of Figure 5 (m); section 4."""

ERROR_MAP_EDGES_M: tuple[float, ...] = (-0.25, -0.125, 0.0, 0.125, 0.25)
"""Cell edges of Figure 5 along x and along y (m): 4 cells of 0.125 m; section 4. (The
figure's caption, "vertical side of outlined box is from -0.4 m to +0.4m", gives the scale
of the errors it plots in each cell, not the cells' extent.)"""

ERROR_MAP_NOTES: dict[str, str] = {
    "x": "before learning the ball is hit too far to the left (negative error) "
         "except from a few cells",
    "y": "before learning the ball is hit too far forward when hit from the near edge",
    "z": "before learning too high when hit from the left side, too low from the right side",
    "after": "after learning the errors are more uniform and much closer to zero",
}
"""The paper's reading of Figure 5, "Performance Errors Before and After Learning"; section 4."""
