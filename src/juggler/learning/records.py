"""What the robot knows about one hit, before it (the state) and after it (the record).

Everything here is the robot's *own* knowledge: its estimates and its vision's measurements in
paddle coordinates (metres, see ``juggler.geometry``), never the simulator's ground truth. That
is the premise of task-level learning: the robot learns from what it can observe of itself.

The three task-level vectors of a hit share one layout, ``(x_m, y_m, apex_z_m)``: where the ball
should land (or did land) on the paddle after the hit, and how high it should rise (or rose)
above the paddle.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from juggler.task import TASK_VECTOR
from juggler.validation import finite_vector


def _float_tuple(
    owner: str, field: str, value: object, length: int, meaning: str
) -> tuple[float, ...]:
    """Validate one field of a frozen dataclass and return it as a tuple of plain floats."""
    array = finite_vector(f"{owner}.{field}", value, length, meaning)
    return tuple(float(component) for component in array)


@dataclass(frozen=True)
class HitState:
    """The robot's own estimate of a hit's state, made before the hit.

    Attributes
    ----------
    hit_index
        1 for the first hit of the dropped ball, 2 for the next, and so on.
    contact_xy_m
        Predicted contact point ``(x, y)`` on the paddle, paddle coordinates (m). This is the
        state the paper's equation 7 conditions on.
    incoming_velocity_mps
        Estimated ball velocity ``(vx, vy, vz)`` just before contact (m/s); ``vz < 0`` falling.
    """

    hit_index: int
    contact_xy_m: tuple[float, float]
    incoming_velocity_mps: tuple[float, float, float]

    def __post_init__(self) -> None:
        index = self.hit_index
        if isinstance(index, bool) or not isinstance(index, numbers.Integral) or index < 1:
            raise ValueError(
                f"HitState.hit_index must be an int >= 1 (1 = first hit of the dropped ball). "
                f"Got {index!r} instead."
            )
        # Frozen: fields are set through object.__setattr__, once, here.
        object.__setattr__(self, "hit_index", int(index))
        object.__setattr__(
            self,
            "contact_xy_m",
            _float_tuple("HitState", "contact_xy_m", self.contact_xy_m, 2, "(x_m, y_m)"),
        )
        object.__setattr__(
            self,
            "incoming_velocity_mps",
            _float_tuple(
                "HitState",
                "incoming_velocity_mps",
                self.incoming_velocity_mps,
                3,
                "(vx_mps, vy_mps, vz_mps)",
            ),
        )

    def on_paddle_face(self, half_size_m: float, ball_radius_m: float) -> bool:
        """Whether the whole ball is predicted to land on the paddle's face:
        ``|x|, |y| <= half_size - ball_radius``. A ball over the edge hits the rim, where the
        robot's flat-paddle models say nothing, so such hits are not practice to learn from."""
        limit = half_size_m - ball_radius_m
        return abs(self.contact_xy_m[0]) <= limit and abs(self.contact_xy_m[1]) <= limit

    @property
    def contact_xy(self) -> np.ndarray:
        """Predicted contact point as an array of shape (2,) (m)."""
        return np.array(self.contact_xy_m)


@dataclass(frozen=True)
class HitRecord:
    """What the robot knows after one hit: state, target, the aim it used, and the result.

    Attributes
    ----------
    state
        The robot's estimate of the hit's state, made before the hit.
    target
        Desired next landing x, y and apex height, ``(x_m, y_m, apex_z_m)``.
    aim
        The task-level command actually used, same layout; the robot's models were asked to
        hit the ball to this point.
    result
        Measured by the robot's vision: next landing x, y and apex height, same layout.
    """

    state: HitState
    target: tuple[float, float, float]
    aim: tuple[float, float, float]
    result: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not isinstance(self.state, HitState):
            raise TypeError(
                f"HitRecord.state must be a HitState. Got {type(self.state).__name__} instead."
            )
        for field in ("target", "aim", "result"):
            value = _float_tuple("HitRecord", field, getattr(self, field), 3, TASK_VECTOR)
            object.__setattr__(self, field, value)

    @property
    def error(self) -> np.ndarray:
        """Performance error ``result - target`` (m), shape (3,): what the paper plots."""
        return np.subtract(self.result, self.target)

    @property
    def correction_needed(self) -> np.ndarray:
        """The correction this hit needed, ``result - aim`` (m), shape (3,).

        With ``aim = target - Δaim`` this is ``Δaim + (result - target)``: the correction that
        was used plus the error that remained, i.e. the paper's equation 6 for this one hit.
        Aiming at ``target - correction_needed`` from the same state would have hit the target
        if the error did not depend on the aim.
        """
        return np.subtract(self.result, self.aim)
