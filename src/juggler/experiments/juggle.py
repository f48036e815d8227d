"""Juggling runs: ``juggler juggle``. Each run starts with the solenoid drop and ends at the
first miss or after ``max_hits`` successful hits (see :mod:`juggler.experiments.runner`).

Each run has a fresh learner from ``make_learner`` and its own seed, the ``i``-th child of
``SeedSequence(seed)``, so runs are independent of each other and of how many there are.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from juggler.experiments.parallel import Executor, juggling_run
from juggler.experiments.results import Faults, RunResult, UnseenErrors, run_length_stats
from juggler.learning import Learner
from juggler.learning.base import learner_factory_argument
from juggler.robot.config import RobotConfig
from juggler.seeding import spawned
from juggler.validation import bool_parameter, int_parameter, seed_parameter
from juggler.world.params import WorldParams, world_argument


def juggle(params: WorldParams | str, make_learner: Callable[[], Learner], *, runs: int,
           max_hits: int, seed: int | np.random.SeedSequence = 0,
           config: RobotConfig | None = None,
           online_learning: bool = False,
           progress: Callable[[int], None] | None = None,
           executor: Executor | None = None) -> list[RunResult]:
    """``runs`` juggling runs, each with a fresh learner and a seed spawned from ``seed``;
    on ``executor``'s workers (default: here), the same numbers either way."""
    params = world_argument(params)
    make_learner = learner_factory_argument(make_learner)
    runs = int_parameter("runs", runs, minimum=1)
    max_hits = int_parameter("max_hits", max_hits, minimum=1)
    seed = seed_parameter("seed", seed)
    online_learning = bool_parameter("online_learning", online_learning)
    children = spawned(seed, runs)
    tasks = [(params, make_learner(), child, max_hits, online_learning, config)
             for child in children]
    return (executor or Executor()).map(juggling_run, tasks, progress)


def summarize(world: str, seed: int, results: list[RunResult]) -> dict[str, Any]:
    """The JSON summary of ``juggler juggle``: per-run hits and mean measured error, the
    run-length statistics (``mean_hits``, ``median_hits``, ``ci95``, ``capped_runs``, the
    ``shortest_run_hits`` and ``longest_run_hits``: not ``max_hits``, which in every output
    that has it is the cap) and the
    landing error RMS of the successful hits (the robot's own measurement), and from ground
    truth what the robot cannot see (``unseen``: :class:`UnseenErrors`)."""
    stats = run_length_stats([r.hits for r in results], max_hits=results[0].max_hits,
                             seed=seed)
    successful = [row.error for r in results for row in r.rows
                  if row.error is not None and row.success]
    landing_rms = (float(np.sqrt(np.mean(np.array(successful)[:, :2] ** 2)))
                   if successful else None)
    runs = []
    for r in results:
        errors = [row.error for row in r.rows if row.error is not None]
        runs.append({"hits": r.hits,
                     "mean_error_m": np.mean(errors, axis=0).tolist() if errors else None})
    faults = sum((r.faults for r in results), Faults())
    return {
        "world": world,
        "seed": seed,
        "runs": runs,
        "mean_hits": stats.mean,
        "median_hits": stats.median,
        "ci95": None if stats.ci95 is None else list(stats.ci95),
        "capped_runs": stats.capped_runs,
        "shortest_run_hits": stats.min,
        "longest_run_hits": stats.max,
        "landing_error_rms_m": landing_rms,
        "faults": faults.to_dict(),
        "unseen": UnseenErrors.of(row for r in results for row in r.rows).to_dict(),
    }
