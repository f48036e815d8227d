"""A world's noise-only twin: the ideal world plus only that world's random terms.

The ideal world is exactly what the robot's models assume; a world's *random terms* (the
parameters marked ``random`` in :mod:`juggler.world.params`: per-impact restitution and tilt
noise, release jitter, pixel noise) are what no learner can learn away, since they differ from
hit to hit. Juggling the twin without learning gives the world's **noise floor**: how long a
robot whose models were perfect would keep the ball up in that world's noise, the reference
any learner in the world should approach (DESIGN.md, section 8).
"""

from __future__ import annotations

import dataclasses

from juggler.world.params import SECTIONS, WorldParams, load_world

TWIN_BASE = "ideal"
"""The world the twin starts from: the robot's models made real."""


def random_terms() -> tuple[str, ...]:
    """The ``section.key`` of every random term, in the parameter table's order."""
    return tuple(f"{section}.{f.name}" for section, cls in SECTIONS.items()
                 for f in dataclasses.fields(cls) if f.metadata.get("random"))


def noise_only_twin(params: WorldParams) -> WorldParams:
    """``TWIN_BASE`` with ``params``' random terms, named ``"<name> noise-only twin"``."""
    twin = load_world(TWIN_BASE)
    for key in random_terms():
        twin = twin.with_value(key, params.value(key))
    return dataclasses.replace(twin, name=f"{params.name} noise-only twin")
