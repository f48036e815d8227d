"""Learners side by side: ``juggler compare``.

For every learner, world and seed: a practice session of ``practice_hits`` hits (stored in
``out/stores/``), then an evaluation of the learned learner, ``runs`` runs of up to
``max_hits`` hits with learning frozen. The evaluation's runs draw from the seed's child
``EVALUATION_STREAM``, apart from the practice runs (children 0, 1, 2, ...), so a learner is
never evaluated on the drops it practised on.

Each (learner, world, seed) is one task: the tasks go to the executor's workers (every core,
or a Dask cluster) and the numbers are the same for any ``jobs``. Per learner and world the
table pools the runs of all seeds: mean hits with two 95 % intervals (over the runs, and over
the seeds where there are several: ``results.session_mean_interval``), median, capped runs;
the figures show those means with their intervals and the survival curves (the fraction of
runs still going after n hits).
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import hashlib
import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from juggler import software_versions
from juggler.experiments.juggle import juggle
from juggler.experiments.outputs import check_output_folder, write_together
from juggler.experiments.parallel import Executor
from juggler.experiments.plotting import new_figure
from juggler.experiments.practice import default_max_runs, practice
from juggler.experiments.results import (
    RunLengthStats,
    UnseenErrors,
    counted,
    interval_text,
    millimetres,
    pooled_run_length_stats,
    run_length_stats,
    session_interval_text,
)
from juggler.learning import Learner, describe_learner
from juggler.learning.base import learner_argument
from juggler.learning.stability import session_rho
from juggler.validation import bool_parameter, int_parameter, seed_parameter
from juggler.world.params import WorldParams, world_argument

EVALUATION_STREAM = 0xE7A1
"""The evaluation's runs are the children of ``SeedSequence(seed, spawn_key=(EVALUATION_STREAM,))``:
a stream of their own, apart from the practice runs ``SeedSequence(seed, spawn_key=(r,))``.
A run draws from its key's children and grandchildren (release, impacts, each camera: the
lab's ``reset``), so practice run ``EVALUATION_STREAM`` itself would draw its camera noise
from evaluation run 2's generators: a sweep's sessions stop short of it (``MAX_SWEEP_RUNS``)."""
MAX_SWEEP_RUNS = EVALUATION_STREAM
"""The most practice runs of a sweep's session (59,297: the default of ten a hit is below it
up to 5,929 practice hits); one that reaches it stops there, as ``--max-runs`` stops
``juggler practice``."""

FILES = {"json": "compare.json", "csv": "compare.csv", "table": "compare.md",
         "means": "mean_hits.png", "survival": "survival.png"}


@dataclass(frozen=True)
class CompareEntry:
    """One learner in one world with one seed: its practice and its evaluation."""

    learner: str
    world: str
    seed: int
    practice_hits: int
    practice_runs: int
    run_hits: tuple[int, ...]
    max_hits: int
    mean_hits: float
    median_hits: float
    ci95: tuple[float, float] | None
    capped_runs: int
    store: str
    unseen: UnseenErrors = UnseenErrors()
    rho: float | None = None
    """``ρ(I - J G)`` of the practised learner, ``J`` estimated from its session's records
    (:func:`juggler.learning.stability.session_rho`): below 1 its iteration converges; None
    for a learner whose update is not an iteration with a gain, or whose session's hits do
    not determine ``J``."""
    twin_hash: str | None = None
    """For a twin's row (the noise floor, the physical twin): the parameter hash of the twin
    that ran, which ``world`` (the row's world) does not tell: a twin is made by code
    (``juggler.world.twins``) that can change while the world keeps its version; None for a
    learner's row."""

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        # The cap under the name every other output gives it (``max_hits`` is kept).
        out["max_hits_per_run"] = self.max_hits
        out["run_hits"] = list(self.run_hits)
        out["ci95"] = None if self.ci95 is None else list(self.ci95)
        out["unseen"] = self.unseen.to_dict()
        return out


def evaluation_entry(params: WorldParams, make_learner: Callable[[], Learner], *, label: str,
                     seed: int, runs: int, max_hits: int, practice_hits: int,
                     practice_runs: int, store: str, rho: float | None = None) -> CompareEntry:
    """``runs`` frozen runs on ``seed``'s evaluation stream, as one entry (``rho``: the
    practised learner's, :attr:`CompareEntry.rho`)."""
    evaluation_seed = np.random.SeedSequence(seed, spawn_key=(EVALUATION_STREAM,))
    results = juggle(params, make_learner, runs=runs, max_hits=max_hits, seed=evaluation_seed)
    stats = run_length_stats([r.hits for r in results], max_hits=max_hits,
                             seed=evaluation_seed)
    return CompareEntry(learner=label, world=params.name, seed=seed,
                        practice_hits=practice_hits, practice_runs=practice_runs,
                        run_hits=stats.hits, max_hits=max_hits, mean_hits=stats.mean,
                        median_hits=stats.median, ci95=stats.ci95,
                        capped_runs=stats.capped_runs, store=store,
                        unseen=UnseenErrors.of(row for r in results for row in r.rows),
                        rho=rho)


def compare_task(params: WorldParams, learner: Learner, label: str, seed: int,
                 practice_hits: int, runs: int, max_hits: int, store: str) -> CompareEntry:
    """Practise ``learner`` in ``params`` with ``seed`` (resuming the store if it exists),
    then evaluate what it learned."""
    from juggler.experiments.practice import fitted_learner
    from juggler.experiments.store import ExperienceStore

    path = Path(store)
    # A copy: the tasks share one prototype when they run in this process.
    session = resumed_practice(params, copy.deepcopy(learner), hits=practice_hits, seed=seed,
                               store_path=path)
    with ExperienceStore.open(path) as opened:
        # A store kept from a longer comparison in the same --out holds more: the learner
        # after practice_hits of them is the one asked for (its first hits are the same).
        learned, fitted_on = fitted_learner(opened, practice_hits, advice=sweep_advice(
            label, params, seed, practice_hits, "--practice-hits"))
        practice_runs = practice_runs_to(opened, session, fitted_on)
        rho = session_rho(learned, opened.learned_records()[:fitted_on])
    return evaluation_entry(params, lambda: learned, label=label, seed=seed, runs=runs,
                            max_hits=max_hits, practice_hits=fitted_on,
                            practice_runs=practice_runs, store=str(path), rho=rho)


def sweep_advice(label: str, params: WorldParams, seed: int, hits: int, option: str) -> str:
    """What to do when a sweep's learner cannot fit what it practised: which learner, world,
    seed and budget, and the option to raise (a learner's ``fit_minimum`` is checked before
    the sweep, but some count only some hits: the face-only polynomial, those on the
    paddle's face)."""
    return (f"(learner {label!r} in {params.name}, seed {seed}, after {hits} practice hits: "
            f"give a larger {option}.)")


def practice_runs_to(store, session, hits: int) -> int:
    """The practice runs a session took to learn its first ``hits`` hits: all its runs if
    that is every hit it learned (the runs that learned nothing included), else up to the run
    of the last of them."""
    if hits < session.hits_learned:
        return store.runs_to_learn(hits)
    return session.runs


def map_into_stores(executor: Executor, fn, tasks: Sequence[tuple], progress) -> tuple:
    """``executor.map(fn, tasks, progress)`` for tasks that each practise into the store named
    by their eighth item. If the map stops (Ctrl-C, SIGTERM, a cluster lost), the stores are
    what the sweep keeps: a worker killed with it leaves its store's last hits in a
    write-ahead log beside the file, which is folded in here (measured: an interrupted
    two-learner sweep left two stores with ``-wal`` and ``-shm`` files). Only for workers on
    this machine: SQLite's locks do not reach across hosts, and a Dask worker elsewhere may
    still be writing its store (the next run that opens a store folds its log in anyway)."""
    from juggler.experiments.store import fold_in_log

    try:
        return tuple(executor.map(fn, tasks, progress))
    except BaseException:
        if executor.scheduler is None:
            for task in tasks:
                fold_in_log(task[7])
        raise


def refuse_foreign_stores(planned: Sequence[tuple[WorldParams, Learner, int, Path]]) -> None:
    """Before a sweep: refuse it if a store it would resume (``(world, learner, seed,
    path)``) holds another setting's session, so that it fails at once and not when its
    session's turn comes, after the others have practised."""
    from juggler.experiments.practice import check_same_session, session_identity
    from juggler.experiments.store import ExperienceStore, SessionMismatchError

    for params, learner, seed, path in planned:
        if not path.exists():
            continue
        try:
            with ExperienceStore.open(path) as store:
                check_same_session(store, params, session_identity(params, learner, seed))
        except SessionMismatchError as exc:
            raise another_setting(exc, path) from None


def refuse_shared_stores(labels: Sequence[str], world_names: Sequence[str]) -> None:
    """Before a sweep: refuse a learner label, or a world, given twice, and two whose names
    make the same store file name (:func:`_slug`: ``x/y`` and ``x_y``), so that they would
    share a store."""
    from juggler.experiments.store import StoreError

    for kind, option, names in (("learner label", "--learners", labels),
                                ("world", "--worlds", world_names)):
        seen: dict[str, str] = {}
        for name in names:
            if seen.get(_slug(name)) == name:
                raise StoreError(f"{option}: the {kind} {name!r} given twice")
            first = seen.setdefault(_slug(name), name)
            if first != name:
                raise StoreError(f"{option}: the {kind}s {first!r} and {name!r} would share "
                                 f"one store file ({_slug(name)}--...db): rename one")


def sweep_arguments(learners: Sequence[tuple[str, Learner]], worlds: Sequence[WorldParams | str],
                    seeds: Sequence[int], runs: int, max_hits: int
                    ) -> tuple[list[tuple[str, Learner]], list[WorldParams], list[int], int, int]:
    """A sweep's arguments checked before any work (``compare``, ``learning_curves``):
    ``(label, learner)`` pairs, worlds (names loaded), seeds (ints: each names a store), each
    list non-empty; a clear error naming the argument, not an exception from the middle of
    the sweep."""
    pairs = list(learners)
    if not pairs:
        raise ValueError("The 'learners' argument must hold at least one (label, learner) pair.")
    for pair in pairs:
        if not (isinstance(pair, tuple | list) and len(pair) == 2 and isinstance(pair[0], str)):
            raise TypeError("The 'learners' argument must hold (label, learner) pairs, e.g. "
                            f"[('gp', make_learner('gp'))]. Got {pair!r} instead.")
        learner_argument(pair[1], f"The learner labelled {pair[0]!r}")
    worlds = [world_argument(world) for world in worlds]
    if not worlds:
        raise ValueError("The 'worlds' argument must hold at least one world.")
    seeds = [seed_parameter("seeds", seed, sequence=False) for seed in seeds]  # each names a store
    if not seeds:
        raise ValueError("The 'seeds' argument must hold at least one seed.")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"The 'seeds' argument must give each seed once. Got {seeds!r}.")
    return ([(label, learner) for label, learner in pairs], worlds, seeds,
            int_parameter("runs", runs, minimum=1), int_parameter("max_hits", max_hits,
                                                                  minimum=1))


def refuse_too_little_practice(learners: Sequence[tuple[str, Learner]], hits: int,
                               name: str) -> None:
    """Before any practice: refuse a budget below what a learner's ``fit`` needs
    (``fit_minimum``): the evaluation fits each learner on the hits it practised. ``name``
    begins the message (the argument, or the command line's option)."""
    for label, learner in learners:
        needed = getattr(learner, "fit_minimum", 0)  # a class of the user's may not have it
        if hits < needed:
            raise ValueError(f"{name}: learner {label!r} needs at least {needed} practice "
                             f"hits to fit, got {hits}")


def resumed_practice(params: WorldParams, learner: Learner, *, hits: int, seed: int,
                     store_path: Path):
    """:func:`juggler.experiments.practice.practice` into ``store_path``, resuming the store
    if it exists (a comparison run again into the same folder goes on from its stores);
    a store of another setting there is refused in one line that says what to do."""
    from juggler.experiments.store import SessionMismatchError, StoreError

    if not store_path.parent.is_dir():  # made by the command before it sent the sessions
        import socket

        raise StoreError(f"{store_path.parent} is not there on {socket.gethostname()}, where "
                         f"this session runs: with --scheduler, --out must be on a file "
                         f"system that every worker sees under the same path")
    resume = store_path.exists()
    try:
        return practice(params, learner, hits=hits, seed=seed, store_path=store_path,
                        resume=resume, stability=False,  # each entry has its own rho
                        max_runs=min(default_max_runs(hits), MAX_SWEEP_RUNS))
    except SessionMismatchError as exc:  # others (a store in use, say) name their own cure
        raise another_setting(exc, store_path) from None


def another_setting(mismatch: Exception, path: Path) -> Exception:
    """A sweep's store of another session, in one line that says what to do."""
    from juggler.experiments.store import StoreError

    return StoreError(f"{mismatch}: its folder holds the stores of another setting; choose "
                      f"another --out, or delete {path.parent}")


FLOOR_LABEL = "noise floor"
"""The row of each world's noise floor (its noise-only twin without learning)."""
PHYSICAL_TWIN_LABEL = "physical twin"
"""The row of each world's physical twin without learning (``juggler.world.twins``): its
noise, ball, air and paddle contact on the ideal world, a robot calibrated perfectly."""
TWIN_LABELS = {"noise": FLOOR_LABEL, "physical": PHYSICAL_TWIN_LABEL}


def floor_task(params: WorldParams, seed: int, runs: int, max_hits: int,
               twin: str = "noise") -> CompareEntry:
    """The world's noise floor (or, ``twin="physical"``, its physical twin) on the evaluation
    runs of ``seed``: the reference the learners' rows are read against."""
    from juggler.learning import NoLearner
    from juggler.world.twins import TWINS

    made = TWINS[twin](params)
    entry = evaluation_entry(made, NoLearner, label=TWIN_LABELS[twin], seed=seed, runs=runs,
                             max_hits=max_hits, practice_hits=0, practice_runs=0, store="")
    # The row of the world, not the twin; the twin that ran named by its hash.
    return dataclasses.replace(entry, world=params.name, twin_hash=made.parameter_hash())


@dataclass(frozen=True)
class Comparison:
    """Every entry, and per learner and world the pooled run lengths of all seeds."""

    entries: tuple[CompareEntry, ...]
    pooled: dict[tuple[str, str], RunLengthStats]
    settings: dict[str, Any]

    def unseen(self, learner: str, world: str) -> UnseenErrors:
        """The unseen errors of one learner in one world, every seed's evaluation added up."""
        return sum((e.unseen for e in self.entries if e.learner == learner and e.world == world),
                   UnseenErrors())

    def to_dict(self) -> dict[str, Any]:
        return {
            **self.settings,
            "results": [e.to_dict() for e in self.entries],
            "pooled": [{"learner": learner, "world": world, **stats.to_dict(),
                        "unseen": self.unseen(learner, world).to_dict()}
                       for (learner, world), stats in self.pooled.items()],
        }


def pooled_seed(seeds: Sequence[int]) -> int | np.random.SeedSequence:
    """The seed of the interval of runs pooled over ``seeds``: for one seed, its evaluation
    runs' own stream (child EVALUATION_STREAM), so that the pooled row is that seed's entry,
    with the same interval in every output; for several, the smallest seed."""
    if len(seeds) == 1:
        return np.random.SeedSequence(seeds[0], spawn_key=(EVALUATION_STREAM,))
    return min(seeds)


def compare(learners: Sequence[tuple[str, Learner]], worlds: Sequence[WorldParams | str], *,
            seeds: Sequence[int], practice_hits: int, runs: int, max_hits: int,
            out_dir: str | Path, executor: Executor | None = None,
            progress: Callable[[int], None] | None = None,
            floor: bool = True, physical_twin: bool = False) -> Comparison:
    """Practise and evaluate every learner (``(label, fresh learner)``) in every world with
    every seed, and (``floor``) juggle each world's noise-only twin, and (``physical_twin``)
    its physical twin, on the same evaluation runs; write the table, figures, JSON and CSV to
    ``out_dir``."""
    learners, worlds, seeds, runs, max_hits = sweep_arguments(learners, worlds, seeds, runs,
                                                              max_hits)
    practice_hits = int_parameter("practice_hits", practice_hits, minimum=1)
    refuse_too_little_practice(learners, practice_hits, "practice_hits")
    floor = bool_parameter("floor", floor)
    physical_twin = bool_parameter("physical_twin", physical_twin)
    refuse_shared_stores([label for label, _ in learners], [p.name for p in worlds])
    # Absolute: a worker process (joblib reuses them) may have another working directory.
    out = Path(out_dir).resolve()
    check_output_folder(out, FILES.values(), folders=("stores",))
    stores = out / "stores"
    stores.mkdir(parents=True, exist_ok=True)
    tasks = [(params, learner, label, seed, practice_hits, runs, max_hits,
              str(store_file(stores, label, params.name, seed)))
             for label, learner in learners for params in worlds for seed in seeds]
    refuse_foreign_stores([(task[0], task[1], task[3], Path(task[7])) for task in tasks])
    twins = [kind for kind, wanted in (("noise", floor), ("physical", physical_twin)) if wanted]
    floor_tasks = [(params, seed, runs, max_hits, kind)
                   for kind in twins for params in worlds for seed in seeds]
    executor = executor or Executor()
    entries = map_into_stores(executor, compare_task, tasks, progress)
    if floor_tasks:
        offset = len(tasks)
        entries += tuple(executor.map(floor_task, floor_tasks,
                                      None if progress is None
                                      else lambda n: progress(offset + n)))
    labels = [label for label, _ in learners] + [TWIN_LABELS[kind] for kind in twins]
    pooled: dict[tuple[str, str], RunLengthStats] = {}
    for label in labels:
        for params in worlds:
            mine = [e for e in entries if e.learner == label and e.world == params.name]
            pooled[(label, params.name)] = pooled_run_length_stats(
                [e.run_hits for e in mine], max_hits=max_hits, seed=pooled_seed(seeds))
    comparison = Comparison(entries=entries, pooled=pooled, settings={
        "learners": [{"label": label, **describe_learner(learner)}
                     for label, learner in learners],
        "worlds": [{"name": p.name, "version": p.version, "hash": p.parameter_hash()}
                   for p in worlds],
        "seeds": list(seeds), "practice_hits": practice_hits, "runs": runs,
        "max_hits": max_hits, "noise_floor": floor, "physical_twin": physical_twin,
        "software": software_versions()})
    write_files(comparison, out)
    return comparison


SLUG_MAX = 60
"""The longest name part of a store's file name (characters)."""


def store_file(folder: Path, label: str, world: str, seed: int) -> Path:
    """The store of one sweep session: ``LABEL--WORLD--seedS.db`` in ``folder``, each name
    as a file-name part (:func:`_slug`)."""
    return folder / f"{_slug(label)}--{_slug(world)}--seed{seed}.db"


def _slug(text: str) -> str:
    """``text`` as a file-name part: other characters than letters, digits and ``-_.`` become
    ``_``. A longer text than ``SLUG_MAX`` keeps its start and ends with a hash of the whole,
    so that two long names (a world with several ``--set``s) never share a store."""
    slug = "".join(c if c.isalnum() or c in "-_." else "_" for c in text)
    if len(slug) <= SLUG_MAX:
        return slug
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    return f"{slug[:SLUG_MAX - 13]}-{digest}"


# ---------------------------------------------------------------------- files
def write_files(comparison: Comparison, out: Path) -> dict[str, Path]:
    """compare.json, compare.csv (one row per learner, world and seed), compare.md (the
    pooled table) and the two figures, replacing an earlier comparison's together."""
    return write_together(out, lambda folder: _write_files(comparison, folder))


def _write_files(comparison: Comparison, out: Path) -> dict[str, Path]:
    paths = {key: out / name for key, name in FILES.items()}
    paths["json"].write_text(json.dumps(comparison.to_dict(), indent=2) + "\n")
    with paths["csv"].open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["learner", "world", "seed", "practice_hits", "practice_runs",
                         "runs", "mean_hits", "ci95_low", "ci95_high", "median_hits",
                         "capped_runs", "max_hits", "rho"])
        for e in comparison.entries:
            low, high = e.ci95 if e.ci95 is not None else ("", "")
            writer.writerow([e.learner, e.world, e.seed, e.practice_hits, e.practice_runs,
                             len(e.run_hits), e.mean_hits, low, high, e.median_hits,
                             e.capped_runs, e.max_hits, "" if e.rho is None else e.rho])
    paths["table"].write_text(markdown_table(comparison))
    _plot_means(comparison, paths["means"])
    _plot_survival(comparison, paths["survival"])
    return paths


def convergence_lines(entries: Sequence[CompareEntry]) -> list[str]:
    """Per learner and world whose sessions have a ``rho`` (the iterative learners whose
    session's hits determine ``J``), the range of ``ρ(I - J G)`` over its sessions and how
    many are below 1."""
    lines = []
    for learner, world in dict.fromkeys((e.learner, e.world) for e in entries):
        rhos = [e.rho for e in entries
                if e.learner == learner and e.world == world and e.rho is not None]
        if not rhos:
            continue
        spread = f"{min(rhos):.2f}" if len(rhos) == 1 else f"{min(rhos):.2f}-{max(rhos):.2f}"
        below = sum(rho < 1.0 for rho in rhos)
        lines.append(f"{learner} on {world}: ρ(I - J G) {spread} over "
                     f"{counted(len(rhos), 'session')}, {below} below 1")
    return lines


def markdown_table(comparison: Comparison) -> str:
    """Per learner and world, the runs of all seeds pooled."""
    seeds = comparison.settings["seeds"]
    lines = [f"# juggler compare: {counted(len(seeds), 'seed')}, "
             f"{counted(comparison.settings['runs'], 'run')} each, practice "
             f"{comparison.settings['practice_hits']} hits", "",
             "| learner | world | mean hits (95 % CI of runs) | 95 % CI of seeds | median "
             "| capped | practice hits |",
             "|---|---|--:|--:|--:|--:|--:|"]
    for (learner, world), stats in comparison.pooled.items():
        practised = [e.practice_hits for e in comparison.entries
                     if e.learner == learner and e.world == world]
        ci = interval_text(stats.ci95, stats.runs)
        lines.append(f"| {learner} | {world} | {stats.mean:.2f}{ci} | "
                     f"{session_interval_text(stats)} | {stats.median_text} | "
                     f"{stats.capped_runs} of {stats.runs} at {stats.max_hits} | "
                     f"{sum(practised)} ({counted(len(practised), 'session')}) |")
    lines += ["", "A capped run is a lower bound, and so is a mean with capped runs.",
              "The runs' interval is for the learners these seeds practised; the seeds' "
              "(the session as the unit) is for the learner: judge learners by it.", ""]
    convergence = convergence_lines(comparison.entries)
    if convergence:
        lines += ["## Convergence of the iterative learners", "",
                  *[f"- {line}" for line in convergence], "",
                  "J = ∂result/∂aim is estimated from each session's records; below 1 the "
                  "error shrinks by that factor an iteration.", ""]
    lines += ["## What the robot cannot see (ground truth, evaluation only)", "",
              "| learner | world | measured - true result x, y, apex z | where the ball "
              "met the paddle, mean x, y | its rms distance from the centre (mm) |",
              "|---|---|---|---|--:|"]
    for learner, world in comparison.pooled:
        unseen = comparison.unseen(learner, world)
        bias, mean, rms = (unseen.measurement_bias_m, unseen.contact_mean_xy_m,
                           unseen.contact_rms_m)
        lines.append(f"| {learner} | {world} | {millimetres(bias)} | {millimetres(mean)} | "
                     f"{'-' if rms is None else f'{1000 * rms:.0f}'} |")
    lines += ["", "A learner drives the *measured* result to the target. Where the cameras or "
              "the arm are miscalibrated the measured result is biased, the robot cannot see "
              "the bias, and the ball meets the real paddle off its centre."]
    return "\n".join(lines) + "\n"


LEGEND_CHAR_IN = 0.07
"""Width, inches, of one character of a legend label at matplotlib's "small" size (8.3 pt
with the default 10 pt font): an average character is about 0.55 em, 0.063 in."""
LEGEND_PAD_IN = 0.6
"""The legend's box, handle and padding, inches, besides its label."""


def _plot_means(comparison: Comparison, path: Path) -> None:
    """Mean hits with their 95 % intervals, one group of bars per world."""
    learners = list(dict.fromkeys(learner for learner, _ in comparison.pooled))
    worlds = list(dict.fromkeys(world for _, world in comparison.pooled))
    # The legend stands right of the axes: room for its longest label (a user's learner may
    # be labelled by its file's path), else constrained layout squeezes the axes to nothing.
    legend_in = LEGEND_PAD_IN + LEGEND_CHAR_IN * max(len(label) for label in learners)
    fig = new_figure(figsize=(1.2 + legend_in
                              + 1.6 * len(worlds) * max(1, len(learners)) / 2, 3.6))
    ax = fig.add_subplot()
    width = 0.8 / len(learners)
    for i, learner in enumerate(learners):
        stats = [comparison.pooled[(learner, w)] for w in worlds]
        x = np.arange(len(worlds)) + (i - (len(learners) - 1) / 2) * width
        means = np.array([s.mean for s in stats])
        low, high = np.array([s.error_bar() for s in stats]).T
        ax.bar(x, means, width, yerr=[low, high], capsize=3, label=learner)
        for xi, top, s in zip(x, means + high, stats, strict=True):
            # A capped mean is a lower bound: say how many runs were cut; a bar with no
            # interval (one run, one seed of one run) is not one of no spread.
            notes = ([f"{s.capped_runs}/{s.runs}\ncapped"] if s.capped_runs else []) + (
                ["no CI"] if s.between_sessions_ci95 is None else [])
            if notes:
                ax.annotate("\n".join(notes), (xi, top), fontsize=6, ha="center",
                            va="bottom", xytext=(0, 2), textcoords="offset points")
    ax.margins(y=0.15)  # room above the bars for the capped counts
    ax.set_xticks(np.arange(len(worlds)), worlds)
    several = len(comparison.settings["seeds"]) > 1
    ax.set_ylabel("mean hits per run (95 % CI" + (" of seeds)" if several else ")"))
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.savefig(path, dpi=120)


def _plot_survival(comparison: Comparison, path: Path) -> None:
    """Fraction of runs still going after n hits, per learner and world (runs of all seeds)."""
    fig = new_figure(figsize=(6.0, 3.8))
    ax = fig.add_subplot()
    max_hits = comparison.settings["max_hits"]
    n = np.arange(0, max_hits + 1)
    for (learner, world), stats in comparison.pooled.items():
        hits = np.array(stats.hits)
        ax.step(n, [(hits >= k).mean() for k in n], where="post", label=f"{learner}, {world}")
    ax.set_xlabel("hits n")
    ax.set_ylabel("fraction of runs with at least n hits")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
