"""A world's twins: the ideal world plus only that world's random terms (and its physics).

The ideal world is exactly what the robot's models assume; a world's *random terms* (the
parameters marked ``random`` in :mod:`juggler.world.params`: per-impact restitution and tilt
noise, release jitter, pixel noise) are what no learner can learn away, since they differ from
hit to hit. Juggling the **noise-only twin** without learning gives the world's **noise
floor**: how long a robot whose models were perfect would keep the ball up in that world's
noise, the reference any learner in the world should approach (docs/DESIGN.md, section 8).

A learner that beats the floor by more than its uncertainty means the twin misses something
that makes the world easier. On lab1989 it does (``juggler budget --world lab1989 --runs 20
--max-hits 2000``, each term alone on the twin, mean hits against the twin's 380.6, ideal's
version 3): the rubber paddle's friction (0.4) gives 1214.7 (8 of 20 runs at the cap), the
70 g ball 612.4, the air (drag and spin with the air, one term: ``budget.COUPLED``) 757.8;
the softer contact alone costs hits (259.2). Those are
PHYSICAL_TERMS: the ball, the air and the paddle's contact, what the world is made of rather
than how the robot is miscalibrated. The **physical twin** keeps them as well, for a second
reference: how long a robot calibrated perfectly (cameras, arm, paddle shape, restitution
estimate) would juggle in the world's own physics and noise.
"""

from __future__ import annotations

import dataclasses

from juggler.world.params import SECTIONS, WorldParams, load_world

TWIN_BASE = "ideal"
"""The world the twin starts from: the robot's models made real."""


PHYSICAL_TERMS = ("ball.mass_kg", "ball.drag_coefficient", "ball.magnus_coefficient",
                  "air.density_kgpm3", "air.viscosity_pas", "paddle.friction",
                  "paddle.contact_stiffness")
"""The world's make-up that the physical twin keeps: the ball's mass, drag and spin, the air,
the paddle's friction and contact stiffness. The robot's models ignore every one of them, but
no calibration of the robot changes them."""


def random_terms() -> tuple[str, ...]:
    """The ``section.key`` of every random term, in the parameter table's order."""
    return tuple(f"{section}.{f.name}" for section, cls in SECTIONS.items()
                 for f in dataclasses.fields(cls) if f.metadata.get("random"))


def kept_terms(twin: str) -> tuple[str, ...]:
    """The ``section.key`` of every parameter the twin ``twin`` (a key of ``TWINS``) takes
    from its world: the random terms, and for the physical twin PHYSICAL_TERMS as well;
    every other parameter is ``TWIN_BASE``'s."""
    return random_terms() + (PHYSICAL_TERMS if twin == "physical" else ())


def _twin(params: WorldParams, twin: str, label: str) -> WorldParams:
    """``TWIN_BASE`` with ``params``' :func:`kept_terms`, named ``"<name> <label>"``."""
    world = load_world(TWIN_BASE)
    if twin == "physical" and params.simulation.timestep_s < world.simulation.timestep_s:
        # A stiffer contact than ideal's may need the world's finer step to be stepped at
        # all (a contact must span enough steps); a finer step is numerics, not an
        # imperfection, so the twin takes it first.
        world = world.with_value("simulation.timestep_s", params.simulation.timestep_s)
    for key in kept_terms(twin):
        world = world.with_value(key, _as_it_acts(params, key))
    return dataclasses.replace(world, name=f"{params.name} {label}")


def _as_it_acts(params: WorldParams, key: str) -> object:
    """``params``' value of ``key`` as it acts in that world: its pixel noise is none under
    MuJoCo's renderer, which draws none (the twin renders analytically, and would)."""
    if key == "cameras.pixel_noise_std" and params.cameras.renderer == "mujoco":
        return 0.0
    return params.value(key)


def noise_only_twin(params: WorldParams) -> WorldParams:
    """``TWIN_BASE`` with ``params``' random terms, named ``"<name> noise-only twin"``."""
    return _twin(params, "noise", "noise-only twin")


def physical_twin(params: WorldParams) -> WorldParams:
    """The noise-only twin with ``params``' PHYSICAL_TERMS as well, named
    ``"<name> physical twin"``; with the world's fine step where it is finer than ideal's
    (a stiffer contact may need it)."""
    return _twin(params, "physical", "physical twin")


TWINS = {"noise": noise_only_twin, "physical": physical_twin}
"""``juggler floor --twin``: the noise-only twin (the noise floor) or the physical twin."""
