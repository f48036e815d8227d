"""Benchmarks: the simulated lab (and the closed loop) against bare ``mujoco.mj_step``.

Each figure compares the same model stepped for the same number of physics steps: once
through juggler's machinery, once as a bare ``mj_step`` loop. ``ratio = bare time / juggler
time`` (1.0 means juggler adds nothing; 0.5 means it costs as much as the physics).
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from juggler.world.lab import Lab
from juggler.world.params import WorldParams

FLIGHT_TICKS = 500
"""Ticks of one free-flight segment: the ball falls from the solenoid for 0.5 s, in view."""


def bench_world(params: WorldParams, *, segments: int = 40) -> dict:
    """Free flight with both cameras at 30 Hz (the world's hot loop) vs bare ``mj_step``."""
    lab = Lab(params)
    m, d = lab.physics.model, lab.physics.data
    steps = FLIGHT_TICKS * lab.steps_per_tick

    world_s = 0.0
    frames = 0
    for i in range(segments):
        lab.reset(i)
        t0 = time.perf_counter()
        lab.run_ticks(FLIGHT_TICKS)
        world_s += time.perf_counter() - t0
        frames += len(lab.take_delivered())
    bare_s = 0.0
    for i in range(segments):
        lab.reset(i)
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, steps)
        bare_s += time.perf_counter() - t0
    sim_s = segments * FLIGHT_TICKS * lab.control_period_s
    return {
        "world": params.name,
        "physics_steps": segments * steps,
        "simulated_s": sim_s,
        "frames": frames,
        "world_s": world_s,
        "bare_mj_step_s": bare_s,
        "world_realtime_factor": sim_s / world_s,
        "ratio": bare_s / world_s,
    }


def bench_median(fn, repeats: int = 3, **kwargs) -> dict:
    """Run a benchmark ``repeats`` times and keep the run with the median ratio."""
    runs = sorted((fn(**kwargs) for _ in range(repeats)), key=lambda r: r["ratio"])
    result = dict(runs[len(runs) // 2])
    result["repeats"] = repeats
    result["ratio_min_max"] = [float(np.min([r["ratio"] for r in runs])),
                               float(np.max([r["ratio"] for r in runs]))]
    return result


def bench_closed_loop(params: WorldParams, *, runs: int = 10, max_hits: int = 30,
                      seed: int = 0) -> dict:
    """The whole robot juggling (vision, estimation, planning, control, physics) vs bare
    ``mj_step`` for the same number of physics steps on the same model, from the same drops
    (there the ball bounces on the still paddle, so contacts are simulated too)."""
    from juggler.experiments.runner import run_episode
    from juggler.learning import NoLearner

    lab = Lab(params)
    seeds = np.random.SeedSequence(seed).spawn(runs)
    hits = 0
    steps = []
    loop_s = 0.0
    for child in seeds:
        t0 = time.perf_counter()
        result = run_episode(lab, NoLearner(), seed=child, max_hits=max_hits)
        loop_s += time.perf_counter() - t0
        hits += result.hits
        steps.append(lab.tick * lab.steps_per_tick)
    m, d = lab.physics.model, lab.physics.data
    bare_s = 0.0
    for child, n in zip(seeds, steps, strict=True):
        lab.reset(child)
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, n)
        bare_s += time.perf_counter() - t0
    return {
        "world": params.name,
        "runs": runs,
        "hits": hits,
        "physics_steps": int(sum(steps)),
        "closed_loop_s": loop_s,
        "bare_mj_step_s": bare_s,
        "hits_per_s": hits / loop_s,
        "bare_physics_hits_per_s": hits / bare_s,
        "ratio": bare_s / loop_s,
    }
