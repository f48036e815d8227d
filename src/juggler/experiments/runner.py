"""The episode runner: learner <-> robot <-> referee, one hit per step.

Every consumer drives the robot through this module: the ``juggle``, ``practice`` and
``evaluate`` commands, the paper's protocol, the Gymnasium environment and the video. One
run (an *episode*) goes::

    drop the ball  ->  robot watches  ->  hit due: learner proposes the aim  ->  robot swings
         ^                                                                           |
         +------ robot measures the result; learner updates (online) <--------------+

until the **referee** says the run is over. The referee is the only part that reads ground
truth, and only to decide that: the ball is lost (fell past the paddle), or hit ``max_hits``
has come down on the paddle (the run is capped). The robot also stops by itself when it sees
the ball fall past the paddle.

When the run is over, its hits are paired with ground truth's contacts **by time**, not by
position in the list: each hit takes the contact nearest its planned contact time (within
``PAIRING_WINDOW_S``), and impacts closer together than that are one contact, so an extra
impact the world logged (the ball chattering, a split contact) can neither shift the rows nor
count as a hit.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from juggler import task
from juggler.experiments.results import Faults, HitResult, RunResult
from juggler.learning import Learner, NotFittedError
from juggler.learning.base import ContractError, learner_argument
from juggler.learning.records import TASK_VECTOR
from juggler.robot.config import RobotConfig
from juggler.robot.controller import HitLog, HitObservation, HitPlan, JugglingController
from juggler.seeding import SeedLike, spawned
from juggler.validation import bool_parameter, finite_vector, int_parameter, seed_parameter
from juggler.world.ground_truth import GroundTruth
from juggler.world.impacts import Impact
from juggler.world.lab import Lab

RUN_TIMEOUT_PER_HIT_S = 3.0
"""A run ends after this much simulated time per allowed hit (a hit cycle takes ~0.9 s): a
ball that the robot neither hits nor loses (say, resting on the paddle) cannot hang a run."""
PAIRING_WINDOW_S = 0.1
"""A hit is paired with the impact nearest its planned contact time, if closer than this.
Consecutive contacts of real hits are at least a flight (> 0.25 s, the planning lead) apart;
an unexecuted swing leaves the paddle lower, so the ball touches some 10-20 ms late."""



class Referee:
    """Ground truth's verdict on a run: over when the ball is lost, or when hit ``max_hits``
    has come down on the paddle (the ``max_hits + 1``-th contact).

    Contacts are counted as distinct when more than ``PAIRING_WINDOW_S`` apart, so a contact
    the world logs twice (the ball chattering on the paddle) counts once.
    """

    def __init__(self, truth: GroundTruth, max_hits: int, *, paddle_thickness_m: float = 0.0,
                 ball_radius_m: float = 0.0) -> None:
        self._truth = truth
        self.max_hits = max_hits
        self._seen = 0  # impacts looked at so far
        self._contacts = 0
        self._last_contact_s = -np.inf
        self._below_m = paddle_thickness_m + ball_radius_m
        self._above_m = ball_radius_m
        self._was_above = False
        self.tunnelling = 0
        """Times the ball went through the paddle: seen above its face, then, one frame
        later, below its underside within its footprint, without bouncing."""

    def contacts(self) -> int:
        """Distinct contacts of the ball with the paddle so far (the drop's included)."""
        impacts = self._truth.impacts
        for impact in impacts[self._seen:]:
            if impact.time_s - self._last_contact_s > PAIRING_WINDOW_S:
                self._contacts += 1
                self._last_contact_s = impact.time_s
        self._seen = len(impacts)
        return self._contacts

    def run_over(self) -> bool:
        self._watch_for_tunnelling()
        return self._truth.ball_lost or self.contacts() > self.max_hits

    def _watch_for_tunnelling(self) -> None:
        """Ball centre in the paddle's frame, once per camera frame: a ball that was above
        the face and is now below the underside inside the footprint went through it."""
        centre, rotation = self._truth.paddle_pose()
        local = rotation.T @ (self._truth.ball_position_m() - centre)
        inside = self._truth.on_paddle(local)
        if self._was_above and inside and local[2] < -self._below_m:
            self.tunnelling += 1
        self._was_above = inside and local[2] > self._above_m

    def successful_hits(self) -> int:
        """Hits that came down on the paddle: every contact after the drop's, up to the cap."""
        return min(max(self.contacts() - 1, 0), self.max_hits)


def choose_aim(learner: Learner, target: np.ndarray, state) -> tuple[np.ndarray, bool]:
    """The learner's aim for a hit; the target itself while it cannot propose yet.

    Returns ``(aim, aimed_at_target)``, the second True when the learner raised
    ``NotFittedError``.

    Raises
    ------
    ContractError
        If the learner's aim is not three finite numbers.
    """
    # A read-only copy: a learner that changed the target in place (``t -= d``) would change
    # the run's task for every later hit; it gets a clear error instead.
    asked = np.array(target, dtype=float)
    asked.flags.writeable = False
    try:
        proposed = learner.propose_aim(asked, state)
    except NotFittedError:
        return np.array(target, dtype=float), True
    except ValueError as exc:
        if "read-only" not in str(exc):
            raise  # the learner's own error, for its traceback
        raise ContractError(
            f"learner {type(learner).__name__} broke the contract: propose_aim changed the "
            f"target in place (numpy: {exc}); the target is read-only, since changing it would "
            "change the run's task for every later hit: return a new array, e.g. "
            "target - correction") from None
    try:
        return finite_vector("its aim (propose_aim's return)", proposed, 3, TASK_VECTOR), False
    except ValueError as exc:
        raise ContractError(f"learner {type(learner).__name__} broke the contract: {exc}"
                            ) from None


LEARNER_CHILD = 3
"""A run's learner draws from the child ``LEARNER_CHILD`` of the run's seed (the lab's release,
impacts and cameras are its children 0, 1 and 2)."""


def seed_learner(learner: Learner, seed: SeedLike) -> None:
    """Give ``learner`` its generator for the run of ``seed`` (:attr:`Learner.rng`): the same
    draws for the same run, whatever ran before it and on whichever process. Learners that
    are not :class:`Learner` subclasses have no ``rng`` and are left as they are."""
    if isinstance(learner, Learner):
        learner.rng = np.random.default_rng(spawned(seed, LEARNER_CHILD + 1)[LEARNER_CHILD])


class Episode:
    """One juggling run, stepped one hit at a time.

    ``next_hit()`` lets time pass until the robot must decide its next hit and returns the
    robot's observation (its state estimate and the previous hit's measured result), or None
    once the run is over; ``hit(aim)`` executes the swing. ``take_measured()`` hands over the
    hits whose results were measured since it was last called (for online learning), and
    ``result()`` pairs the finished run with ground truth.

    Parameters
    ----------
    lab
        The world; it is reset for this run.
    seed
        The run's seed (its release, impacts and cameras draw from it).
    max_hits
        The cap: the run ends once this many hits have come down on the paddle.
    config, target
        The robot's configuration and the task target.
    on_frame
        Called with the episode after every camera frame (the video renders from it).
    stall_timeout_s
        If given, the run also ends (as at the time-out) once no hit has been due for this
        long, s of simulated time: for a cap so large that the run's own time-out,
        ``RUN_TIMEOUT_PER_HIT_S`` per hit allowed, would never come.
    """

    def __init__(self, lab: Lab, *, seed: SeedLike, max_hits: int,
                 config: RobotConfig | None = None, target: ArrayLike = task.TARGET,
                 on_frame: Callable[[Episode], None] | None = None,
                 stall_timeout_s: float | None = None) -> None:
        max_hits = int_parameter("max_hits", max_hits, minimum=1)
        seed = seed_parameter("seed", seed)
        if stall_timeout_s is not None and not stall_timeout_s > 0:
            raise ValueError(f"stall_timeout_s must be > 0, got {stall_timeout_s}")
        self.lab = lab
        self.config = config or RobotConfig()
        self.target = np.asarray(target, dtype=float)
        self.max_hits = max_hits
        lab.reset(seed, arm_positions_rad=self.config.ready_pose_rad)
        self.robot = JugglingController(lab.port, config=self.config, target=self.target)
        self.robot.start()
        self.referee = Referee(lab.truth, max_hits,
                               paddle_thickness_m=lab.params.paddle.thickness_m,
                               ball_radius_m=lab.params.ball_radius_m)
        self._end_tick = lab.tick + round(RUN_TIMEOUT_PER_HIT_S * (max_hits + 2)
                                          / lab.control_period_s)
        # With a cap too large for that time-out to bind (a practice run), a ball the robot
        # neither hits nor loses ends the run this long after the last hit was due.
        self._stall_ticks = (None if stall_timeout_s is None
                             else round(stall_timeout_s / lab.control_period_s))
        self._due_tick = lab.tick  # when the last hit was due (the drop, at first)
        self._on_frame = on_frame
        self._measured: list[HitLog] = []
        self._settled = 0  # hits handed over by take_settled()
        # The impacts grouped into contacts so far, extended as impacts come: regrouping all
        # of them for every settled hit cost O(impacts) a hit (7 ms at 64,000).
        self._grouped: list[list[Impact]] = []
        self._grouped_log: list[Impact] | None = None  # the impact list they come from
        self._grouped_count = 0  # its impacts grouped so far
        self._aimed_at_target: list[bool] = []
        self._aborted = False  # a hit could not be planned: the run ends at once
        self._stopping = False  # no more swings: let the last hit's ball come down
        self.over = False
        self.observation: HitObservation | None = None

    # ------------------------------------------------------------------ stepping
    def next_hit(self) -> HitObservation | None:
        """Let time pass until the next hit is due; its observation, or None if the run ended.

        The run ends when the referee says so, when the robot sees the ball fall past the
        paddle, when the robot has planned the hit that referees the cap (hit
        ``max_hits + 1``), after a hit that could not be planned, or at the time-out; then
        the robot measures its last hit (not at the time-out).
        """
        if self.over:
            return None
        robot, lab = self.robot, self.lab
        while lab.tick < self._end_tick:
            if self._aborted:
                return self._end(measure_last=True)
            if self._stall_ticks is not None and lab.tick - self._due_tick > self._stall_ticks:
                return self._end(measure_last=False)  # stalled: as the time-out
            seen = robot.watch()
            if self._on_frame is not None:
                self._on_frame(self)
            if seen is not None and seen.previous is not None:
                self._measured.append(seen.previous)
            if self.referee.run_over() or robot.lost:
                return self._end(measure_last=True)
            if seen is None or self._stopping:
                continue
            if len(robot.hits) >= self.max_hits + 1:
                return self._end(measure_last=True)
            self.observation = seen
            self._due_tick = lab.tick
            return seen
        return self._end(measure_last=False)  # timed out: the last hit stays unmeasured

    def hit(self, aim: ArrayLike, *, aimed_at_target: bool = False) -> HitPlan:
        """Swing at the due ball with ``aim`` (x_m, y_m, apex_z_m); the robot's plan.

        A plan that cannot be made (an aim the models have no answer for) ends the run.
        """
        if self.over or self.observation is None:
            raise RuntimeError("no hit is due: call next_hit() first")
        # A malformed aim is the caller's bug, not a hit the robot refuses (which would end
        # the run as a fault): refused here, before the swing, the hit still due.
        finite_vector("The 'aim' argument", aim, 3, TASK_VECTOR)
        self.observation = None
        plan = self.robot.hit(aim)
        self._aimed_at_target.append(aimed_at_target)
        if not plan.plannable:
            self._aborted = True
        return plan

    def stop(self) -> None:
        """Swing no more: the run ends once the last hit's ball has come down on the paddle
        (or is lost), so that ground truth can judge that hit. Counts it as the cap."""
        self._stopping = True
        self.observation = None
        self.referee.max_hits = min(self.referee.max_hits, len(self.robot.hits))

    def take_measured(self) -> list[HitLog]:
        """Hits measured since the last call, in order (the previous hit at each step, and
        the last hit when the run ends)."""
        measured, self._measured = self._measured, []
        return measured

    def take_settled(self) -> list[HitResult]:
        """Hits whose outcome ground truth has settled since the last call, in order.

        While the run goes on, hit k is settled once hit k+1's contact is more than
        ``PAIRING_WINDOW_S`` past: hit k's ball came down then, after its apex. Once the run
        is over, every hit is. Together they are ``result().rows``, so an experience store
        can write each hit as it happens.
        """
        hits = self.robot.hits
        upto = len(hits)
        if not self.over:
            now_s = self.lab.tick * self.lab.control_period_s
            upto = self._settled
            while (upto + 1 < len(hits)
                   and hits[upto + 1].plan.time_s + PAIRING_WINDOW_S < now_s):
                upto += 1
        successful = self.referee.successful_hits()
        rows = self._rows(range(self._settled, upto), successful)
        self._settled = max(self._settled, upto)
        return rows

    def _end(self, *, measure_last: bool) -> None:
        self.over = True
        self.observation = None
        if measure_last:
            last = self.robot.finish()
            if last is not None:
                self._measured.append(last)
        return None

    # ------------------------------------------------------------------ the verdict
    def result(self) -> RunResult:
        """The finished run: successful hits, and every planned hit beside ground truth."""
        if not self.over:
            raise RuntimeError("the run is not over: step it with next_hit() until it is None")
        hits = self.referee.successful_hits()
        rows = tuple(self._rows(range(len(self.robot.hits)), hits))
        return RunResult(hits=hits, max_hits=self.referee.max_hits, rows=rows,
                         faults=self.faults(rows))

    def faults(self, rows: tuple[HitResult, ...]) -> Faults:
        """What went wrong in this run: the world's physics faults, the ball going through
        the paddle, the hits the robot refused or could not plan (by cause), and whether it
        planned none at all."""
        physics = self.lab.faults()
        return Faults.of(nan=physics["nan"], instability=physics["instability"],
                         contact_full=physics["contact_full"],
                         torque_saturation=physics["torque_saturation_ticks"],
                         tunnelling=self.referee.tunnelling,
                         refused=[row.note for row in rows if not row.executed],
                         unplanned_runs=int(not self.robot.hits))

    def _rows(self, ks: range, successful_hits: int) -> list[HitResult]:
        """Hits ``ks`` (from 0) beside ground truth; hit k succeeded if it is among the first
        ``successful_hits``. The impacts are grouped into contacts once for all of them."""
        impacts = self.lab.truth.impacts
        if self._grouped_log is not impacts:  # a new log: group it from its start
            self._grouped, self._grouped_log, self._grouped_count = [], impacts, 0
        grouped = _group_into(self._grouped, impacts[self._grouped_count:])
        self._grouped_count = len(impacts)
        starts = [contact[0].time_s for contact in grouped]
        aimed = self._aimed_at_target
        return [_hit_result(self.robot.hits[k], grouped, starts,
                            success=k < successful_hits,
                            aimed_at_target=aimed[k] if k < len(aimed) else False)
                for k in ks]


def contacts(impacts: list[Impact]) -> list[list[Impact]]:
    """The impacts grouped into contacts: an impact within ``PAIRING_WINDOW_S`` of the start
    of the contact before it belongs to that contact (the world logged it twice)."""
    return _group_into([], impacts)


def _group_into(grouped: list[list[Impact]], impacts: list[Impact]) -> list[list[Impact]]:
    """Append ``impacts`` (later than those already in ``grouped``) to the contacts
    ``grouped``, by :func:`contacts`' rule; return ``grouped``."""
    for impact in impacts:
        if grouped and impact.time_s - grouped[-1][0].time_s <= PAIRING_WINDOW_S:
            grouped[-1].append(impact)
        else:
            grouped.append([impact])
    return grouped


def _paired_contact(time_s: float, starts: list[float]) -> int | None:
    """Index of the contact whose start (``starts``, in time order) is nearest ``time_s``, if
    within ``PAIRING_WINDOW_S``."""
    i = bisect.bisect_left(starts, time_s)
    candidates = [j for j in (i - 1, i) if 0 <= j < len(starts)]
    if not candidates:
        return None
    best = min(candidates, key=lambda j: abs(starts[j] - time_s))  # the earlier on a tie
    return best if abs(starts[best] - time_s) <= PAIRING_WINDOW_S else None


def _hit_result(log: HitLog, grouped: list[list[Impact]], starts: list[float], *,
                success: bool, aimed_at_target: bool) -> HitResult:
    """A hit beside ground truth: its contact (paired by time), the apex of the flight after
    that contact's last impact, and where the next contact began."""
    plan = log.plan
    j = _paired_contact(plan.time_s, starts)
    true_x = true_y = true_z = None
    contact_xy = None
    if j is not None:
        contact_xy = grouped[j][0].paddle_xy_m
        apex = grouped[j][-1].apex_after_m
        true_z = None if apex is None else float(apex)
        if j + 1 < len(grouped):
            true_x, true_y = (float(v) for v in grouped[j + 1][0].position_m[:2])
    result = None if log.result is None else tuple(float(v) for v in log.result)
    return HitResult(hit=plan.hit_index, time_s=float(plan.time_s), executed=plan.executed,
                     success=success, state=plan.state,
                     target=tuple(float(v) for v in plan.target),
                     aim=tuple(float(v) for v in plan.aim), result=result,
                     true_result=(true_x, true_y, true_z), aimed_at_target=aimed_at_target,
                     note=plan.note, true_contact_xy_m=contact_xy)


@dataclass(frozen=True)
class LearnerUpdates:
    """How a run uses its learner: ``online`` updates it after every measured, executed hit
    (practice); otherwise it is frozen (evaluation)."""

    learner: Learner
    online: bool = False

    def learn(self, logs: list[HitLog]) -> int:
        """Update the learner from the measured hits (if online); the number it learned from."""
        if not self.online:
            return 0
        learned = 0
        for log in logs:
            record = log.record()
            if log.plan.executed and record is not None:
                self.learner.update(record)
                learned += 1
        return learned


def run_episode(lab: Lab, learner: Learner, *, seed: SeedLike, max_hits: int,
                online_learning: bool = False, config: RobotConfig | None = None,
                target: ArrayLike = task.TARGET,
                on_frame: Callable[[Episode], None] | None = None) -> RunResult:
    """One run in ``lab`` with ``learner`` choosing the aims; updated after each measured hit
    when ``online_learning``."""
    learner = learner_argument(learner)
    online_learning = bool_parameter("online_learning", online_learning)
    episode = Episode(lab, seed=seed, max_hits=max_hits, config=config, target=target,
                      on_frame=on_frame)
    seed_learner(learner, seed)
    updates = LearnerUpdates(learner, online=online_learning)
    while True:
        seen = episode.next_hit()
        updates.learn(episode.take_measured())
        if seen is None:
            break
        aim, fallback = choose_aim(learner, episode.target, seen.state)
        episode.hit(aim, aimed_at_target=fallback)
    return episode.result()
