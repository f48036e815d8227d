"""Argument checks shared by the world, the robot and the learners: one of each kind.

Every message names what was checked, the value received and what was expected, in the manner
of scikit-learn: ``The 'trials_per_iteration' parameter must be an int >= 1. Got 0 instead.``
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np


def int_parameter(name: str, value: Any, *, minimum: int, maximum: int | None = None) -> int:
    """Return ``value`` as an int, or raise if it is not an integer ``>= minimum`` (and, with
    ``maximum``, ``<= maximum``).

    Booleans are refused although Python counts them as ints: ``True`` for a trial count is
    almost certainly a slip.
    """
    if (isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum
            or (maximum is not None and value > maximum)):
        bounds = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise ValueError(f"The {name!r} parameter must be an int {bounds}. Got {value!r} "
                         "instead.")
    return int(value)


def seed_parameter(name: str, value: Any, *,
                   sequence: bool = True) -> int | np.random.SeedSequence:
    """Return ``value`` (an int as a Python int), or raise if it is neither an integer
    ``>= 0`` nor (with ``sequence``) a ``numpy.random.SeedSequence``. Without ``sequence``
    only an int is a seed: one that a store or ``results.json`` records.

    ``None`` is refused: ``SeedSequence(None)`` draws fresh entropy from the system, so the
    numbers would differ on every call, against "same seed, same numbers".
    """
    if sequence and isinstance(value, np.random.SeedSequence):
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
        kinds = "an int >= 0 or a numpy.random.SeedSequence" if sequence else "an int >= 0"
        fresh = " (None would draw fresh entropy: other numbers on every call)" if (
            value is None) else ""
        raise ValueError(f"The {name!r} parameter must be {kinds}{fresh}. Got {value!r} "
                         "instead.")
    return int(value)


def bool_parameter(name: str, value: Any) -> bool:
    """Return ``value``, or raise if it is not ``True`` or ``False`` (a 1, or the string
    ``"yes"``, is a slip, not a flag)."""
    if not isinstance(value, bool):
        raise ValueError(f"The {name!r} parameter must be true or false. Got {value!r} instead.")
    return value


def positive_float_parameter(name: str, value: Any, *, zero_allowed: bool = False) -> float:
    """Return ``value`` as a float, or raise if it is not a finite number ``> 0`` (``>= 0``
    with ``zero_allowed``)."""
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not np.isfinite(value)
        or value < 0
        or (value == 0 and not zero_allowed)
    ):
        bound = ">= 0" if zero_allowed else "> 0"
        raise ValueError(
            f"The {name!r} parameter must be a finite float {bound}. Got {value!r} instead."
        )
    return float(value)


def finite_vector(what: str, value: Any, length: int | None = None,
                  meaning: str = "") -> np.ndarray:
    """Return ``value`` as a new float array of shape ``(length,)``, or raise ``ValueError``.

    The one "finite vector of n numbers" check of the package: world parameters, the robot's
    models and the learners all use it, so every such message reads the same way.

    Parameters
    ----------
    what
        How the message should name the value, e.g. ``"The 'target' argument"`` or
        ``"q_start"``.
    value
        Anything ``numpy.array`` turns into ``length`` finite numbers.
    length
        Expected number of components; ``None`` accepts any non-empty vector.
    meaning
        Optional description of the components, e.g. ``"(x_m, y_m, apex_z_m)"``.
    """
    count = "a non-empty vector of" if length is None else str(length)
    expectation = f"{count} finite numbers" + (f" {meaning}" if meaning else "")
    kind = None
    try:
        # Numbers only: numpy would read "0.1" or True as a float, and take a complex
        # number's real part with only a warning.
        kind = np.asarray(value).dtype.kind
        # A copy, so callers never share memory with what they passed in.
        array = np.array(value, dtype=float) if kind in "iuf" else None
    except (TypeError, ValueError):
        array = None
    if array is None or array.ndim != 1 or array.size == 0 or (
            length is not None and array.shape != (length,)):
        shape = (f"shape {array.shape}" if array is not None
                 else "not numbers" if kind in ("b", "U", "S", "c") else "no array")
        raise ValueError(f"{what} must be {expectation}. Got {value!r} ({shape}) instead.")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what} must be {expectation}. Got {value!r} (not finite) instead.")
    return array


def finite_matrix(what: str, value: Any, shape: tuple[int, int] = (3, 3), *,
                  invertible: bool = False) -> np.ndarray:
    """Return ``value`` as a new float array of ``shape``, finite (and, with ``invertible``,
    not singular to working precision: condition number below 1e12), or raise
    ``ValueError`` naming ``what``."""
    try:
        kind = np.asarray(value).dtype.kind
        array = np.array(value, dtype=float) if kind in "iuf" else None
    except (TypeError, ValueError):
        array = None
    rows, cols = shape
    expectation = f"a {rows} x {cols} matrix of finite numbers"
    if array is None or array.shape != shape:
        got = f"shape {array.shape}" if array is not None else "not numbers"
        raise ValueError(f"{what} must be {expectation}. Got {value!r} ({got}) instead.")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what} must be {expectation}. Got {value!r} (not finite) instead.")
    if invertible and not np.linalg.cond(array) < 1e12:
        raise ValueError(f"{what} must be an invertible matrix. Got {value!r} (singular) "
                         "instead.")
    return array
