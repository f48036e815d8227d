"""Beyond the paper, inside the reproduce report (``juggler reproduce --beyond``).

The learners this project adds (:data:`LEARNERS`) against the paper's polynomial, on the
protocol's world and seed: for each, one practice session and, after 25, 50, 105 and 210 of
its hits (:data:`BUDGETS`; 210 is about what the protocol itself spends: ~50 learning trials
and ~160 practice hits), evaluation runs with learning frozen
(:func:`juggler.experiments.curve.learning_curves`), beside the world's noise floor on the
same evaluation runs (:func:`juggler.experiments.compare.floor_task`). Two readings follow
from the table, the issue's questions:

- half the practice: the best learner after 105 hits against the polynomial after 210;
- the noise floor: each learner's mean after 210 hits as a share of the floor's mean.

One seed's runs make wide intervals; the report gives the commands for ten seeds.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from juggler.experiments.compare import CompareEntry, floor_task, pooled_seed
from juggler.experiments.curve import LearningCurves, learning_curves
from juggler.experiments.parallel import Executor
from juggler.experiments.results import RunLengthStats, run_length_stats
from juggler.world.params import WorldParams

LEARNERS = ("polynomial", "newton", "lwr", "rls", "gp", "sweetspot")
"""The paper's learner first, then this project's (``gp`` and ``sweetspot``, on its default
``gp`` base, only with the ``juggler[gp]`` extra)."""
BUDGETS = (25, 50, 105, 210)
"""Practice hits after which each learner is evaluated."""
PAPER_BUDGET = 210
"""About the protocol's own learning: ~50 first- and second-hit trials + ~160 practice hits."""
HALF_BUDGET = 105
"""Half of :data:`PAPER_BUDGET`: the issue's "the polynomial's mean with half its practice"."""
FOLDER = "beyond"
"""Sub-folder of the report for the curve's files and practice stores."""


@dataclass(frozen=True)
class BeyondPaper:
    """The learning curves of :data:`LEARNERS` and the world's floor on one seed."""

    curves: LearningCurves
    floor: RunLengthStats
    skipped: dict[str, str]
    """Learners left out, with why (an extra that is not installed)."""

    def point(self, learner: str, budget: int) -> RunLengthStats:
        return self.curves.points[(learner, budget)]

    @property
    def learners(self) -> list[str]:
        return list(self.curves.settings["learners"])

    def best_at(self, budget: int, *, besides: str = "polynomial") -> str | None:
        """The learner other than ``besides`` with the highest mean after ``budget`` hits."""
        others = [name for name in self.learners if name != besides]
        return max(others, key=lambda n: self.point(n, budget).mean) if others else None

    def to_dict(self) -> dict[str, Any]:
        curves = self.curves.to_dict()
        return {"world": curves["world"], "seeds": curves["seeds"],
                "budgets": curves["budgets"], "runs": curves["runs"],
                "max_hits": curves["max_hits"], "folder": FOLDER,
                "curves": curves["curves"], "noise_floor": self.floor.to_dict(),
                "skipped": dict(self.skipped)}


def available_learners() -> tuple[list[str], dict[str, str]]:
    """:data:`LEARNERS` that can run here, and the others with the reason: a learner whose
    extra is missing refuses to be built, saying which to install (gp without scikit-learn,
    and sweetspot on it)."""
    from juggler.learning import LearnerSpecError, make_learner

    names, skipped = [], {}
    for name in LEARNERS:
        try:
            make_learner(name)
        except LearnerSpecError as exc:
            cause: BaseException | None = exc
            while cause is not None and not isinstance(cause, ImportError):
                cause = cause.__cause__
            if cause is None:
                raise
            skipped[name] = str(cause)
            continue
        names.append(name)
    return names, skipped


def beyond_the_paper(params: WorldParams, *, seed: int, report_dir: str | Path, runs: int,
                     max_hits: int, executor: Executor | None = None,
                     progress: Callable[[int, int], None] | None = None) -> BeyondPaper:
    """Practise and evaluate every available learner of :data:`LEARNERS` on ``seed``, and
    juggle the world's noise-only twin on the same evaluation runs. Files go to
    ``report_dir/beyond`` (its practice stores are made afresh: a store of an earlier run in
    another world would be refused). ``progress(done, total)`` counts the tasks."""
    from juggler.learning import make_learner

    names, skipped = available_learners()
    folder = Path(report_dir) / FOLDER
    shutil.rmtree(folder / "stores", ignore_errors=True)
    executor = executor or Executor()
    total = len(names) + 1

    def report(done: int) -> None:
        if progress is not None:
            progress(done, total)

    report(0)
    curves = learning_curves([(name, make_learner(name)) for name in names], params,
                             seeds=[seed], budgets=BUDGETS, runs=runs, max_hits=max_hits,
                             out_dir=folder, executor=executor, progress=report)
    (entry,) = executor.map(floor_task, [(params, seed, runs, max_hits)])
    report(total)
    return BeyondPaper(curves=curves, floor=_stats(entry), skipped=skipped)


def _stats(entry: CompareEntry) -> RunLengthStats:
    """The floor's runs pooled as ``juggler compare`` pools a world's seeds (one seed: the
    entry's own interval)."""
    return run_length_stats(entry.run_hits, max_hits=entry.max_hits,
                            seed=pooled_seed([entry.seed]))
