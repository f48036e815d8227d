"""The contract every task-level learner follows, in the manner of scikit-learn.

A learner refines the robot's *task-level command*, the aim, from the robot's own per-hit
records. For a hit it proposes

    aim = target - Δaim(state)                                  (paper, eqs. 4 and 7)

where ``target`` and ``aim`` are ``(x_m, y_m, apex_z_m)`` vectors (next landing point on the
paddle and apex height, metres) and ``Δaim`` is what the learner has learned.

Conventions
-----------
- ``__init__`` validates and stores the parameters, each under its own name, so
  ``get_params()`` returns them; keyword-only where there is more than one.
- Learned state lives in attributes ending in ``_``. These learners are online (``update``
  learns from one record at a time) and some can propose before seeing any data (the paper's
  ``Δaim_0 = 0``), so unlike scikit-learn the learned state always exists: ``__init__`` ends by
  calling ``reset()``, which sets it to "nothing learned yet".
- ``update``, ``fit`` and ``reset`` return ``self``; ``fit`` forgets, then learns from all
  records given.
- A learner that cannot propose yet raises ``NotFittedError``.
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from juggler.learning.records import TASK_VECTOR, HitRecord, HitState
from juggler.validation import finite_vector


class NotFittedError(RuntimeError):
    """Raised when a learner is asked for an aim before it has learned enough to give one."""


class ContractError(ValueError):
    """Raised when a learner breaks the contract below, e.g. ``propose_aim`` returns something
    that is not three finite numbers: a bug in the learner, reported with its class's name
    (a world or the robot cannot refuse such an aim the way it refuses one out of reach)."""


class TooFewRecordsError(ValueError):
    """Raised by ``fit`` when a learner is given fewer records than it needs (its
    ``fit_minimum``)."""


class Learner(ABC):
    """A task-level learner: proposes aims, learns from hit records.

    Subclasses set ``name`` (the short id used on the command line) and implement
    ``propose_aim``, ``update``, ``reset`` and ``is_fitted``; ``fit`` defaults to ``reset``
    followed by ``update`` on every record in order.
    """

    name: ClassVar[str]

    @abstractmethod
    def propose_aim(self, target: ArrayLike, state: HitState) -> np.ndarray:
        """Return the aim for a hit, ``target - Δaim(state)``, shape (3,) (m).

        Parameters
        ----------
        target
            Desired ``(x_m, y_m, apex_z_m)`` of the hit: next landing point and apex height.
        state
            The robot's estimate of the hit's state.

        Raises
        ------
        NotFittedError
            If the learner has not learned enough to propose.
        """

    @abstractmethod
    def update(self, record: HitRecord) -> Self:
        """Learn from one more hit record (online); return ``self``."""

    @abstractmethod
    def reset(self) -> Self:
        """Forget all learned state (parameters are kept); return ``self``."""

    @property
    @abstractmethod
    def is_fitted(self) -> bool:
        """Whether ``propose_aim`` can be called for every state."""

    @property
    def aims_at_target(self) -> bool:
        """Whether every aim it would propose now is the target itself, Δaim = 0 in every
        state: a learner not fitted yet, or one that has learned nothing and starts from no
        correction. Frozen, it juggles as no learning does, so the command line refuses it
        under its own name (an optional part of the contract: without it, ``not
        is_fitted``)."""
        return not self.is_fitted

    def iteration_gain(self, state: HitState) -> np.ndarray | None:
        """The gain ``G`` (3, 3) of the learner's update at ``state``, where the update is an
        iteration ``Δaim_{n+1} = Δaim_n + G e_n`` on the error ``e = result - target``; None
        (the default) for a learner whose update is not one (a batch regression, a lookup).
        Optional; :mod:`juggler.learning.stability` judges convergence by it."""
        return None

    @property
    def fit_minimum(self) -> int:
        """The fewest records ``fit`` accepts (0: any number); with fewer it raises
        :class:`TooFewRecordsError`. Most learners accept any, aiming at the target (or a
        fallback) until they know more."""
        return 0

    def fit(self, records: Sequence[HitRecord]) -> Self:
        """Forget learned state, then learn from ``records`` in order; return ``self``."""
        self.reset()
        for record in records:
            self.update(record)
        return self

    @property
    def rng(self) -> np.random.Generator:
        """The learner's own random numbers (exploration, random features, initial weights).

        Draw from this generator, never from NumPy's global one or an unseeded
        ``default_rng()``: those give other numbers for the same seed, and a stored session
        could not be resumed. juggler sets it before each run, from the run's seed (its child
        ``runner.LEARNER_CHILD``), so a run's draws are the same for any ``--jobs``, on a
        cluster, and when a killed session is resumed; before any run (``fit`` on a session's
        stored hits, say) it is ``default_rng(0)``.
        """
        generator = self.__dict__.get("_rng")
        if generator is None:
            generator = self.__dict__["_rng"] = np.random.default_rng(0)
        return generator

    @rng.setter
    def rng(self, generator: np.random.Generator) -> None:
        self.__dict__["_rng"] = generator
        self._hand_down_rng(generator)

    def _hand_down_rng(self, generator: np.random.Generator) -> None:
        """Give the learners this one is made of (a schedule's parts, a wrapper's base)
        generators of their own, children of ``generator``, when it is set; none here."""
        return None  # a learner made of no others hands down nothing

    def get_params(self) -> dict[str, Any]:
        """Return the constructor parameters by name, with their current values."""
        signature = inspect.signature(type(self).__init__)
        names = [name for name, parameter in signature.parameters.items()
                 if name != "self" and parameter.kind not in (parameter.VAR_POSITIONAL,
                                                              parameter.VAR_KEYWORD)]
        missing = [name for name in names if not hasattr(self, name)]
        if missing:
            # The runs record a learner by its parameters: one not kept cannot be recorded.
            raise TypeError(
                f"{type(self).__name__} keeps no attribute {', '.join(missing)} for its "
                "constructor parameter of that name: store each parameter under its own "
                "name (self.NAME = NAME), or override get_params().")
        return {name: getattr(self, name) for name in names}

    def __repr__(self) -> str:
        params = ", ".join(f"{key}={value!r}" for key, value in self.get_params().items())
        return f"{type(self).__name__}({params})"

    # -- helpers for subclasses -----------------------------------------------------------

    @staticmethod
    def _check_target(target: ArrayLike) -> np.ndarray:
        return finite_vector("The 'target' argument", target, 3, TASK_VECTOR)

    @staticmethod
    def _check_state(state: HitState) -> HitState:
        if not isinstance(state, HitState):
            raise TypeError(
                f"The 'state' argument must be a HitState. Got {type(state).__name__} instead."
            )
        return state

    @staticmethod
    def _check_record(record: HitRecord) -> HitRecord:
        if not isinstance(record, HitRecord):
            raise TypeError(
                f"The 'record' argument must be a HitRecord. Got {type(record).__name__} instead."
            )
        return record

    def _not_fitted(self, needed: str = "at least one hit") -> NotFittedError:
        return NotFittedError(
            f"{type(self).__name__} is not fitted yet: call fit(records) with {needed} first."
        )


def learner_argument(value: Any, what: str = "The 'learner' argument") -> Any:
    """Return ``value`` if it is a learner (an object with ``propose_aim`` and ``update``),
    else raise ``TypeError`` saying what it is: the class where an object is due, a name,
    a bare value. An experiment's functions check their learner so, before any work."""
    if isinstance(value, type):
        raise TypeError(f"{what} must be a learner object, not the class "
                        f"{value.__name__}: give {value.__name__}(...) or make_learner(NAME).")
    if not (callable(getattr(value, "propose_aim", None))
            and callable(getattr(value, "update", None))):
        raise TypeError(f"{what} must be a learner (an object with propose_aim "
                        f"and update, e.g. make_learner('polynomial')). Got {value!r} "
                        f"({type(value).__name__}) instead.")
    return value


def learner_factory_argument(value: Any, name: str = "make_learner") -> Any:
    """Return ``value`` if calling it can make a fresh learner (a learner class, a function),
    else raise ``TypeError``: a learner object itself is the usual slip (each run starts
    from a fresh one)."""
    if not callable(value) or (not isinstance(value, type)
                               and callable(getattr(value, "propose_aim", None))):
        raise TypeError(f"The {name!r} argument must make a fresh learner when called (a "
                        f"learner class, or lambda: make_learner('polynomial')), not be one. "
                        f"Got {value!r} ({type(value).__name__}) instead.")
    return value


def aims_at_target(learner: Any) -> bool:
    """:attr:`Learner.aims_at_target` of any learner; for one without it (the attribute is
    optional), whether it is not fitted."""
    aims = getattr(learner, "aims_at_target", None)
    return not getattr(learner, "is_fitted", True) if aims is None else bool(aims)
