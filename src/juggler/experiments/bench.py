"""Benchmarks: the simulated lab (and the closed loop) against bare ``mujoco.mj_step``.

Each figure compares the same simulated time of the same model: once through juggler's
machinery (the world's own step, adaptive by default), once as a bare ``mj_step`` loop at the
world's fine fixed step (``simulation.timestep_s``, implicitfast), the naive way to simulate
it. ``ratio = bare time / juggler time``: above 1 the whole lab (or robot) in the loop is
faster than naively stepping the engine; with ``simulation.step_mode = "fixed"`` it is at most
1 (1.0 would mean juggler adds nothing to the physics).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import mujoco
import numpy as np

from juggler import software_versions
from juggler.experiments.parallel import cpu_count
from juggler.experiments.results import run_length_stats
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
        "world": params.name, "world_version": params.version,
        "world_hash": params.parameter_hash(),
        "physics_steps": segments * steps,
        "simulated_s": sim_s,
        "frames": frames,
        "world_s": world_s,
        "bare_mj_step_s": bare_s,
        "world_realtime_factor": sim_s / world_s,
        "ratio": bare_s / world_s,
    }


def bench_median(fn, repeats: int = 3, *, measured: Callable[[], None] | None = None,
                 **kwargs) -> dict:
    """Run a benchmark ``repeats`` times and keep the run with the median ratio;
    ``measured()`` after each run."""
    runs = []
    for _ in range(repeats):
        runs.append(fn(**kwargs))
        if measured is not None:
            measured()
    runs.sort(key=lambda r: r["ratio"])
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
        "world": params.name, "world_version": params.version,
        "world_hash": params.parameter_hash(),
        "runs": runs,
        "hits": hits,
        "physics_steps": int(sum(steps)),
        "closed_loop_s": loop_s,
        "bare_mj_step_s": bare_s,
        "hits_per_s": hits / loop_s,
        "bare_physics_hits_per_s": hits / bare_s,
        "ratio": bare_s / loop_s,
    }


LONG_RUN_HITS = 200
"""Cap of a long run: the issue's "runs of at least 200 hits", near the noise floor's lengths."""
PRACTICE_HITS = 160
"""Hits the long runs' learner practises before the clock starts: the paper's 160."""
PRACTICE_RUN_HITS = 30
"""Cap of a practice run (lab1989's unlearned runs end after a few hits anyway)."""


def _practised(lab: Lab, practice_hits: int, seed: int):
    """The long runs' learner, practised online (untimed): ``(learner, hits practised,
    practice runs, the seed of the timed runs)``."""
    from juggler.experiments.runner import run_episode
    from juggler.learning.polynomial import PolynomialStateLearner

    practice_seq, run_seq = np.random.SeedSequence(seed).spawn(2)
    learner = PolynomialStateLearner()
    practised = practice_runs = 0
    while practised < practice_hits:
        child = practice_seq.spawn(1)[0]
        result = run_episode(lab, learner, seed=child, max_hits=PRACTICE_RUN_HITS,
                             online_learning=True)
        practised += result.hits
        practice_runs += 1
    return learner, practised, practice_runs, run_seq


def bench_profile(params: WorldParams, *, top: int = 15, runs: int = 2,
                  max_hits: int = LONG_RUN_HITS, practice_hits: int = PRACTICE_HITS,
                  seed: int = 0) -> dict:
    """Where the long runs' time goes: the same runs as :func:`bench_long_runs` (practised
    untimed), under Python's deterministic profiler (``cProfile``), the ``top`` functions by
    their own time (``own_s``: time in the function itself, not in what it calls), each
    with its share of the profiled total, its calls and its cumulative time.

    The profiler adds a cost to every Python call and none inside C, so it overstates the
    Python around the engine against ``mj_step``: read the shares as a ranking, the long
    runs' ``physics_share`` (MuJoCo's own timer, no profiler) as the split.
    """
    import cProfile
    import pstats

    from juggler.experiments.runner import run_episode

    lab = Lab(params)
    learner, _, _, run_seq = _practised(lab, practice_hits, seed)
    profiler = cProfile.Profile()
    hits = 0
    for child in run_seq.spawn(runs):
        profiler.enable()
        result = run_episode(lab, learner, seed=child, max_hits=max_hits, online_learning=True)
        profiler.disable()
        hits += result.hits
    stats = pstats.Stats(profiler)
    total = sum(row[2] for row in stats.stats.values())  # own times add up to the whole
    rows = sorted(stats.stats.items(), key=lambda item: -item[1][2])[:top]
    return {
        "world": params.name, "world_version": params.version,
        "world_hash": params.parameter_hash(), "runs": runs, "max_hits": max_hits, "hits": hits,
        "profiled_s": total,
        "top": [{"function": _function_name(key), "calls": int(row[1]), "own_s": row[2],
                 "own_share": row[2] / total if total else 0.0, "cumulative_s": row[3]}
                for key, row in rows],
    }


def _function_name(key: tuple[str, int, str]) -> str:
    """``juggler/world/lab.py:212(run_ticks)`` for juggler's own functions (the path from the
    package), the profiler's own name for built-ins (``{built-in method ...}``)."""
    filename, line, name = key
    if filename == "~":
        return name
    parts = filename.replace("\\", "/").split("/")
    if "juggler" in parts:
        filename = "/".join(parts[len(parts) - 1 - parts[::-1].index("juggler"):])
    else:
        filename = "/".join(parts[-2:])
    return f"{filename}:{line}({name})"


def bench_long_runs(params: WorldParams, *, runs: int = 2, max_hits: int = LONG_RUN_HITS,
                    practice_hits: int = PRACTICE_HITS, seed: int = 0) -> dict:
    """Hits per CPU-second of the whole robot in long runs, against bare fixed-step physics.

    The learner is the paper's state-based polynomial (``PolynomialStateLearner``), first
    practised online for ``practice_hits`` hits (short runs, untimed), then juggling ``runs``
    runs capped at ``max_hits`` while it keeps learning online: that is what lets the robot
    juggle on for hundreds of hits in an imperfect world such as lab1989, where the unlearned
    robot drops the ball after about two hits. In the ideal world it only refits near-zero
    corrections.

    The bare figure steps the same model from the same releases (``mj_step`` with nothing
    else, at the world's fine fixed step ``simulation.timestep_s`` and its implicitfast
    integrator) for the same simulated time as the long runs:

        hits_per_s = hits / closed-loop CPU s,
        bare_fixed_step_hits_per_s = hits / bare CPU s,   ratio = their quotient.

    CPU time is the process's (``time.process_time``), so a loaded machine shows less.
    ``physics_s`` is the long runs' time inside ``mj_step`` by MuJoCo's own step timer (a
    wall clock), ``physics_share`` its part of the closed loop's CPU time and
    ``physics_ms_per_hit`` / ``ms_per_hit`` the same per hit: what the Python around the
    engine (vision, planning, learning, the step loop) costs is the rest. The physics alone
    bounds what any cut of that Python can reach with this step scheme:

        physics_only_hits_per_s = hits / physics_s,   physics_only_ratio = bare CPU s / physics_s

    and the Python alone bounds what any cheaper physics can reach with this robot:

        python_only_hits_per_s = hits / (closed-loop CPU s - physics_s)

    (None if the step timer took the whole of the CPU time). Both are a wall clock against
    CPU time: on an otherwise idle machine the two agree.
    """
    from juggler.experiments.runner import run_episode

    lab = Lab(params)
    learner, practised, practice_runs, run_seq = _practised(lab, practice_hits, seed)
    seeds = run_seq.spawn(runs)
    hits, capped, ticks, fine_ticks = [], 0, [], 0
    loop_s = physics_s = 0.0
    step_timer = lab.physics.data.timer[mujoco.mjtTimer.mjTIMER_STEP]
    for child in seeds:
        t0 = time.process_time()
        result = run_episode(lab, learner, seed=child, max_hits=max_hits, online_learning=True)
        loop_s += time.process_time() - t0
        physics_s += step_timer.duration  # this run's mj_step time (the reset zeroes it)
        hits.append(result.hits)
        capped += result.hits >= max_hits
        ticks.append(lab.tick)
        fine_ticks += lab.fine_ticks
    m, d = lab.physics.model, lab.physics.data
    bare_s = 0.0
    for child, n in zip(seeds, ticks, strict=True):
        lab.reset(child)  # the model's own options: the fine fixed step, implicitfast
        t0 = time.process_time()
        mujoco.mj_step(m, d, n * lab.steps_per_tick)
        bare_s += time.process_time() - t0
    total = int(sum(hits))
    lengths = run_length_stats(hits, max_hits=max_hits, seed=seed)
    return {
        "world": params.name, "world_version": params.version,
        "world_hash": params.parameter_hash(),
        "step_mode": params.simulation.step_mode,
        "learner": "polynomial",
        "practice_hits": practised,
        "practice_runs": practice_runs,
        "runs": runs,
        "max_hits": max_hits,
        "max_hits_per_run": max_hits,  # the cap, under the name every other output gives it
        "hits": total,
        "hits_per_run": hits,
        # The run lengths as every command gives them (the runs are few: a wide interval).
        "mean_hits": lengths.mean,
        "median_hits": lengths.median,
        "ci95": None if lengths.ci95 is None else list(lengths.ci95),
        "capped_runs": int(capped),
        "simulated_s": float(sum(ticks)) * lab.control_period_s,
        "fine_tick_fraction": fine_ticks / max(sum(ticks), 1),
        "closed_loop_cpu_s": loop_s,
        "physics_s": physics_s,
        "physics_share": physics_s / loop_s,
        "ms_per_hit": 1000.0 * loop_s / max(total, 1),
        "physics_ms_per_hit": 1000.0 * physics_s / max(total, 1),
        "bare_fixed_step_cpu_s": bare_s,
        "hits_per_s": total / loop_s,
        "bare_fixed_step_hits_per_s": total / bare_s,
        "ratio": bare_s / loop_s,
        "physics_only_hits_per_s": total / physics_s,
        "physics_only_ratio": bare_s / physics_s,
        "python_only_hits_per_s": total / (loop_s - physics_s) if loop_s > physics_s else None,
    }


TARGETS = {"hits_per_s": 100.0, "ratio": 4.0}
"""The project's speed targets for the long runs on lab1989 (issue 10; docs/speed.md):
``long_runs.hits_per_s`` at least 100 hits per CPU-second, and ``long_runs.ratio`` at least
4, the whole robot in the loop four times faster than bare fixed-step physics."""


def targets(long_runs: dict) -> dict:
    """Each of :data:`TARGETS` against the long runs' figure: ``{name: {"target",
    "measured", "met"}}``, and ``"world"``, the world they are set for (``"lab1989"``): on
    another world the comparison is only indicative."""
    out: dict = {"world": "lab1989"}
    for name, target in TARGETS.items():
        measured = float(long_runs[name])
        out[name] = {"target": target, "measured": measured, "met": measured >= target}
    return out


def bench_report(params: WorldParams, *, repeats: int = 3, profile: int | None = None,
                 progress: Callable[[int, int], None] | None = None) -> dict:
    """Everything ``juggler bench --json`` reports: the headline figures of the short closed
    loop, and the median-of-``repeats`` short closed loop, free-flight world and long runs
    (each the repeat with the median ratio, with the ratio's range: on a virtual machine one
    long-run measurement varies by well over 10 %; on this project's 2-core VM 43-65 hits per
    CPU-second from one run to the next, the machine otherwise idle); the long runs against
    the project's speed targets (:func:`targets`); with ``profile``, also
    the long runs' ``profile`` costliest functions (:func:`bench_profile`).

    ``progress(done, total)`` counts the measurements: ``3 * repeats`` of them (the three
    benchmarks), and one more for the profile; it is called with ``(0, total)`` first."""
    total = 3 * repeats + (profile is not None)
    done = 0

    def measured() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, total)

    if progress is not None:
        progress(0, total)  # the total from the start: a log's first line has its count
    loop = bench_median(bench_closed_loop, repeats, params=params, measured=measured)
    report = {**{k: loop[k] for k in ("hits_per_s", "bare_physics_hits_per_s", "ratio")},
              "closed_loop": loop,
              "world": bench_median(bench_world, repeats, params=params, measured=measured),
              "long_runs": bench_median(bench_long_runs, repeats, params=params,
                                        measured=measured),
              "software": software_versions(), "cpus": cpu_count()}
    report["targets"] = targets(report["long_runs"])
    if profile is not None:
        report["profile"] = bench_profile(params, top=profile)
        measured()
    return report
