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
error most; stop when the best gain is under ``FORWARD_TOLERANCE`` of the error, or under
``FORWARD_STANDARD_ERRORS`` standard errors of itself: the gain is a mean over the records
of each record's fall in left-out error, ``d_i``, and its standard error is
``std(d) / sqrt(n)``. On few records chance alone lowers the error by several per cent, as
the first rule allows; most of all a Gaussian process's, whose kernel is tuned on every
record, the left-out one too (figures at ``FORWARD_STANDARD_ERRORS``).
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
FORWARD_STANDARD_ERRORS = 2.0
"""Forward selection also stops when the best gain is less than twice its standard error over
the records (a paired comparison of the records' left-out errors, about a one-sided 2.5 %
test). Measured with ``python benchmarks/feature_selection.py --sets 20`` (synthetic hits
whose needed correction depends on x and y alone; each learner's ``fit``, which selects on
the records of its last re-tuning), sets of 12 / 30 / 60 hits that took in an incoming
velocity, of 20, with the 3 % rule alone and with this one as well: gp 20 / 14 / 7 and
7 / 1 / 1; lwr 8 / 3 / 1 and 1 / 0 / 0; rls (which selects from 30 records) 4 / 2 and 0 / 0.
The price is on the fewest hits: at 12, both x and y were taken in by gp in 12 of 20 sets
and by lwr in 7 (all 20 before); from 30 hits on by every learner in all 20. At 1 standard
error gp still took in a velocity in 18 / 9 / 7 sets, at 1.5 in 12 / 5 / 3."""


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
    # A list or tuple: a set's order of iteration would change from one process to the next.
    names = list(features) if isinstance(features, Sequence) else None
    if (names is None or not all(isinstance(n, str) for n in names)
            or any(name not in CANDIDATES for name in names) or len(set(names)) != len(names)):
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


def forward_selection(cv_error: Callable[[list[str]], tuple[float, np.ndarray]],
                      candidates: Sequence[str] = CANDIDATES) -> tuple[list[str], float]:
    """Greedy forward selection: ``(chosen names, their CV error)``.

    ``cv_error(names)`` is the learner's cross-validated error with those variables (the
    empty list: no state, a constant correction), and each record's share of it: ``(error,
    shares)``, ``shares`` of shape ``(n,)`` with mean ``error`` (a record's left-out squared
    error, m², summed over the correction's components). A candidate is added when it lowers
    the error by more than ``FORWARD_TOLERANCE`` of itself and by more than
    ``FORWARD_STANDARD_ERRORS`` standard errors of the records' paired falls.
    """
    chosen: list[str] = []
    best, best_shares = cv_error(chosen)
    remaining = list(candidates)
    while remaining:
        trials = {name: cv_error(chosen + [name]) for name in remaining}
        score, name = min((float(trials[name][0]), name) for name in remaining)
        if not (score < best * (1.0 - FORWARD_TOLERANCE)
                and _beyond_chance(best_shares, trials[name][1])):
            break
        chosen.append(name)
        remaining.remove(name)
        best, best_shares = score, trials[name][1]
    return chosen, float(best)


def _beyond_chance(before: np.ndarray, after: np.ndarray) -> bool:
    """Whether the records' mean fall in left-out error from ``before`` to ``after`` (each
    ``(n,)``) exceeds ``FORWARD_STANDARD_ERRORS`` of its standard errors."""
    falls = np.asarray(before, dtype=float) - np.asarray(after, dtype=float)
    if falls.size < 2:
        return False
    standard_error = float(np.std(falls, ddof=1)) / np.sqrt(falls.size)
    return float(np.mean(falls)) > FORWARD_STANDARD_ERRORS * standard_error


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
