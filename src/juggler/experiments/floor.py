"""A world's noise floor: ``juggler floor``.

Juggles the world's noise-only twin (:func:`juggler.world.twins.noise_only_twin`) without
learning: the run lengths a robot with perfect models would reach in that world's noise. A
learner in the world should approach the floor, and cannot beat it by more than its
uncertainty (if one does, the twin misses a systematic term: look). ``twin="physical"``
juggles the physical twin instead (:func:`juggler.world.twins.physical_twin`: the world's
ball, air and paddle contact kept too), the reference where a world's physics makes
juggling easier than the ideal world's: lab1989's does.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from juggler.experiments.juggle import juggle, summarize
from juggler.experiments.parallel import Executor
from juggler.learning import NoLearner
from juggler.world.params import WorldParams, world_argument
from juggler.world.twins import PHYSICAL_TERMS, TWIN_BASE, TWINS, random_terms


def noise_floor(params: WorldParams | str, *, runs: int, max_hits: int, seed: int = 0,
                progress: Callable[[int], None] | None = None,
                executor: Executor | None = None, twin: str = "noise") -> dict[str, Any]:
    """The ``juggle --json`` summary of the twin (``"noise"`` or ``"physical"``, see
    :data:`juggler.world.twins.TWINS`) without learning, with the world's identity and the
    terms the twin took from it."""
    if twin not in TWINS:
        raise ValueError(f"twin must be one of {', '.join(TWINS)}, got {twin!r}")
    params = world_argument(params)
    world = TWINS[twin](params)
    results = juggle(world, NoLearner, runs=runs, max_hits=max_hits, seed=seed,
                     progress=progress, executor=executor)
    summary = summarize(world.name, seed, results)
    summary.update(world=params.name, world_version=params.version,
                   world_hash=params.parameter_hash(), twin_base=TWIN_BASE,
                   twin_hash=world.parameter_hash(), max_hits_per_run=max_hits,
                   random_terms={key: params.value(key) for key in random_terms()},
                   twin=twin)
    if twin == "physical":
        summary["physical_terms"] = {key: params.value(key) for key in PHYSICAL_TERMS}
    return summary

