"""Learning curves: mean hits against practice hits, one curve per learner (``juggler curve``).

For every learner and seed: one practice session up to the largest budget (stored in
``out/stores/``), then, for each budget N, the learner fitted on the first N hits it learned
from (what it knew after N practice hits: every learner's ``fit`` forgets, then learns from
the records in order) evaluated on the seed's evaluation runs, as in ``juggler compare``.
The curve's points pool the seeds: mean hits with their 95 % interval, over the seeds
(Student's t of the seeds' means) where there are several, else over the runs.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from juggler import software_versions
from juggler.experiments.compare import (
    CompareEntry,
    evaluation_entry,
    map_into_stores,
    pooled_seed,
    practice_runs_to,
    refuse_foreign_stores,
    refuse_shared_stores,
    refuse_too_little_practice,
    resumed_practice,
    store_file,
    sweep_advice,
    sweep_arguments,
)
from juggler.experiments.outputs import check_output_folder, write_together
from juggler.experiments.parallel import Executor
from juggler.experiments.plotting import new_figure
from juggler.experiments.results import RunLengthStats, pooled_run_length_stats
from juggler.learning import Learner, describe_learner, learner_from_description
from juggler.learning.base import TooFewRecordsError
from juggler.learning.stability import session_rho
from juggler.validation import int_parameter
from juggler.world.params import WorldParams

FILES = {"json": "curve.json", "figure": "learning_curve.png"}
"""File name of every output, by the name ``_write_files`` returns it under."""


def curve_task(params: WorldParams, learner: Learner, label: str, seed: int,
               budgets: tuple[int, ...], runs: int, max_hits: int,
               store: str) -> list[tuple[int, CompareEntry]]:
    """Practise once up to the largest budget; evaluate after each budget: ``(budget,
    entry)`` pairs (the entry's ``practice_hits`` is less if the session learned less)."""
    from juggler.experiments.practice import check_fitted
    from juggler.experiments.store import ExperienceStore

    path = Path(store)
    session = resumed_practice(params, copy.deepcopy(learner), hits=max(budgets), seed=seed,
                               store_path=path)
    with ExperienceStore.open(path) as opened:
        records = opened.learned_records()
        description = opened.session()["learner"]
        practice_runs = {budget: practice_runs_to(opened, session, min(budget, len(records)))
                         for budget in budgets}
    entries = []
    for budget in budgets:
        try:
            fitted = learner_from_description(description).fit(records[:budget])
        except TooFewRecordsError as exc:
            raise TooFewRecordsError(f"store {path}: {exc} " + sweep_advice(
                label, params, seed, budget, "--budgets")) from None
        check_fitted(fitted, min(budget, len(records)), f"store {path}: ",
                     sweep_advice(label, params, seed, budget, "--budgets"))
        entries.append((budget, evaluation_entry(
            params, lambda fitted=fitted: fitted, label=label, seed=seed, runs=runs,
            max_hits=max_hits, practice_hits=min(budget, len(records)),
            practice_runs=practice_runs[budget], store=str(path),
            rho=session_rho(fitted, records[:budget]))))
    return entries


@dataclass(frozen=True)
class LearningCurves:
    entries: tuple[CompareEntry, ...]
    points: dict[tuple[str, int], RunLengthStats]
    settings: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        return {**self.settings, "results": [e.to_dict() for e in self.entries],
                "curves": [{"learner": learner, "practice_hits": budget, **stats.to_dict()}
                           for (learner, budget), stats in self.points.items()]}


def learning_curves(learners: Sequence[tuple[str, Learner]], world: WorldParams | str, *,
                    seeds: Sequence[int], budgets: Sequence[int], runs: int, max_hits: int,
                    out_dir: str | Path, executor: Executor | None = None,
                    progress: Callable[[int], None] | None = None) -> LearningCurves:
    learners, (world,), seeds, runs, max_hits = sweep_arguments(learners, [world], seeds, runs,
                                                                max_hits)
    budgets = tuple(sorted({int_parameter("budgets", b, minimum=1) for b in budgets}))
    if not budgets:
        raise ValueError("The 'budgets' argument must hold at least one practice budget.")
    refuse_too_little_practice(learners, budgets[0], "budgets")
    refuse_shared_stores([label for label, _ in learners], [world.name])
    # Absolute: a worker process (joblib reuses them) may have another working directory.
    out = Path(out_dir).resolve()
    check_output_folder(out, FILES.values(), folders=("stores",))
    (out / "stores").mkdir(parents=True, exist_ok=True)
    tasks = [(world, learner, label, seed, budgets, runs, max_hits,
              str(store_file(out / "stores", label, world.name, seed)))
             for label, learner in learners for seed in seeds]
    refuse_foreign_stores([(world, task[1], task[3], Path(task[7])) for task in tasks])
    pairs = [pair for group in map_into_stores(executor or Executor(), curve_task, tasks,
                                               progress)
             for pair in group]
    entries = tuple(entry for _, entry in pairs)
    points = {}
    for label, _ in learners:
        for budget in budgets:
            points[(label, budget)] = pooled_run_length_stats(
                [e.run_hits for b, e in pairs if e.learner == label and b == budget],
                max_hits=max_hits, seed=pooled_seed(seeds))
    curves = LearningCurves(entries=entries, points=points, settings={
        "world": world.name, "world_version": world.version,
        "world_hash": world.parameter_hash(), "learners": [label for label, _ in learners],
        "learner_descriptions": [{"label": label, **describe_learner(learner)}
                                 for label, learner in learners],
        "seeds": list(seeds), "budgets": list(budgets), "runs": runs, "max_hits": max_hits,
        "software": software_versions()})
    write_together(out, lambda folder: _write_files(curves, folder))
    return curves


def _write_files(curves: LearningCurves, out: Path) -> dict[str, Path]:
    """curve.json and learning_curve.png."""
    paths = {key: out / name for key, name in FILES.items()}
    paths["json"].write_text(json.dumps(curves.to_dict(), indent=2) + "\n")
    _plot(curves, paths["figure"])
    return paths


DODGE = 0.08
"""Each learner's points are moved along the (log) budget axis by this fraction per learner,
so that the intervals and capped counts of learners at one budget do not cover each other."""


def _plot(curves: LearningCurves, path: Path) -> None:
    fig = new_figure(figsize=(7.2, 4.0))
    ax = fig.add_subplot()
    learners = curves.settings["learners"]
    budgets = curves.settings["budgets"]
    for k, label in enumerate(learners):
        stats = [curves.points[(label, b)] for b in budgets]
        means = np.array([s.mean for s in stats])
        low, high = np.array([s.error_bar() for s in stats]).T
        x = np.array(budgets, dtype=float) * (1.0 + DODGE) ** (k - 0.5 * (len(learners) - 1))
        line = ax.errorbar(x, means, yerr=[low, high], capsize=2, marker="o", markersize=4,
                           label=label)
        for xk, mean, s in zip(x, means, stats, strict=True):
            # A capped mean is a lower bound: say how many runs were cut; a point with no
            # interval is not one of no spread.
            notes = ([f"{s.capped_runs}/{s.runs}"] if s.capped_runs else []) + (
                ["no CI"] if s.between_sessions_ci95 is None else [])
            if notes:
                ax.annotate(" ".join(notes), (xk, mean), fontsize=6,
                            color=line.lines[0].get_color(), ha="left", va="center",
                            xytext=(3, 0), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_xticks(budgets, [str(b) for b in budgets])
    ax.minorticks_off()
    ax.set_xlabel("practice hits")
    several = len(curves.settings["seeds"]) > 1
    ax.set_ylabel("mean hits per run (95 % CI" + (" of seeds)" if several else ")"))
    ax.set_title(f"Learning curves, {curves.settings['world']} (k/n: runs capped at "
                 f"{curves.settings['max_hits']})", fontsize="medium")
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
