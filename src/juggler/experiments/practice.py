"""Practice while juggling (``juggler practice``) and evaluating what was learned
(``juggler evaluate``).

A practice session juggles run after run (the solenoid drops the ball again after each miss)
with one learner, updated after every measured hit (online learning), until the learner has
learned from ``hits`` hits. Every hit goes to an :class:`ExperienceStore` as soon as ground
truth has settled it, one transaction per hit.

Run ``r`` of a session has the seed ``SeedSequence(seed, spawn_key=(r,))`` (the ``r``-th
child of the session's seed, as in ``juggler juggle``), so a session is a pure function of
its world, learner and seed. That makes resuming exact: a killed session is resumed by
replaying the learner's updates from the stored records of the finished runs, then re-running
the interrupted run from its drop. Its hits come out as they did before the kill (the store
checks each against what it holds) and the session goes on: no hit lost, none doubled.
"""

from __future__ import annotations

import copy
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import juggler
from juggler.experiments.juggle import juggle, summarize
from juggler.experiments.parallel import Executor
from juggler.experiments.results import Faults, run_length_stats
from juggler.experiments.runner import RUN_TIMEOUT_PER_HIT_S, Episode, choose_aim, seed_learner
from juggler.experiments.store import (
    ExperienceStore,
    SessionMismatchError,
    StoreError,
    hit_values,
)
from juggler.learning import (
    Learner,
    TooFewRecordsError,
    describe_learner,
    learner_from_description,
)
from juggler.learning.base import learner_argument
from juggler.learning.records import HitRecord
from juggler.learning.registry import (
    LearnerSpecError,
    learner_sources,
    learner_spec,
    make_learner,
)
from juggler.learning.stability import (
    ITERATIVE,
    estimate_jacobian,
    session_stability,
    stability_report,
)
from juggler.validation import bool_parameter, int_parameter, seed_parameter
from juggler.world.lab import Lab
from juggler.world.params import WorldParams, apply_overrides, apply_settings, world_argument

IDENTITY_KEYS = ("world", "world_version", "world_hash", "learner", "seed", "juggler_version")
"""What a resumed session must share with the store's: a store from another world, learner,
seed or juggler version is refused, and so is one whose user learner's file has changed since
(``learner_sources``, checked by :func:`check_same_sources`)."""
RUNS_PER_HIT = 10
"""Default bound on runs: ``RUNS_PER_HIT * hits`` (at most ``MAX_DEFAULT_RUNS``). A world
where the robot never gets a hit measured (every swing refused, say) would otherwise practise
forever."""
MAX_DEFAULT_RUNS = 1_000_000
"""The default bound on runs is at most this, the most ``--max-runs`` takes (``cli.MAX_RUNS``):
a goal of a billion hits does not make a default of ten billion runs."""


def default_max_runs(hits: int) -> int:
    """The bound on runs of a session (or soak) of ``hits`` hits when none is given."""
    return min(RUNS_PER_HIT * hits, MAX_DEFAULT_RUNS)
PRACTICE_RUN_CAP = 10**9
"""The cap of a practice run: none in effect. A run ends at a miss or once the session's goal
is learned, never by a cap that depends on the goal, so a session with a smaller goal is
exactly the start of one with a larger goal (what ``--practice-hits`` below a store's and
``juggler curve``'s budgets rely on)."""
PRACTICE_STALL_TIMEOUT_S = 2 * RUN_TIMEOUT_PER_HIT_S
"""With no cap, a practice run whose ball is neither hit nor lost ends after this long,
simulated, without a hit due (a hit cycle takes ~0.9 s)."""


@dataclass(frozen=True)
class PracticeSummary:
    """What a practice session did.

    ``run_hits`` are the successful hits of each run. The last run is usually stopped by the
    goal, not by a miss, so the run-length statistics (``mean_hits``, ``median_hits``,
    ``ci95``, ``shortest_run_hits``, ``longest_run_hits``) are over the runs that ended by a
    miss (``complete_runs``). The learner improves
    during the session, so they mix early and late runs: ``juggler evaluate`` measures the
    learned learner.
    """

    store: str
    world: str
    world_version: int
    world_hash: str
    learner: dict[str, Any]
    seed: int
    hits_goal: int
    hits_learned: int
    hits_stored: int
    aimed_at_target_hits: int
    runs: int
    run_hits: tuple[int, ...]
    complete_runs: int
    mean_hits: float | None
    median_hits: float | None
    ci95: tuple[float, float] | None
    shortest_run_hits: int | None
    longest_run_hits: int | None
    reached_goal: bool
    resumed: bool
    records_sha256: str
    elapsed_s: float
    faults: Faults = Faults()
    """Faults of the runs this call juggled (a resumed session's earlier runs are not
    juggled again, so not counted again)."""
    fitted: bool = True
    """Whether the learner could propose at the end (``is_fitted``): if not (too few hits for
    its ``min_records``), evaluating the session is refused until it practises on."""
    stability: dict[str, Any] | None = None
    """How the session's iteration converges, as the learner stands at the end (see
    :func:`session_stability_found`); None if not asked for (``practice(stability=False)``)
    or with no hit on the paddle's face."""

    def to_dict(self) -> dict[str, Any]:
        from dataclasses import asdict

        out = asdict(self)
        out["faults"] = self.faults.to_dict()
        out["run_hits"] = list(self.run_hits)
        out["ci95"] = None if self.ci95 is None else list(self.ci95)
        # The runs left out of the statistics: stopped when the goal was reached (each run's
        # cap is the hits still to learn, so only a session's last run can be).
        out["capped_runs"] = self.runs - self.complete_runs
        return out


def session_identity(params: WorldParams, learner: Learner, seed: int) -> dict[str, Any]:
    """The session-table entries that identify a session.

    Raises
    ------
    LearnerSpecError
        If the learner's parameters hold a number that is not finite: JSON, the store's
        format, has no NaN or infinity, and NaN equals nothing, so the session could never
        be resumed or reused (the built-in learners refuse such values themselves).
    """
    description = describe_learner(learner)
    bad = _non_finite(description["params"])
    if bad is not None:
        raise LearnerSpecError(f"learner {description['learner']}: parameter {bad}: a store "
                               "records a session's learner parameters as JSON, which has no "
                               "NaN or infinity (and NaN equals nothing, so the session could "
                               "never be resumed): give a finite number")
    return {"world": params.name, "world_version": params.version,
            "world_hash": params.parameter_hash(), "learner": description,
            "seed": seed, "juggler_version": juggler.__version__,
            "learner_sources": learner_sources(learner)}


def _non_finite(value: Any, path: str = "") -> str | None:
    """``name = value`` of the first number in ``value`` (a learner description's
    parameters) that is not finite, or None."""
    if isinstance(value, float) and not math.isfinite(value):
        return f"{path.lstrip('.')} = {value!r}"
    if isinstance(value, dict):
        items = value.items() if "learner" not in value else value.get("params", {}).items()
        for key, item in items:
            found = _non_finite(item, f"{path}.{key}")
            if found is not None:
                return found
    if isinstance(value, list | tuple):
        for i, item in enumerate(value):
            found = _non_finite(item, f"{path}[{i}]")
            if found is not None:
                return found
    return None


def practice(params: WorldParams | str, learner: Learner, *, hits: int, seed: int,
             store_path: str | Path, resume: bool = False, max_runs: int | None = None,
             progress: Callable[[int, int], None] | None = None,
             on_run: Callable[[int, int], None] | None = None,
             stability: bool = True) -> PracticeSummary:
    """Practise in ``params`` until ``learner`` has learned from ``hits`` measured hits.

    Parameters
    ----------
    learner
        A fresh learner; with ``resume`` it is rebuilt from the store's description instead
        (the given one must match it).
    store_path
        The experience store; must not exist unless ``resume``.
    max_runs
        Stop after this many runs even if the goal is not reached (default
        :func:`default_max_runs`).
    progress
        Called with ``(hits learned, hits)`` after each hit.
    on_run
        Called with ``(run, max_runs)`` as each run starts (from 0): a session whose learner
        has stopped learning (every run a miss at once) juggles run after run with no hit
        learned, and a count of hits alone would look hung.
    stability
        Whether the summary reports the session's ``stability`` (a sweep that refits its
        learner computes its own, so it leaves this out).
    """
    # Every argument checked before the store is made: a store made for a bad seed could
    # neither be resumed (another seed) nor made again (it exists).
    params = world_argument(params)
    learner = learner_argument(learner)
    hits = int_parameter("hits", hits, minimum=1)
    seed = seed_parameter("seed", seed, sequence=False)  # the store records it
    resume = bool_parameter("resume", resume)
    max_runs = (default_max_runs(hits) if max_runs is None
                else int_parameter("max_runs", max_runs, minimum=1))
    started = time.perf_counter()
    identity = session_identity(params, learner, seed)
    store = (ExperienceStore.open(store_path) if resume else
             ExperienceStore.create(store_path, {**identity, "world_params": params.to_dict()}))
    try:
        store.claim()
        if resume:
            check_same_session(store, params, identity)
    except StoreError:
        store.close()
        raise
    if resume:
        learner = learner_from_description(identity["learner"])
    with store:
        stored_records = store.learned_records()
        held = len(stored_records)
        if resume and held >= hits:
            # The store holds the goal already (its unfinished run's hits included): a
            # session with this goal is its start, so there is nothing to practise, and its
            # own goal stays as it was.
            for record in stored_records:
                learner.update(record)
            return _summary(store, identity, params, seed, hits=hits, resume=resume,
                            learned=held, started=started, faults=Faults(), learner=learner,
                            stability=stability)
        finished = store.runs()
        if (finished and held == store.session().get("hits_goal")
                and next(store.hits(run=finished[-1][0] + 1), None) is None
                and len(finished) <= max_runs):  # it will be juggled again at once
            # The last run (no later one has hits) was stopped by the goal it reached; a
            # session with this larger goal would have gone on swinging in it. Juggle it
            # again from its drop (its hits up to the old goal come out as stored) rather
            # than start a new run.
            store.remove_run(finished[-1][0])
            finished = finished[:-1]
        store.set_session("hits_goal", hits)
        store.set_session("max_runs", max_runs)
        # Replay the learner's updates, in the order it made them.
        learned = 0
        for record in store.learned_records(before_run=len(finished)):
            learner.update(record)
            learned += 1
        lab = Lab(params)
        run = len(finished)
        faults = Faults()
        if progress is not None and held:
            progress(held, hits)  # what the store held; its unfinished run is replayed
        while learned < hits and run < max_runs:
            if on_run is not None:
                on_run(run, max_runs)
            # The count never goes back below what the store held while an unfinished run
            # is juggled again up to where it was.
            outcome = _practice_run(lab, learner, store, run=run, seed=seed,
                                    budget=hits - learned,
                                    progress=None if progress is None else
                                    (lambda n, base=learned: progress(max(base + n, held),
                                                                      hits)))
            learned += outcome.learned
            faults = faults + outcome.faults
            run += 1
        return _summary(store, identity, params, seed, hits=hits, resume=resume,
                        learned=learned, started=started, faults=faults, learner=learner,
                        stability=stability)


def _summary(store: ExperienceStore, identity: dict[str, Any], params: WorldParams,
             seed: int, *, hits: int, resume: bool, learned: int, started: float,
             faults: Faults, learner: Learner, stability: bool) -> PracticeSummary:
    """The session in ``store`` as it now stands, after a call that asked for ``hits``, with
    ``learner`` as it ends it (refused if the file was removed meanwhile: not stored)."""
    store.check_in_place()
    finished = store.runs()
    run_lengths = [(h, cap) for _, h, cap, _ in finished]
    # Runs that ended by a miss; the others were stopped by the goal (or timed out).
    complete = [h for h, cap in run_lengths if h < cap]
    stats = run_length_stats(complete, max_hits=hits, seed=seed) if complete else None
    aimed_at_target = sum(s.values["aimed_at_target"] for s in store.hits()
                          if s.run < len(finished))
    return PracticeSummary(
        store=str(store.path), world=params.name, world_version=params.version,
        world_hash=identity["world_hash"], learner=identity["learner"], seed=seed,
        hits_goal=hits, hits_learned=learned, hits_stored=store.hit_count(),
        aimed_at_target_hits=aimed_at_target, runs=len(finished),
        run_hits=tuple(h for h, _ in run_lengths),
        complete_runs=len(complete),
        mean_hits=None if stats is None else stats.mean,
        median_hits=None if stats is None else stats.median,
        ci95=None if stats is None else stats.ci95,
        shortest_run_hits=None if stats is None else stats.min,
        longest_run_hits=None if stats is None else stats.max,
        reached_goal=learned >= hits, resumed=resume,
        records_sha256=store.records_sha256(),
        elapsed_s=time.perf_counter() - started, faults=faults,
        fitted=bool(getattr(learner, "is_fitted", True)),
        stability=(session_stability_found(learner, store.learned_records())
                   if stability else None))


@dataclass(frozen=True)
class _RunOutcome:
    learned: int
    faults: Faults


def _practice_run(lab: Lab, learner: Learner, store: ExperienceStore, *, run: int,
                  seed: int, budget: int,
                  progress: Callable[[int], None] | None) -> _RunOutcome:
    """One run of a session: learn from at most ``budget`` hits, store each settled hit."""
    run_seed = np.random.SeedSequence(seed, spawn_key=(run,))
    episode = Episode(lab, seed=run_seed, max_hits=PRACTICE_RUN_CAP,
                      stall_timeout_s=PRACTICE_STALL_TIMEOUT_S)
    seed_learner(learner, run_seed)
    learned_hits: set[int] = set()
    while True:
        seen = episode.next_hit()
        for log in episode.take_measured():
            record = log.record()
            if len(learned_hits) < budget and log.plan.executed and record is not None:
                learner.update(record)
                learned_hits.add(log.plan.hit_index)
                if progress is not None:
                    progress(len(learned_hits))
        for row in episode.take_settled():
            store.add_hit(hit_values(run, row, learned=row.hit in learned_hits))
        if seen is None:
            break
        if len(learned_hits) >= budget:
            episode.stop()  # the goal is reached: let this ball come down, swing no more
            continue
        aim, fallback = choose_aim(learner, episode.target, seen.state)
        episode.hit(aim, aimed_at_target=fallback)
    result = episode.result()
    store.end_run(run, hits=result.hits, max_hits=result.max_hits, learned=len(learned_hits))
    return _RunOutcome(learned=len(learned_hits), faults=result.faults)


def check_same_session(store: ExperienceStore, params: WorldParams,
                       identity: dict[str, Any]) -> None:
    """Refuse (``SessionMismatchError``) a store whose session is not ``identity``'s
    (:func:`session_identity` of ``params``): another world by name or version, then by
    the parameters that differ, then the rest of ``IDENTITY_KEYS``, then the user learner's
    files (:func:`check_same_sources`)."""
    store.check_session(identity, ("world", "world_version"))
    _check_same_world(store, params)
    store.check_session(identity, IDENTITY_KEYS)
    check_same_sources(store, identity["learner_sources"])


def check_same_sources(store: ExperienceStore, now: dict[str, str] | None) -> None:
    """Refuse (``SessionMismatchError``) a session whose user learner's source file has
    changed since it practised (:func:`juggler.learning.registry.learner_sources`)."""
    stored = store.session().get("learner_sources")
    if stored == now:
        return
    stored = stored if isinstance(stored, dict) else {}
    changed = sorted(set(stored) | set(now or {}))
    spec = next(s for s in changed if stored.get(s) != (now or {}).get(s))
    before, after = stored.get(spec), (now or {}).get(spec)
    raise SessionMismatchError(
        f"store {store.path}: the learner's code has changed since the session practised "
        f"({spec.rpartition(':')[0]}: sha256 {(before or 'none')[:12]} then, "
        f"{(after or 'none')[:12]} now): restore that file, or practise a new session")


def _check_same_world(store: ExperienceStore, params: WorldParams) -> None:
    """Refuse to resume a session in a world whose parameters differ from the stored ones,
    naming the first few that differ (``cameras.latency_s 0.1 -> 0.05``): the hashes alone
    do not say what changed in a world file."""
    stored = store.session().get("world_params")
    now = json.loads(json.dumps(params.to_dict()))  # as stored: tuples become lists
    if not isinstance(stored, dict) or stored == now:
        return  # a malformed entry is stored_world's to report; same world: nothing to say
    changed = [f"{section}.{key} {json.dumps(values.get(key))} -> {json.dumps(value)}"
               for section, table in now.items() if isinstance(table, dict)
               for key, value in table.items()
               if isinstance(values := stored.get(section), dict) and values.get(key) != value]
    if not changed:
        return  # only the name or version differ: check_session names them
    more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
    raise SessionMismatchError(f"store {store.path} holds a session in another world: "
                               f"{', '.join(changed[:3])}{more}")


# ---------------------------------------------------------------------- evaluation
def stored_world(store: ExperienceStore) -> WorldParams:
    """The session's world, rebuilt from its stored parameters and checked against its hash."""
    session = store.session()
    stored = session["world_params"]
    if not isinstance(stored, dict):
        raise StoreError(f"store {store.path}: its world_params is {stored!r:.60}, not a "
                         "table of world sections (the file was changed by hand?)")
    params = apply_overrides(WorldParams(), stored, f"store {store.path}")
    if params.parameter_hash() != session["world_hash"]:
        raise StoreError(f"store {store.path}: its world parameters do not match their hash "
                         "(written by another juggler version?)")
    return params


def fitted_learner(store: ExperienceStore, hits: int | None = None, *,
                   advice: str | None = None) -> tuple[Learner, int]:
    """The session's learner, fitted on every record it learned from (with ``hits``, on the
    first ``hits`` of them: the learner after that much practice); and their number.

    Too few records for its fit (``TooFewRecordsError``), or a learner still not fitted after
    them (``is_fitted`` false: gp and lwr wait for ``min_records``, aiming at the target as no
    learning does), is a one-line ``StoreError`` that ends with ``advice``: by default, how
    to practise on.
    """
    records = store.learned_records()
    if hits is not None:
        records = records[:hits]
    try:
        learner = learner_from_description(store.session()["learner"])
    except LearnerSpecError as exc:  # its file moved, or the store was changed by hand
        raise StoreError(f"store {store.path}: its learner cannot be rebuilt: {exc}") from None
    check_same_sources(store, learner_sources(learner))
    advice = advice or ("Practise on with juggler practice --resume (the same --world, "
                        "--learner and --seed) and a larger --hits.")
    try:
        learner.fit(records)
    except TooFewRecordsError as exc:
        raise StoreError(f"store {store.path}: {exc} {advice}") from None
    check_fitted(learner, len(records), f"store {store.path}: ", advice)
    return learner, len(records)


def check_fitted(learner: Learner, records: int, where: str, advice: str) -> None:
    """Refuse a learner that its ``records`` left unfitted: its runs would be no learning's,
    under its name."""
    if not getattr(learner, "is_fitted", True):
        reason = getattr(learner, "unfitted_reason", None)  # optional: a user's may lack it
        raise StoreError(f"{where}learner {learner_spec(learner)!r} is not fitted on "
                         f"{records} learned hits" + (f" ({reason})" if reason else "")
                         + f": it would aim at the target on every hit, as no learning does. "
                         f"{advice}")


def evaluate(store_path: str | Path, *, runs: int, max_hits: int, seed: int,
             progress: Callable[[int], None] | None = None,
             executor: Executor | None = None,
             settings: Sequence[str] = ()) -> dict[str, Any]:
    """Fit the session's learner on its stored records and juggle ``runs`` runs with learning
    frozen; the ``juggle --json`` summary plus the store's identity, ``fitted_on_hits``, the
    session's ``practice_goal`` (fewer hits than it: the session was interrupted, or stopped
    at its ``--max-runs``: ``practice_stopped_at_max_runs``).

    ``settings`` (``"SECTION.KEY=VALUE"``, as ``--set``) change the store's world for the
    evaluation only: how the practised learner fares in a world changed after practice. The
    summary's world name records them.
    """
    runs = int_parameter("runs", runs, minimum=1)  # checked before the store is read
    max_hits = int_parameter("max_hits", max_hits, minimum=1)
    seed = seed_parameter("seed", seed)
    with ExperienceStore.open(store_path) as store:
        params = apply_settings(stored_world(store), settings)
        learner, fitted_on = fitted_learner(store)
        records = store.learned_records()
        session = store.session()
        digest = store.records_sha256()
        max_runs = session.get("max_runs")
        at_max_runs = max_runs is not None and len(store.runs()) >= max_runs
    results = juggle(params, lambda: copy.deepcopy(learner), runs=runs, max_hits=max_hits,
                     seed=seed, progress=progress, executor=executor)
    summary = summarize(params.name, seed, results)
    summary.update(world_version=params.version, world_hash=params.parameter_hash(),
                   store=str(store_path), learner=session["learner"],
                   fitted_on_hits=fitted_on, records_sha256=digest,
                   max_hits_per_run=max_hits, practice_goal=session.get("hits_goal"),
                   practice_stopped_at_max_runs=at_max_runs)
    chosen = state_variables(getattr(learner, "base", learner))
    if chosen is not None:
        summary["state_variables"] = chosen
    spot = sweet_spot_found(learner)
    if spot is not None:
        summary["sweet_spot"] = spot
    summary["stability"] = session_stability_found(learner, records)
    return summary


def session_stability_found(learner: Any, records: Sequence[HitRecord]) -> dict[str, Any] | None:
    """How the session's iteration converges (:mod:`juggler.learning.stability`): ``J =
    ∂result/∂aim`` estimated from its records (``jacobian``, m/m, from ``n_records`` on the
    paddle's face), the spectral radius ``rho`` of ``I - J G`` for its learner as fitted (None
    for a learner whose update is not an iteration with a gain ``G``, such as the batch
    regressions) and ``iterative``: the same ``rho`` for each iterative learner (constant,
    newton, rls) fitted to the same records with its default parameters. ``rho < 1``: the
    iteration converges, the error shrinking by that factor per update. Every ``rho`` is None
    where the records do not determine ``J`` (``determined``: their aims, the state's part
    taken out, weigh ``aim_information_m2`` against the prior's ``prior_weight_m2``; see
    :attr:`JacobianEstimate.determined`). None with no record on the face."""
    try:
        estimate = estimate_jacobian(records)
    except ValueError:  # no record on the paddle's face: nothing to estimate J from
        return None
    own = stability_report(learner, records, jacobian=estimate)
    others = session_stability(records, [make_learner(name) for name in ITERATIVE],
                               jacobian=estimate)
    return {"n_records": estimate.n_records, "jacobian": estimate.matrix.tolist(),
            "aim_spread_m": estimate.aim_spread_m.tolist(), "determined": estimate.determined,
            "aim_information_m2": estimate.aim_information_m2,
            "prior_weight_m2": estimate.prior_weight_m2,
            "rho": own.rho, "converges": own.converges,
            "iterative": {report.learner: report.rho for report in others}}


def sweet_spot_found(learner: Any) -> dict[str, Any] | None:
    """What a fitted ``sweetspot`` learner found: the landing target's shift in use
    (``shift_m``), the fitted peak (``centre_m``) and its standard error (``centre_se_m``),
    both None without a peak; None for other learners."""
    shift = getattr(learner, "shift_m_", None)
    if shift is None:
        return None
    centre = learner.centre_m_
    se = float(learner.centre_se_m_)
    return {"shift_m": [float(v) for v in shift],
            "centre_m": None if centre is None else [float(v) for v in centre],
            "centre_se_m": se if math.isfinite(se) else None}


def state_variables(learner: Any) -> dict[str, Any] | None:
    """The state variables a fitted regression learner (lwr, rls, gp; sweetspot's base) uses,
    and their leave-one-out error (``cv_error_m2``: mean squared error of the needed
    correction, summed over x, y, z, m²; None if the learner has not selected yet); None for
    a learner that does not choose its variables."""
    selected = getattr(learner, "selected_features_", None)
    if selected is None:
        return None
    error = float(getattr(learner, "cv_error_", float("nan")))
    return {"features": getattr(learner, "features", None), "selected": list(selected),
            "cv_error_m2": error if math.isfinite(error) else None}
