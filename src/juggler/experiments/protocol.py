"""The paper's whole protocol (sections 3-4) as one experiment: ``juggler reproduce``.

1. Bounce variability: the drop test (the learning criterion is one standard deviation).
2. First hit: target (0, 0, 1.0), constant correction (equations 4-6), 5 drops averaged per
   iteration, until every error component is below the bounce variability.
3. Second hit: from the first hit's learned aim; single trials until the criterion is met,
   then 3-trial averages until it is met again (averages also after 8 single trials that did
   not meet it: one trial is as noisy as the bounce).
4. Juggling with the learned aims (first-hit aim for hit 1, second-hit aim for the rest).
5. State-based polynomial Δaim(x, y) fitted to those hits from each run's second on (the
   first hit keeps its own learned aim: the 1.5 m drop is another state, section 3.2), by
   default to those with the ball wholly on the paddle's face (``ProtocolConfig.
   state_fit_hits``: a departure from the paper, which fitted all of them; lab1989 was
   calibrated with this default); juggling with it.
Plus the no-learning baseline. Every number the robot learns from is its own measurement;
ground truth only referees (a run ends at the first miss) and is reported beside.

Seeds: ``SeedSequence(seed)`` has one child per stage (drop test, first hit, second hit, and
one per juggling condition); a learning stage draws one grandchild per trial, as many as its
trials need, and a juggling condition one per run.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING, Any

import numpy as np

import juggler
from juggler import geometry
from juggler.experiments import paper
from juggler.experiments.drop import drop_test
from juggler.experiments.parallel import Executor, juggling_run
from juggler.experiments.results import (
    Faults,
    HitResult,
    RunLengthStats,
    RunResult,
    Vec3,
    counted,
    interval_text,
    no_resampled_interval_text,
    ratio_confidence_interval,
    run_length_stats,
    vec,
)
from juggler.learning import (
    ByHitIndex,
    ConstantCorrectionLearner,
    ErrorMap,
    HitRecord,
    HitState,
    Learner,
    NoLearner,
    PolynomialStateLearner,
    mean_error_map,
)
from juggler.learning.stability import session_rho
from juggler.robot.config import RobotConfig
from juggler.task import COMPONENTS, TARGET
from juggler.validation import int_parameter, seed_parameter
from juggler.world.params import WorldParams, world_argument

if TYPE_CHECKING:  # beyond imports the compare and curve machinery, which needs none of this
    from juggler.experiments.beyond import BeyondPaper

CONDITIONS: tuple[str, ...] = tuple(paper.JUGGLING)
"""The juggling conditions, the paper's, in its order: no learning, the learned constant first-
and second-hit aims, the state-based polynomial."""

MIN_DROPS_FOR_SIGMA = 2
"""Drops that must come down on the paddle for a standard deviation to exist."""

VOID_TRIALS_PER_TRIAL = 3
"""A learning iteration gives up after this many void trials (the robot saw no result of the
hit, or the first hit missed before the second) per trial it needs: a world where most trials
are void cannot be learned this way, and the protocol says so instead of drawing forever."""

RATIO_STREAM = 0x7A710
"""The ratio checks' bootstrap draws from the child ``spawn_key=(RATIO_STREAM,)`` of the
run's seed: apart from the runs' streams and the means' intervals."""


class ProtocolError(RuntimeError):
    """The protocol cannot go on in this world (one line, naming the stage and why)."""


SECOND_HIT_SINGLE_MAX_ITERATIONS = 8
"""``ProtocolConfig.second_hit_single_max_iterations``'s default (the report names it)."""

STATE_MODEL_UNFITTED = ("the constant-correction runs gave fewer practice hits than the "
                        "state-based polynomial's 6 coefficients, so it was not fitted and its "
                        "condition not run (raise --runs or --max-hits)")
"""``results.json``'s ``state_model_unfitted``, beside a ``state_model`` of null."""

STATE_FIT_HITS = ("face", "all")
"""``ProtocolConfig.state_fit_hits``: which practice hits the state-based polynomial is fitted
to. The paper fitted "the 160 juggling hits from all the runs". lab1989's paddle has a dead
rim, and a hit predicted over it (the ball not wholly on the face) often lands a metre off:
the robot's flat-paddle models do not cover it, so by default those hits are left out, as
the world was calibrated (the report counts them). ``"all"`` fits every measured hit, the
paper's text read literally. On lab1989, seeds 0-4, that moves the state-based means from
81.10, 81.05, 63.05, 82.55, 60.95 to 80.95, 65.35, 20.95, 38.45, 18.95 (the paper: 21) and
the fits' R² of y and z from 0.72-0.81 and 0.96-0.98 to 0.11-0.45 and 0.56-0.92 (the
paper: 0.60, 0.76); each seed passes the same checks either way."""


@dataclass(frozen=True)
class ProtocolConfig:
    """Sizes of the protocol's steps (the paper's where it gives them); checked when built."""

    drops: int = 200
    first_hit_trials: int = 5
    first_hit_max_iterations: int = 8
    second_hit_single_until_met: bool = True
    # Single trials are as noisy as the bounce itself: after this many without meeting the
    # criterion, average ``second_hit_averaged_trials`` trials per iteration anyway.
    second_hit_single_max_iterations: int = SECOND_HIT_SINGLE_MAX_ITERATIONS
    second_hit_averaged_trials: int = 3
    second_hit_max_iterations: int = 20
    # Trials of the second hit at the first hit's learned aim, averaged, for the check that
    # the aim does not transfer: its error must exceed σ and t SE of these trials. With 5,
    # seed 1's z error stood 2.3 SE out (t_4 = 2.78); with 10, 3.0-5.5 SE on seeds 0-4.
    transfer_trials: int = 10
    juggling_runs: int = 20
    max_hits: int = 100
    # The learner of the first- and second-hit stages: the paper's constant correction
    # (equations 4-6), or the sensitivity-scaled Newton correction (juggler.learning.newton).
    first_hit_learner: str = "constant"
    # The practice hits the state-based polynomial is fitted to (and Figure 5's maps drawn
    # from): "face", those whose predicted contact has the whole ball on the paddle's face,
    # as lab1989 was calibrated; or "all", every measured one, as the paper's text reads
    # (STATE_FIT_HITS).
    state_fit_hits: str = "face"

    def __post_init__(self) -> None:
        minimum = {"drops": 2}
        choices = {"first_hit_learner": STAGE_LEARNERS, "state_fit_hits": STATE_FIT_HITS}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in choices:
                if value not in choices[f.name]:
                    raise ValueError(f"The {f.name!r} parameter must be one of "
                                     f"{', '.join(choices[f.name])}. Got {value!r}.")
            elif f.type in ("bool", bool):
                if not isinstance(value, bool):
                    raise ValueError(f"The {f.name!r} parameter must be a bool. Got {value!r}.")
            else:
                int_parameter(f.name, value, minimum=minimum.get(f.name, 1))


# -------------------------------------------------------------------------------- results
@dataclass(frozen=True)
class BounceVariability:
    """The drop test from ``height_m`` above the paddle: std of the next landing x, y and of
    the bounce apex (m)."""

    drops: int
    landing_std_m: tuple[float, float]
    apex_std_m: float
    height_m: float
    lost_drops: int = 0
    """Drops whose bounce left the paddle: left out of the σ."""

    @property
    def sigma_m(self) -> np.ndarray:
        """The learning criterion (σx, σy, σz) (m)."""
        return np.array([*self.landing_std_m, self.apex_std_m])


@dataclass(frozen=True)
class LearningIteration:
    """One iteration of constant-correction learning: the aim used, the mean measured result
    of its trials and the error ``result - target`` (m); for the transfer trials also the
    error's standard error, the trials' standard deviation over sqrt(trials) (m)."""

    aim: Vec3
    result: Vec3
    error: Vec3
    trials: int
    error_se: Vec3 | None = None


@dataclass(frozen=True)
class LearningStage:
    """A learning stage (first or second hit): its iterations and the aim it learned."""

    iterations: tuple[LearningIteration, ...]
    learned_aim: Vec3
    converged: bool
    learner: str = "constant"
    rho: float | None = None
    """``ρ(I - J G)`` of the stage's update as it ended, ``J`` estimated from all its trials
    (:mod:`juggler.learning.stability`): the factor the error shrinks by per iteration;
    None if the trials do not determine ``J`` (the trials of an iteration share one aim, so
    a stage of three iterations varies it along two directions at most) or none met the
    paddle's face."""

    def to_dict(self) -> dict[str, Any]:
        return {"iterations": [asdict(it) for it in self.iterations],
                "learned_aim": list(self.learned_aim), "converged": self.converged,
                "learner": self.learner, "rho": self.rho}


@dataclass(frozen=True)
class StateModel:
    """The fitted state-based polynomial (see ``PolynomialStateLearner.describe``)."""

    terms: tuple[str, ...]
    coefficients: dict[str, tuple[float, ...]]
    r2: dict[str, float]
    n_samples: int
    rim_hits_excluded: int
    fitted_hits: str = "face"  # ProtocolConfig.state_fit_hits

    def to_dict(self) -> dict[str, Any]:
        return {"terms": list(self.terms),
                "coefficients": {c: list(v) for c, v in self.coefficients.items()},
                "r2": dict(self.r2), "n_samples": self.n_samples,
                "rim_hits_excluded": self.rim_hits_excluded, "fitted_hits": self.fitted_hits}


@dataclass(frozen=True)
class ErrorMaps:
    """The paper's Figure 5: mean error per paddle cell before learning (the constant runs)
    and after (the state-based runs); None where there were no hits to map."""

    before: ErrorMap | None
    after: ErrorMap | None
    edges_m: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        def cells(m: ErrorMap | None) -> dict[str, Any]:
            if m is None:
                return {}
            out: dict[str, Any] = {c: [[None if np.isnan(v) else float(v) for v in row]
                                       for row in m.mean[..., k]]
                                   for k, c in enumerate(COMPONENTS)}
            out["count"] = m.count.astype(int).tolist()
            return out

        return {"before": cells(self.before), "after": cells(self.after),
                "edges_m": list(self.edges_m)}


@dataclass(frozen=True)
class Check:
    """One of the paper's observations restated as a check on this run."""

    name: str
    target: str
    measured: str
    passed: bool


@dataclass(frozen=True)
class SeedSummary:
    """One protocol run in a row of the other-seeds table; ``juggling`` holds the run-length
    statistics of each condition that was run."""

    seed: int
    first_hit_error: Vec3
    first_hit_iterations: int
    juggling: dict[str, RunLengthStats]
    state_r2: tuple[float, float, float] | None
    checks_passed: int
    checks: int
    failed_checks: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """The row of ``results.json``'s ``other_seeds``: the means (``<condition>_mean``,
        None for a condition not run), and under ``juggling`` each condition's run-length
        statistics in full (its CI, median and capped runs, as the report's table gives)."""
        return {"seed": self.seed, "first_hit_error": list(self.first_hit_error),
                "first_hit_iterations": self.first_hit_iterations,
                **{f"{c}_mean": self.juggling[c].mean if c in self.juggling else None
                   for c in CONDITIONS},
                "juggling": {c: stats.to_dict() for c, stats in self.juggling.items()},
                "state_r2": None if self.state_r2 is None else list(self.state_r2),
                "checks_passed": self.checks_passed, "checks": self.checks,
                "failed_checks": list(self.failed_checks)}


@dataclass(frozen=True)
class ProtocolHit:
    """One hit the protocol made, with what it served: ``condition`` is a juggling condition,
    or ``first_hit`` / ``second_hit`` for a learning stage, where ``run`` is the iteration."""

    condition: str
    run: int
    hit: HitResult

    def row(self) -> dict[str, Any]:
        """One line of ``hits.csv``: condition, run, then the hit's own row."""
        return {"condition": self.condition, "run": self.run, **self.hit.row()}


@dataclass(frozen=True)
class ProtocolResults:
    """Everything one run of the protocol measured; ``to_dict`` is ``results.json``."""

    world: str
    world_version: int
    world_hash: str
    seed: int
    juggler_version: str
    target: Vec3
    bounce_variability: BounceVariability
    first_hit: LearningStage
    second_hit: LearningStage
    state_model: StateModel | None
    juggling: dict[str, RunLengthStats]
    error_maps: ErrorMaps
    elapsed_s: float
    checks: tuple[Check, ...]
    transfer: LearningIteration | None = None
    """The second hit at the first hit's learned aim, ``ProtocolConfig.transfer_trials``
    trials averaged (:meth:`Protocol.transfer`); None in results made without it."""
    other_seeds: tuple[SeedSummary, ...] = field(default=())
    faults: dict[str, Faults] = field(default_factory=dict)
    """Per juggling condition, the faults its runs saw."""
    beyond: BeyondPaper | None = None
    """``juggler reproduce --beyond``: this project's learners on the same world and seed."""
    software: dict[str, str] = field(default_factory=dict)
    """The versions the numbers were made with (``juggler.software_versions``)."""
    # Every hit, in the order made: ``hits.csv``, not ``results.json``.
    hits: tuple[ProtocolHit, ...] = field(default=(), repr=False)

    @property
    def sigma_m(self) -> np.ndarray:
        return self.bounce_variability.sigma_m

    def summary(self) -> SeedSummary:
        """This run as a row of the other-seeds table."""
        model = self.state_model
        return SeedSummary(
            seed=self.seed, first_hit_error=self.first_hit.iterations[0].error,
            first_hit_iterations=len(self.first_hit.iterations), juggling=dict(self.juggling),
            state_r2=None if model is None else tuple(model.r2[c] for c in COMPONENTS),
            checks_passed=sum(c.passed for c in self.checks), checks=len(self.checks),
            failed_checks=tuple(c.name for c in self.checks if not c.passed))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "world": self.world, "world_version": self.world_version,
            "world_hash": self.world_hash, "seed": self.seed,
            "juggler_version": self.juggler_version, "software": dict(self.software),
            "target": list(self.target),
            "bounce_variability": {"drops": self.bounce_variability.drops,
                                   "landing_std_m": list(self.bounce_variability.landing_std_m),
                                   "apex_std_m": self.bounce_variability.apex_std_m,
                                   "lost_drops": self.bounce_variability.lost_drops},
            "first_hit": self.first_hit.to_dict(),
            "second_hit": self.second_hit.to_dict(),
            "transfer": None if self.transfer is None else asdict(self.transfer),
            "state_model": None if self.state_model is None else self.state_model.to_dict(),
            "juggling": {c: s.to_dict() for c, s in self.juggling.items()},
            "error_maps": self.error_maps.to_dict(),
            "elapsed_s": self.elapsed_s,
            "checks": [asdict(c) for c in self.checks],
        }
        if self.state_model is None:  # say why, as the table does (absent when fitted)
            out["state_model_unfitted"] = STATE_MODEL_UNFITTED
        if self.faults:
            out["faults"] = {c: f.to_dict() for c, f in self.faults.items()}
        if self.other_seeds:
            out["other_seeds"] = [s.to_dict() for s in self.other_seeds]
        if self.beyond is not None:
            out["beyond"] = self.beyond.to_dict()
        return out


# -------------------------------------------------------------------------------- protocol
Progress = Callable[[str, int, int], None]
"""``progress(stage, done, total)``; a stage that ends early reports ``done == total``."""


def _noop(stage: str, done: int, total: int) -> None:
    return None


def _fixed(correction: np.ndarray) -> ConstantCorrectionLearner:
    """A constant-correction learner frozen at a learned correction (never updated)."""
    return ConstantCorrectionLearner(initial_correction=tuple(float(c) for c in correction))


def _children(seq: np.random.SeedSequence) -> Iterator[np.random.SeedSequence]:
    """The children of ``seq`` one at a time, as many as asked for (the same as ``spawn``)."""
    while True:
        yield seq.spawn(1)[0]


class _HandedOn:
    """What one stage of the protocol (``made_by``) finds and a later one needs: set by that
    stage; read before it has run, it raises naming it."""

    def __init__(self, made_by: str) -> None:
        self.made_by = made_by

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, protocol: Protocol | None, owner: type | None = None) -> Any:
        if protocol is None:
            return self
        if self.name not in protocol._learned:
            raise RuntimeError(
                f"Protocol: this stage needs {self.name}, which {self.made_by}() finds: call "
                f"the stages in order (bounce_variability, first_hit, second_hit, transfer, "
                f"juggling), as run() does")
        return protocol._learned[self.name]

    def __set__(self, protocol: Protocol, value: np.ndarray) -> None:
        protocol._learned[self.name] = value


class Protocol:
    """Runs the protocol on one world and seed; every stage draws from its own spawned seed."""

    def __init__(self, params: WorldParams | str, *, seed: int = 0,
                 config: ProtocolConfig | None = None,
                 progress: Progress | None = None,
                 executor: Executor | None = None) -> None:
        self.params = world_argument(params)
        self.seed = seed_parameter("seed", seed, sequence=False)  # results.json records it
        self.config = config or ProtocolConfig()
        self.progress = progress or _noop
        # Runs go to the executor's workers; the learning stages stay in order (each
        # iteration's aim needs the last one's result), only an iteration's trials spread.
        self.executor = executor or Executor()
        (self._drop_seed, self._first_seed, self._second_seed,
         *self._juggle_seeds) = np.random.SeedSequence(seed).spawn(3 + len(CONDITIONS))
        # The next child, added later: the children above stay as they were.
        self._transfer_seed = np.random.SeedSequence(seed, spawn_key=(3 + len(CONDITIONS),))
        self._hits: list[ProtocolHit] = []
        self._faults: dict[str, Faults] = {}
        self._learned: dict[str, np.ndarray] = {}  # what the stages so far have found

    # ------------------------------------------------------------------ what stages hand on
    sigma = _HandedOn("bounce_variability")  # σ (x, y, z) of the bounce, m: the criterion
    first_correction = _HandedOn("first_hit")  # the first hit's learned correction Δaim, m
    second_correction = _HandedOn("second_hit")  # the second hit's learned Δaim, m

    # ------------------------------------------------------------------ stages
    def bounce_variability(self) -> BounceVariability:
        cfg = self.config
        result = drop_test(self.params, drops=cfg.drops,
                           seed=int(self._drop_seed.generate_state(1)[0]),
                           progress=lambda n: self.progress("drop test", n, cfg.drops),
                           executor=self.executor)
        summary = result.summary()
        if cfg.drops - result.lost_drops < MIN_DROPS_FOR_SIGMA:
            raise ProtocolError(
                f"drop test: {result.lost_drops} of {cfg.drops} drops bounced off the paddle; "
                f"the bounce variability needs at least {MIN_DROPS_FOR_SIGMA} that come down "
                "on it (this world's paddle or ball sends the ball away)")
        bounce = BounceVariability(drops=cfg.drops,
                                   landing_std_m=tuple(summary["landing_std_m"]),
                                   apex_std_m=summary["apex_std_m"],
                                   height_m=summary["height_m"],
                                   lost_drops=result.lost_drops)
        self.sigma = bounce.sigma_m
        return bounce

    def _iteration_records(self, stage: str, iteration: int, trials: int,
                           seeds: Iterator[np.random.SeedSequence], make_policy,
                           hit: int) -> list[HitRecord]:
        """``trials`` records of hit ``hit`` (1 or 2), skipping void trials.

        The trials run side by side, as many at a time as records are still needed, so the
        seeds used are the same as one trial at a time would use: up to the last record.
        """
        records: list[HitRecord] = []
        budget = trials * (1 + VOID_TRIALS_PER_TRIAL)
        attempts = 0
        while len(records) < trials:
            batch = min(trials - len(records), budget - attempts)
            if batch == 0:
                raise ProtocolError(
                    f"{stage}, iteration {iteration + 1}: {attempts - len(records)} of "
                    f"{attempts} trials were void (no measured result of hit {hit}); "
                    f"giving up after {VOID_TRIALS_PER_TRIAL} void trials per trial needed")
            tasks = [(self.params, make_policy(), next(seeds), hit) for _ in range(batch)]
            attempts += batch
            for run in self.executor.map(juggling_run, tasks):
                record = run.rows[hit - 1].record() if len(run.rows) >= hit else None
                if record is None:
                    continue  # not executed, missed before it, or its result unseen: void
                records.append(record)
                self._keep_hits(stage.replace(" ", "_"), iteration, run)
        return records

    def first_hit(self) -> LearningStage:
        """Constant correction of the first hit, ``first_hit_trials`` drops per iteration."""
        cfg = self.config
        sigma = self.sigma  # before any trial: the bounce variability must be known
        k = cfg.first_hit_trials
        learner = _stage_learner(cfg.first_hit_learner, trials=k)
        seeds = _children(self._first_seed)
        iterations: list[LearningIteration] = []
        trials: list[HitRecord] = []
        for it in range(cfg.first_hit_max_iterations):
            aim = learner.propose_aim(TARGET, _nominal_state(1))
            correction = learner.correction_.copy()
            records = self._iteration_records("first hit", it, k, seeds,
                                              lambda c=correction: _fixed(c), hit=1)
            trials += records
            error = _learn_iteration(learner, aim, records, iterations)
            self.progress("first hit", it + 1, cfg.first_hit_max_iterations)
            if np.all(np.abs(error) < sigma):
                break
        self.progress("first hit", len(iterations), len(iterations))
        stage = dataclasses.replace(_stage(iterations, sigma),
                                    learner=cfg.first_hit_learner,
                                    rho=session_rho(learner, trials, state=_nominal_state(1)))
        # The learned aim is the one that met the criterion (the last one tried).
        self.first_correction = np.asarray(TARGET) - np.asarray(stage.learned_aim)
        return stage

    def second_hit(self) -> LearningStage:
        """Constant correction of the second hit, from the first hit's learned aim."""
        cfg = self.config
        sigma = self.sigma  # before any trial: the bounce variability must be known
        learner = _stage_learner(cfg.first_hit_learner, trials=1,
                                 initial=tuple(float(c) for c in self.first_correction))
        seeds = _children(self._second_seed)
        iterations: list[LearningIteration] = []
        trials: list[HitRecord] = []
        met_single = False
        for it in range(cfg.second_hit_max_iterations):
            averaging = met_single or it >= cfg.second_hit_single_max_iterations
            k = cfg.second_hit_averaged_trials if averaging else 1
            learner.set_trials_per_iteration(k)
            aim = learner.propose_aim(TARGET, _nominal_state(2))
            correction = learner.correction_.copy()

            def policy(c=correction) -> ByHitIndex:
                return ByHitIndex(first=_fixed(self.first_correction), rest=_fixed(c))

            records = self._iteration_records("second hit", it, k, seeds, policy, hit=2)
            trials += records
            error = _learn_iteration(learner, aim, records, iterations)
            self.progress("second hit", it + 1, cfg.second_hit_max_iterations)
            if np.all(np.abs(error) < sigma):
                if averaging or not cfg.second_hit_single_until_met:
                    break
                met_single = True
        self.progress("second hit", len(iterations), len(iterations))
        stage = dataclasses.replace(_stage(iterations, sigma),
                                    learner=cfg.first_hit_learner,
                                    rho=session_rho(learner, trials, state=_nominal_state(2)))
        self.second_correction = np.asarray(TARGET) - np.asarray(stage.learned_aim)
        return stage

    def transfer(self) -> LearningIteration:
        """The second hit at the first hit's learned aim, ``transfer_trials`` trials of their
        own seeds averaged: how far the first hit's correction misses the second hit (the
        paper's section 3.2 reports the second hit's first, single, trial)."""
        k = self.config.transfer_trials
        first = self.first_correction

        def policy() -> ByHitIndex:
            return ByHitIndex(first=_fixed(first), rest=_fixed(first))

        records = self._iteration_records("transfer", 0, k, _children(self._transfer_seed),
                                          policy, hit=2)
        self.progress("transfer", 1, 1)
        results = np.array([r.result for r in records])
        mean = results.mean(axis=0)
        se = results.std(axis=0, ddof=1) / np.sqrt(len(results)) if len(results) > 1 else None
        aim = np.asarray(TARGET) - first
        return LearningIteration(aim=tuple(aim.tolist()), result=tuple(mean.tolist()),
                                 error=tuple((mean - np.asarray(TARGET)).tolist()), trials=k,
                                 error_se=None if se is None else tuple(se.tolist()))

    def juggling(self, condition: str, make_policy: Callable[[], Learner]) -> list[RunResult]:
        cfg = self.config
        seeds = self._juggle_seeds[CONDITIONS.index(condition)].spawn(cfg.juggling_runs)
        tasks = [(self.params, make_policy(), child, cfg.max_hits) for child in seeds]
        runs = self.executor.map(
            juggling_run, tasks,
            lambda n: self.progress(f"juggling: {paper.CONDITION_LABELS[condition]}", n,
                                    cfg.juggling_runs))
        for i, run in enumerate(runs):
            self._keep_hits(condition, i, run)
        self._faults[condition] = sum((run.faults for run in runs), Faults())
        return runs

    def _stats(self, condition: str, runs: list[RunResult]) -> RunLengthStats:
        return run_length_stats([r.hits for r in runs], max_hits=self.config.max_hits,
                                seed=self._juggle_seeds[CONDITIONS.index(condition)])

    # ------------------------------------------------------------------ the whole
    def run(self) -> ProtocolResults:
        started = time.perf_counter()
        bounce = self.bounce_variability()
        first = self.first_hit()
        second = self.second_hit()
        transfer = self.transfer()
        juggling: dict[str, RunLengthStats] = {}
        juggling["none"] = self._stats("none", self.juggling("none", NoLearner))
        constant_runs = self.juggling(
            "constant", lambda: ByHitIndex(first=_fixed(self.first_correction),
                                           rest=_fixed(self.second_correction)))
        juggling["constant"] = self._stats("constant", constant_runs)
        practice = _records(constant_runs, from_hit=2)
        fitted_hits = _on_paddle_face if self.config.state_fit_hits == "face" else list
        records = fitted_hits(practice)
        state_model = PolynomialStateLearner()
        after = None
        model = None
        if len(records) >= state_model.min_records:
            state_model.fit(records)
            described = state_model.describe()
            model = StateModel(terms=tuple(described["terms"]),
                               coefficients={c: tuple(v) for c, v in
                                             described["coefficients"].items()},
                               r2=described["r2"], n_samples=described["n_samples"],
                               rim_hits_excluded=len(practice) - len(records),
                               fitted_hits=self.config.state_fit_hits)
            state_runs = self.juggling(
                "state_based", lambda: ByHitIndex(first=_fixed(self.first_correction),
                                                  rest=_refit(state_model, records)))
            juggling["state_based"] = self._stats("state_based", state_runs)
            mapped = fitted_hits(_records(state_runs, from_hit=2))
            after = mean_error_map(mapped) if mapped else None
        # else: too few practice hits to fit 6 coefficients: the condition cannot be run.
        before = mean_error_map(records) if records else None
        maps = ErrorMaps(before=before, after=after,
                         edges_m=tuple(float(e) for e in mean_error_map([]).edges_m))
        params = self.params
        return ProtocolResults(
            world=params.name, world_version=params.version,
            world_hash=params.parameter_hash(), seed=self.seed,
            juggler_version=juggler.__version__, software=juggler.software_versions(),
            target=TARGET,
            bounce_variability=bounce, first_hit=first, second_hit=second,
            state_model=model, juggling=juggling, error_maps=maps,
            elapsed_s=time.perf_counter() - started,
            checks=checks(first=first, second=second, juggling=juggling, sigma=self.sigma,
                          seed=self.seed, transfer=transfer, state_model=model),
            transfer=transfer,
            hits=tuple(self._hits), faults=dict(self._faults))

    def _keep_hits(self, condition: str, run: int, result: RunResult) -> None:
        self._hits.extend(ProtocolHit(condition=condition, run=run, hit=row)
                         for row in result.rows)


STAGE_LEARNERS = ("constant", "newton")
"""Learners the first- and second-hit stages can use: one correction for the stage's hit."""


def _stage_learner(name: str, *, trials: int, initial: tuple[float, ...] | None = None):
    """The stage's learner: one correction (for the stage's hit), ``trials`` per iteration."""
    if name == "newton":
        from juggler.learning.newton import NewtonCorrectionLearner

        # The identified chain: its J answers with the restitution the robot measured on
        # the stage's own trials (lab1989's 0.80 ball against the model's 0.72; with the plain
        # model J a full step overshoots the apex by ~15 %, more than the 9 mm criterion).
        # The chain flies the ball with the nominal ball's air drag: without it, the chain
        # identified at the first aim leaves the next apex ~4 mm high (juggler.learning.newton).
        return NewtonCorrectionLearner(trials_per_iteration=trials, per_hit_index=False,
                                       initial_correction=initial, jacobian="identified",
                                       drag_per_m=geometry.BALL_DRAG_PER_M)
    return ConstantCorrectionLearner(trials_per_iteration=trials, initial_correction=initial)


def _learn_iteration(learner: ConstantCorrectionLearner, aim: np.ndarray,
                     records: list[HitRecord],
                     iterations: list[LearningIteration]) -> np.ndarray:
    """Update the learner from one iteration's trials; log the iteration; return its error."""
    for record in records:
        learner.update(record)
    mean = np.mean([r.result for r in records], axis=0)
    error = mean - np.asarray(TARGET)
    iterations.append(LearningIteration(aim=tuple(aim.tolist()), result=tuple(mean.tolist()),
                                        error=tuple(error.tolist()), trials=len(records)))
    return error


def _stage(iterations: list[LearningIteration], sigma: np.ndarray) -> LearningStage:
    converged = bool(np.all(np.abs(np.asarray(iterations[-1].error)) < sigma))
    return LearningStage(iterations=tuple(iterations), learned_aim=iterations[-1].aim,
                         converged=converged)


def _nominal_state(hit_index: int) -> HitState:
    """A state for learners that ignore it (the constant correction): hit ``hit_index``."""
    return HitState(hit_index=hit_index, contact_xy_m=(0.0, 0.0),
                    incoming_velocity_mps=(0.0, 0.0, -5.0))


def _refit(model: PolynomialStateLearner, records: list[HitRecord]) -> PolynomialStateLearner:
    """A fresh copy of the fitted state model for one run (fixed during the run)."""
    return PolynomialStateLearner(min_records=model.min_records).fit(records)


def _records(runs: list[RunResult], *, from_hit: int) -> list[HitRecord]:
    """The robot's records of executed hits from ``from_hit`` on."""
    return [record for run in runs for record in run.records(from_hit=from_hit)]


def _on_paddle_face(records: list[HitRecord]) -> list[HitRecord]:
    """The records whose predicted contact has the whole ball on the paddle's face (rim hits
    are not practice: see :meth:`HitState.on_paddle_face`)."""
    cfg = RobotConfig()
    return [r for r in records
            if r.state.on_paddle_face(cfg.paddle_half_size_m, cfg.ball_radius_m)]


def ratio_text(juggling: Mapping[str, RunLengthStats], top: str, bottom: str, *,
               seed: int | np.random.SeedSequence) -> str:
    """The ratio of condition ``top``'s mean hits per run to ``bottom``'s, with its 95 %
    bootstrap interval (:func:`ratio_confidence_interval`, drawn from the child RATIO_STREAM
    of ``seed``: the same interval wherever the ratio is given) and, when ``top`` has capped
    runs, that it is a lower bound (an upper bound when only ``bottom`` has them, neither
    when both do): ``9.85x (95 % CI 6.89-13.64); 11 of 20 ...``."""
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    ratio_seed = np.random.SeedSequence(seq.entropy, spawn_key=(*seq.spawn_key, RATIO_STREAM))
    a, b = juggling.get(top), juggling.get(bottom)
    mean_a = 0.0 if a is None else a.mean
    if b.mean == 0.0:  # no ratio to give: any mean above is "at least 2x" of it
        return f"no ratio: {bottom.replace('_', '-')} kept no ball up (mean 0)"
    text = f"{mean_a / b.mean:.2f}x"
    if a is None:
        return text
    interval = ratio_confidence_interval(a.hits, b.hits, seed=ratio_seed)
    if interval is None:
        text += no_resampled_interval_text(interval, min(a.runs, b.runs))
    else:
        low, high = interval
        text += (f" (95 % CI {low:.2f}-{high:.2f})" if low < high
                 else " (no CI: every run of each the same length)")
    # A capped mean is a lower bound: over an uncapped one, so is the ratio; under it, the
    # ratio is an upper bound; capped on both sides, neither.
    capped = [f"{s.capped_runs} of {counted(s.runs, name.replace('_', '-') + ' run')} capped"
              for s, name in ((a, top), (b, bottom)) if s.capped_runs]
    if capped:
        bound = ("a lower bound" if not b.capped_runs else "an upper bound" if not a.capped_runs
                 else "neither a lower nor an upper bound")
        text += f"; {' and '.join(capped)}: {bound}"
    return text


def checks(*, first: LearningStage, second: LearningStage,
           juggling: dict[str, RunLengthStats], sigma: np.ndarray,
           seed: int | np.random.SeedSequence = 0,
           transfer: LearningIteration | None = None,
           state_model: StateModel | None = None) -> tuple[Check, ...]:
    """The paper's observations (docs/DESIGN.md, section 4) restated as checks on this run: the
    same signs, orderings and rough ratios, not the paper's digits.

    A check passes on the point values (means, their ratios); what it reports carries each
    mean's 95 % interval and capped runs, and each ratio's 95 % bootstrap interval
    (:func:`ratio_confidence_interval`, drawn from the child RATIO_STREAM of ``seed``), so a
    pass near its bound can be read as such. ``transfer`` is the first hit's aim tried on
    the second hit (:meth:`Protocol.transfer`); without it, the second hit's first iteration.
    ``state_model`` is the fitted polynomial, whose y slope the last check reads (a check of
    the paper's section 4: a ball hit forward of the centre was sent too far back).
    """
    out = []

    def mean_of(condition: str) -> str:
        stats = juggling.get(condition)
        if stats is None:
            return "not run"
        # interval_text's words, the capped runs then inside its parenthesis
        ci = interval_text(stats.ci95, stats.runs)[:-1]
        capped = f"; {stats.capped_runs} of {stats.runs} capped" if stats.capped_runs else ""
        return f"{stats.mean:.2f}{ci}{capped})"

    def ratio_of(top: str, bottom: str) -> str:
        return ratio_text(juggling, top, bottom, seed=seed)

    def add(name: str, target: str, measured: str, passed: bool) -> None:
        out.append(Check(name=name, target=target, measured=measured, passed=bool(passed)))

    e0 = np.asarray(first.iterations[0].error)
    signs = np.sign(paper.FIRST_HIT_ROWS[0].error)
    add("first-hit error has the paper's signs",
        f"{''.join('+' if v > 0 else '−' for v in signs)} (the paper: "
        f"{vec(paper.FIRST_HIT_ROWS[0].error, 2)} m)", f"{vec(e0)} m",
        bool(np.all(np.sign(e0) == signs)))
    n_first = len(first.iterations)
    add("first hit converges", "<= 6 iterations", f"{n_first} iterations "
        f"({'converged' if first.converged else 'not converged'})",
        first.converged and n_first <= 6)
    learned = np.asarray(first.learned_aim) - np.asarray(TARGET)
    add("learned first-hit aim opposes the initial error", "sign(aim - target) = -sign(error)",
        f"error {vec(e0)} m, aim - target {vec(learned)} m",
        bool(np.all(np.sign(learned) == -np.sign(e0))))
    tried = transfer if transfer is not None else second.iterations[0]
    e_second = np.asarray(tried.error)
    # Against σ alone this could not fail: the second hit's trials scatter far more than the
    # drop's σ_z, so even the second hit's own learned aim "missed" (12 of 12 times). Where
    # the trials' spread is known, the error must also stand out of it: |e| > t_{k-1} SE
    # (results made before it was kept judge against σ alone).
    bound = np.zeros(3)
    if tried.error_se is not None:
        from scipy.stats import t

        bound = float(t.ppf(0.975, tried.trials - 1)) * np.asarray(tried.error_se)
    judged = "" if tried.error_se is None else " and > t SE of its trials"
    add("first-hit aim does not transfer to the second hit",
        f"its error on the second hit > σ{judged} on some axis",
        f"{vec(e_second)} m ({counted(tried.trials, 'trial')} averaged) against σ "
        f"{vec(sigma)} m" + ("" if tried.error_se is None else f" and t SE {vec(bound)} m"),
        bool(np.any((np.abs(e_second) > sigma) & (np.abs(e_second) > bound))))
    none, const = juggling["none"].mean, juggling["constant"].mean
    # Not run (too few practice hits to fit): counts as no hits, so the checks fail.
    state = juggling["state_based"].mean if "state_based" in juggling else 0.0
    add("ordering of mean hits", "none < constant < state-based",
        " < ".join(mean_of(c) for c in ("none", "constant", "state_based"))
        + " (means, 95 % CI)", none < const < state)
    # A ratio of two zero means is no improvement: a condition with no hits never passes.
    add("constant at least 2x none", ">= 2x", ratio_of("constant", "none"),
        const > 0.0 and const >= 2 * none)
    add("state-based at least 2x constant", ">= 2x", ratio_of("state_based", "constant"),
        state > 0.0 and state >= 2 * const)
    stats = juggling.get("state_based")
    detail = "" if stats is None else (
        interval_text(stats.ci95, stats.runs, prefix="95 % CI ")
        + f", {stats.capped_runs} of {counted(stats.runs, 'run')} capped at {stats.max_hits}"
        + (": a lower bound" if stats.capped_runs else ""))
    add("state-based mean hits", ">= 15", f"{state:.2f}{detail}", state >= 15)
    # Errors that depend on where the ball is hit: Δaim_y's coefficient of y, the y error's
    # slope at the paddle's centre, under the constant correction.
    paper_slope = paper.STATE_MODEL_COEFFICIENTS["y"][paper.STATE_MODEL_TERMS.index("y")]
    slope = (None if state_model is None
             else state_model.coefficients["y"][state_model.terms.index("y")])
    add("a ball hit further forward is sent further back",
        f"the y error's slope in y < 0 (Δaim_y's y coefficient; the paper: {paper_slope:.2f})",
        "not fitted" if slope is None else f"{slope:.2f}", slope is not None and slope < 0.0)
    return tuple(out)


def seed_summary(params: WorldParams, seed: int, config: ProtocolConfig) -> SeedSummary:
    """The whole protocol on another seed, summarised (a task for ``--other-seeds``)."""
    return Protocol(params, seed=seed, config=config).run().summary()
