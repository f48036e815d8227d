"""State variables for the regression learners, and their choice by cross-validation.

The paper conditioned its correction on the contact point ``(x, y)`` alone and called the
choice of state variables "an important area for further research" (section 4). The
candidates here are everything a :class:`~juggler.learning.records.HitState` holds, each
centred and scaled by a fixed nominal scale so that one kernel width or one ridge fits all:

    name    variable                                   centre     scale
    x, y    predicted contact point (m)                0          0.1 m
    vx, vy  incoming horizontal velocity (m/s)         0          0.3 m/s
    vz      incoming vertical velocity (m/s)           -4.6       0.4 m/s
    first   hit index, as first hit (1) or later (0)   0          1

(The hit index enters as "first or later": every later hit starts from a similar apex, so a
numeric index would only count. The predicted hit time is not part of the state the robot
hands its learner, so it is not a candidate.)

``features="auto"`` chooses by greedy forward selection: start from no variable (a constant
correction) and add, one at a time, the candidate that lowers the learner's cross-validated
error most; stop when no candidate lowers it by more than ``FORWARD_TOLERANCE`` of itself.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from juggler import geometry
from juggler.learning.records import HitRecord, HitState

CANDIDATES: tuple[str, ...] = ("x", "y", "vx", "vy", "vz", "first")
"""Names of the candidate state variables, in column order."""
CENTRES = np.array([0.0, 0.0, 0.0, 0.0, -4.6, 0.0])
SCALES = np.array([0.1, 0.1, 0.3, 0.3, 0.4, 1.0])
FORWARD_TOLERANCE = 0.03
"""Forward selection stops when the best addition lowers the CV error by less than 3 %: a
smaller gain is within what chance gives an irrelevant variable on ~100 hits. On fewer it is
not: on 20 synthetic sets whose needed correction is pure noise, rls (its first choice at 30
records) chose some variable in 8 and at 120 records in none; lwr at 60 records in 3 of 10.
An early choice is made again as the records grow (rls at every doubling, lwr and gp at
every 25 % more, ``memory.RETUNE_GROWTH``)."""


FACE_HALF_SIZE_M = 0.5 * geometry.PADDLE_SIZE_M
BALL_RADIUS_M = 0.5 * geometry.BALL_DIAMETER_M


def on_face(record: HitRecord) -> bool:
    """Whether a record is practice to learn from: the whole ball was predicted to land on the
    paddle's face (:meth:`HitState.on_paddle_face`, nominal paddle and ball). A ball over the
    edge hits the rim, where the robot's flat-paddle models say nothing; its result (often a
    metre off) would teach a regression about the rim, not about the face."""
    return record.state.on_paddle_face(FACE_HALF_SIZE_M, BALL_RADIUS_M)


def check_features(features: str | Sequence[str], owner: str) -> str | list[str]:
    """Validate a ``features`` parameter: ``"auto"`` or a list of candidate names."""
    if isinstance(features, str):
        if features == "auto":
            return "auto"
        features = [features]
    names = list(features)
    unknown = [name for name in names if name not in CANDIDATES]
    if unknown or len(set(names)) != len(names) or not all(isinstance(n, str) for n in names):
        raise ValueError(
            f"The 'features' parameter of {owner} must be 'auto' or a list of distinct names "
            f"from {list(CANDIDATES)}. Got {features!r} instead.")
    return names


def state_matrix(states: Sequence[HitState]) -> np.ndarray:
    """Scaled candidate variables of ``states``, shape ``(n, 6)`` (dimensionless)."""
    raw = np.array([[s.contact_xy_m[0], s.contact_xy_m[1], *s.incoming_velocity_mps,
                     1.0 if s.hit_index == 1 else 0.0] for s in states], dtype=float)
    return (raw.reshape(-1, len(CANDIDATES)) - CENTRES) / SCALES


def columns(names: Sequence[str]) -> list[int]:
    """Column indices of ``names`` in :func:`state_matrix`."""
    return [CANDIDATES.index(name) for name in names]


def training_data(records: Sequence[HitRecord]) -> tuple[np.ndarray, np.ndarray]:
    """``(Z, V)``: scaled state variables ``(n, 6)`` and needed corrections ``result - aim``
    ``(n, 3)`` (m), the convention of every state-based learner here."""
    return (state_matrix([r.state for r in records]),
            np.array([r.correction_needed for r in records], dtype=float).reshape(-1, 3))


def varying(z: np.ndarray) -> list[str]:
    """The candidates whose column of the scaled state matrix ``z`` ``(n, 6)`` takes more than
    one value: a variable that never varied says nothing about the correction, yet a ridge's
    shrinkage can make it look useful to cross-validation (all hits first, or none, in the
    records of a learner that ``ByHitIndex`` gives only later hits)."""
    return [name for name, column in zip(CANDIDATES, np.asarray(z).T, strict=True)
            if np.ptp(column) > 0.0]


def forward_selection(cv_error: Callable[[list[str]], float],
                      candidates: Sequence[str] = CANDIDATES) -> tuple[list[str], float]:
    """Greedy forward selection: ``(chosen names, their CV error)``.

    ``cv_error(names)`` is the learner's cross-validated error with those variables (the
    empty list: no state, a constant correction).
    """
    chosen: list[str] = []
    best = float(cv_error(chosen))
    remaining = list(candidates)
    while remaining:
        scores = [(float(cv_error(chosen + [name])), name) for name in remaining]
        score, name = min(scores)
        if not score < best * (1.0 - FORWARD_TOLERANCE):
            break
        chosen.append(name)
        remaining.remove(name)
        best = score
    return chosen, best


def quadratic_terms(z: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """``(1, z_i, z_i z_j for i <= j)`` of scaled variables ``z`` ``(n, k)`` named ``names``:
    the paper's second-order polynomial generalised to any chosen variables. The binary
    ``first`` has no square (it is itself), so the shape is ``(n, 1 + k + k(k+1)/2)`` less
    one column when ``first`` is chosen."""
    z = np.asarray(z, dtype=float)
    z = z.reshape(z.shape[0], len(names))
    n, k = z.shape
    terms = [np.ones((n, 1)), z]
    for i in range(k):
        for j in range(i, k):
            if i == j and names[i] == "first":
                continue
            terms.append((z[:, i] * z[:, j])[:, None])
    return np.hstack(terms)
