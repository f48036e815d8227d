"""How much of a learner's gap to the physical twin is the bias the robot cannot see?

A learner drives the robot's *measured* result to the target. Where a world's cameras or arm
are miscalibrated, the measured result is off the true one by a bias that nothing the robot
senses reveals (``juggler.experiments.results.UnseenErrors``), so even a perfect learner of the
measured error lands the ball off the paddle's centre. This script measures what that bias
costs, in three steps:

1. ``juggler compare`` of ``--learners`` in ``--world`` (practice, then frozen evaluation),
   which reports each learner's mean hits and its unseen bias ``b = mean(result - true)``
   (ground truth, evaluation only);
2. the world's physical twin (its noise, ball, air and paddle contact on the ideal world: a
   robot calibrated perfectly) juggled without learning, ``--twin-runs`` runs;
3. the same twin on the same runs with every aim moved by the learner's bias (a constant
   correction ``Δaim = b``, frozen): where the learner's true results land in the world.

If the learner's mean hits in the world are near step 3's, its gap to the physical twin is
the unseen bias, which no learner of the measured error can close. Usage::

    python benchmarks/unseen_bias_cost.py --world lab1989 --learners gp,rls --seeds 0-1 \\
        --practice-hits 105 --runs 10 --twin-runs 30 --max-hits 1000 --jobs 2
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from collections.abc import Callable, Sequence

import numpy as np

from juggler.cli import progress_bar, seed_range
from juggler.experiments.compare import compare
from juggler.experiments.juggle import juggle, summarize
from juggler.experiments.parallel import Executor
from juggler.learning import NoLearner
from juggler.learning.registry import make_learner
from juggler.world.params import load_world
from juggler.world.twins import physical_twin

TWIN_SEED = 0x7A1
"""Seed of the twin's runs: the same runs with and without the bias."""


def twin_with_bias(world: str, bias_m: Sequence[float] | None, *, runs: int, max_hits: int,
                   jobs: int | None, progress: Callable[[int], None] | None = None) -> dict:
    """The physical twin of ``world`` juggled without learning, every aim moved by ``bias_m``
    (None: aimed at the target): ``juggle --json``'s summary. ``progress(n)`` after each of
    the ``n`` runs done so far."""
    twin = physical_twin(load_world(world))
    if bias_m is None:
        make = NoLearner
    else:
        correction = [float(v) for v in bias_m]
        def make():
            return make_learner("constant", initial_correction=correction)
    results = juggle(twin, make, runs=runs, max_hits=max_hits, seed=TWIN_SEED,
                     executor=Executor(jobs=jobs), progress=progress)
    return summarize(twin.name, TWIN_SEED, results)


def steps(learners: Sequence[str], seeds: Sequence[int], twin_runs: int) -> int:
    """What :func:`measure` counts in its ``progress``: each learner's practice-and-evaluation
    sessions (one per seed), then the twin's runs, once aimed at the target and once per
    learner's bias."""
    return len(learners) * len(seeds) + twin_runs * (1 + len(learners))


def measure(world: str, learners: Sequence[str], seeds: Sequence[int], *, practice_hits: int,
            runs: int, twin_runs: int, max_hits: int, jobs: int | None,
            out_dir: str, progress: Callable[[int], None] | None = None) -> dict:
    """Steps 1-3 of the module docstring; one row per learner. ``progress(n)`` after each of
    the ``n`` of :func:`steps` done so far."""

    def counted_from(offset: int) -> Callable[[int], None] | None:
        return None if progress is None else lambda n: progress(offset + n)

    comparison = compare([(name, make_learner(name)) for name in learners], [load_world(world)],
                         seeds=seeds, practice_hits=practice_hits, runs=runs,
                         max_hits=max_hits, out_dir=out_dir, executor=Executor(jobs=jobs),
                         floor=False, progress=progress)
    sessions = len(learners) * len(seeds)
    twin = twin_with_bias(world, None, runs=twin_runs, max_hits=max_hits, jobs=jobs,
                          progress=counted_from(sessions))
    rows = []
    for i, name in enumerate(learners):
        done = sessions + (i + 1) * twin_runs  # the sessions, the twin, the biases before
        stats = comparison.pooled[(name, world)]
        unseen = comparison.unseen(name, world)
        shifted = twin_with_bias(world, unseen.measurement_bias_m, runs=twin_runs,
                                 max_hits=max_hits, jobs=jobs, progress=counted_from(done))
        rows.append({"learner": name, "mean_hits": stats.mean,
                     "ci95": None if stats.ci95 is None else list(stats.ci95),
                     "capped_runs": stats.capped_runs, "runs": stats.runs,
                     "unseen": unseen.to_dict(), "twin_with_bias": _short(shifted)})
    return {"world": world, "seeds": list(seeds), "practice_hits": practice_hits,
            "max_hits": max_hits, "twin": _short(twin), "learners": rows}


def _short(summary: dict) -> dict:
    keys = ("mean_hits", "ci95", "capped_runs", "median_hits", "unseen")
    return {"runs": len(summary["runs"]), **{k: summary[k] for k in keys}}


def _hits(row: dict) -> str:
    ci = "" if row["ci95"] is None else f" ({row['ci95'][0]:.0f}-{row['ci95'][1]:.0f})"
    return f"{row['mean_hits']:.0f}{ci}, {row['capped_runs']} capped"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--world", default="lab1989")
    ap.add_argument("--learners", default="gp,rls")
    ap.add_argument("--seeds", type=seed_range, default="0-1")
    ap.add_argument("--practice-hits", type=int, default=105)
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--twin-runs", type=int, default=30)
    ap.add_argument("--max-hits", type=int, default=1000)
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    start = time.perf_counter()
    learners = args.learners.split(",")
    total = steps(learners, args.seeds, args.twin_runs)
    # On stderr: stdout keeps the table or the JSON object alone.
    with tempfile.TemporaryDirectory() as out, progress_bar("unseen bias", total) as bar:
        task = bar.add_task("sessions, then the twin's runs", total=total)
        summary = measure(args.world, learners, args.seeds,
                          practice_hits=args.practice_hits, runs=args.runs,
                          twin_runs=args.twin_runs, max_hits=args.max_hits, jobs=args.jobs,
                          out_dir=out, progress=lambda n: bar.update(task, completed=n))
    summary["elapsed_s"] = time.perf_counter() - start
    if args.json:
        print(json.dumps(summary, indent=1))
        return
    print(f"physical twin of {args.world}: {_hits(summary['twin'])} "
          f"({summary['twin']['runs']} runs, cap {args.max_hits})")
    for row in summary["learners"]:
        bias = np.round(1000 * np.array(row["unseen"]["measurement_bias_m"]), 1).tolist()
        print(f"{row['learner']}: {_hits(row)} in {args.world}; unseen bias {bias} mm; the "
              f"twin aimed off by it: {_hits(row['twin_with_bias'])}")
    print(f"{summary['elapsed_s']:.0f} s")


if __name__ == "__main__":
    main()
