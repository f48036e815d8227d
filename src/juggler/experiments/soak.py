"""A long juggle that counts what goes wrong: ``juggler soak``.

Juggles until ``hits`` successful hits have been made, relaunching the ball after each miss,
and adds up every run's :class:`~juggler.experiments.results.Faults`: MuJoCo's warnings, the
ball going through the paddle, motors at their torque limits, refused hits by cause. Valid
worlds must give no NaN, no instability and no tunnelling; saturations and refusals are
expected now and then, and each is counted with its cause.

Run ``r`` has the seed ``SeedSequence(seed, spawn_key=(r,))``. Runs go out in batches (one
run per local worker, so that progress shows after every batch; ``CLUSTER_BATCH_RUNS`` on a
Dask cluster) and are counted in order until the goal is reached (the rest of the last batch
is dropped): the runs counted are runs 0, 1, 2, ... whatever the batches, so the counts are
the same for any ``jobs``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from juggler.experiments.parallel import Executor, juggling_run
from juggler.experiments.practice import default_max_runs
from juggler.experiments.results import Faults, RunLengthStats, run_length_stats
from juggler.learning import Learner, describe_learner
from juggler.learning.base import learner_argument
from juggler.validation import int_parameter, seed_parameter
from juggler.world.params import WorldParams, world_argument

CLUSTER_BATCH_RUNS = 16
"""Runs sent to a Dask cluster at a time (its workers are not counted here)."""


@dataclass(frozen=True)
class SoakResult:
    world: str
    world_version: int
    world_hash: str
    learner: dict[str, Any]
    seed: int
    hits_goal: int
    hits: int
    runs: int
    max_runs: int
    """The bound on runs: the soak ended there, short of its goal, if ``runs == max_runs``
    and ``hits < hits_goal``."""
    planned_hits: int
    faults: Faults
    run_lengths: RunLengthStats
    """The runs' hits (each capped at ``max_hits_per_run``): mean, 95 % CI, capped runs."""

    @property
    def reached_goal(self) -> bool:
        """Whether the soak juggled its ``hits_goal`` (else it stopped at ``max_runs``)."""
        return self.hits >= self.hits_goal

    def to_dict(self) -> dict[str, Any]:
        return {"world": self.world, "world_version": self.world_version,
                "world_hash": self.world_hash, "learner": self.learner, "seed": self.seed,
                "hits_goal": self.hits_goal, "hits": self.hits, "runs": self.runs,
                "max_runs": self.max_runs, "reached_goal": self.reached_goal,
                "planned_hits": self.planned_hits, "faults": self.faults.to_dict(),
                "run_lengths": self.run_lengths.to_dict()}


def soak(params: WorldParams | str, learner: Learner, *, hits: int, seed: int = 0,
         max_hits_per_run: int = 1000, max_runs: int | None = None,
         executor: Executor | None = None,
         progress: Callable[[int], None] | None = None) -> SoakResult:
    """Juggle ``hits`` successful hits with ``learner`` (frozen), counting every fault; stop
    after ``max_runs`` runs if the goal is not reached (default: practice's
    ``default_max_runs``, ten per hit: in a world where the robot never hits, a soak would
    otherwise relaunch the ball forever)."""
    params = world_argument(params)
    learner = learner_argument(learner)
    hits = int_parameter("hits", hits, minimum=1)
    seed = seed_parameter("seed", seed)
    max_hits_per_run = int_parameter("max_hits_per_run", max_hits_per_run, minimum=1)
    max_runs = (default_max_runs(hits) if max_runs is None
                else int_parameter("max_runs", max_runs, minimum=1))
    executor = executor or Executor()
    batch = CLUSTER_BATCH_RUNS if executor.scheduler is not None else executor.workers
    total, runs, planned, faults = 0, 0, 0, Faults()
    run_hits: list[int] = []
    cap = min(max_hits_per_run, hits)  # no one run need pass the goal (the help says so)
    while total < hits and runs < max_runs:
        tasks = [(params, learner, np.random.SeedSequence(seed, spawn_key=(runs + i,)),
                  cap) for i in range(min(batch, max_runs - runs))]
        for result in executor.map(juggling_run, tasks):
            if total >= hits:
                break
            total += result.hits
            run_hits.append(result.hits)
            runs += 1
            planned += len(result.rows)
            faults = faults + result.faults
            if progress is not None:
                progress(min(total, hits))
    return SoakResult(world=params.name, world_version=params.version,
                      world_hash=params.parameter_hash(), learner=describe_learner(learner),
                      seed=seed, hits_goal=hits, hits=total, runs=runs, max_runs=max_runs,
                      planned_hits=planned,
                      faults=faults,
                      run_lengths=run_length_stats(run_hits, max_hits=cap, seed=seed))
