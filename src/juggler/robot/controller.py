"""The robot as an agent: one hit per step, through the paper's chain of models.

The controller owns no loop over hits and calls no learner. Whoever drives it (the episode
runner in ``juggler.experiments.runner``, or you by hand) repeats the hit cycle::

    robot.start()                          # hold the ready pose, start watching
    while (seen := robot.observe()) is not None:
        # seen.state: the robot's estimate of the coming hit
        # seen.previous: the hit before, with the result the robot measured
        robot.hit(aim)                     # plan and execute the swing for that aim
    last = robot.finish()                  # measure the last hit from what was seen

``observe()`` is ``watch()`` repeated: ``watch()`` lets time pass until the next camera frame
and returns an observation only once the coming hit is due, so that a driver can look at the
clock (or a referee at the lab) between frames.

Per hit, through the paper's chain of models:

1. vision turns each pair of frames into a ball position with its timestamp;
2. forward ballistics fits the incoming flight and predicts where and when it lands;
3. (the driver turns the target into the aim, from the robot's estimate of the hit's state);
4. inverse ballistics gives the outgoing velocity that meets the aim from the contact point;
5. restitution gives the paddle normal and normal speed;
6. kinematics gives joint 2's angle, joint 3's angle and rate; the contact point is re-found
   on the paddle in that pose (the tilted, raised paddle meets the ball a little earlier) and
   steps 4-6 repeat a few times;
7. the trajectory model plans the three-phase quintic swing through the hitting state at the
   contact time, and the dynamics model turns it into servo references with feed-forward.

The outgoing flight, watched by the same vision, gives the hit's **result**: where the ball
lands next (x, y) and the apex height (z). The controller sees only its
:class:`juggler.interface.RobotPort`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from juggler import geometry, task
from juggler.interface import RobotPort
from juggler.learning.records import HitRecord, HitState
from juggler.robot.config import RobotConfig
from juggler.robot.dynamics import FeedforwardDynamics
from juggler.robot.forward_ballistics import BallisticFit, ForwardBallistics, Landing
from juggler.robot.inverse_ballistics import InverseBallistics
from juggler.robot.kinematics import Kinematics
from juggler.robot.restitution import RestitutionModel
from juggler.robot.trajectory import JointLimits, PlanInfeasible, plan_hit
from juggler.robot.vision import Vision

CONTACT_ITERATIONS = 4
"""Re-find the contact point on the posed paddle this many times (converges in 2-3)."""
MAX_CONTACT_SHIFT_S = 0.1
"""A posed paddle meets the ball at most this long before or after the flat-plane landing."""
LOST_BELOW_M = -0.15
"""The robot gives up when it sees the ball this far below the paddle plane."""
FRAMES_PER_WATCH = 4
"""``watch`` waits at most this many frame periods for a frame (frames come every period)."""


@dataclass(frozen=True)
class HitPlan:
    """What the robot decided for one hit, from its own estimates only.

    ``executed`` is False when the swing was refused (too late, or beyond a joint's limits:
    ``note`` says which) or could not be planned at all (``plannable`` False: the models had no
    answer for this ball and aim, e.g. an aim that is not a finite point above the paddle).
    """

    hit_index: int
    time_s: float  # planned contact time
    state: HitState
    target: np.ndarray
    aim: np.ndarray
    contact_m: np.ndarray  # planned ball-centre position at contact
    incoming_mps: np.ndarray
    outgoing_mps: np.ndarray  # planned outgoing velocity
    joints_rad: np.ndarray  # (q1, q2, q3) at the hit
    joint3_rate_radps: float
    executed: bool = True
    plannable: bool = True
    note: str = ""


@dataclass(frozen=True)
class HitLog:
    """The robot's record of one hit: its plan and the result it measured (None if unseen)."""

    plan: HitPlan
    result: np.ndarray | None = None

    def record(self) -> HitRecord | None:
        """The learner's view of this hit: None until the result has been measured, and for
        a swing that was not executed (its result is the ball's bounce off the held paddle,
        not the aim's: nothing to learn from), as ``HitResult.record``."""
        if self.result is None or not self.plan.executed:
            return None
        p = self.plan
        return HitRecord(state=p.state, target=tuple(p.target), aim=tuple(p.aim),
                         result=tuple(self.result))


@dataclass(frozen=True)
class HitObservation:
    """What the robot knows when a hit is due: its estimate of the hit's state, and the hit
    before it with the result the robot has just measured from the flight (None before the
    first hit)."""

    state: HitState
    previous: HitLog | None


@dataclass
class Flight:
    """Observations (t, position) of the current flight."""

    times: list[float] = field(default_factory=list)
    positions: list[np.ndarray] = field(default_factory=list)
    since_s: float = -math.inf


class JugglingController:
    """The robot's controller: the seven models, driven one hit at a time.

    Parameters
    ----------
    port
        The robot's whole view of the lab.
    config
        Nominal models and planning parameters; the defaults are the lab's design values.
    target
        The task goal of every hit, ``(x_m, y_m, apex_z_m)``.
    """

    def __init__(self, port: RobotPort, *, config: RobotConfig | None = None,
                 target: ArrayLike = task.TARGET) -> None:
        self.port = port
        self.config = config = config or RobotConfig()
        self.target = np.asarray(target, dtype=float)
        r = config.ball_radius_m
        self.vision = Vision(config)
        self.forward = ForwardBallistics(contact_height_m=r)
        self.inverse = InverseBallistics(landing_height_m=r)
        self.restitution = RestitutionModel(coefficient=config.restitution_estimate)
        self.kinematics = Kinematics(link_length_m=config.link_length_m)
        self.dynamics = FeedforwardDynamics(config)
        v, a = config.joint_velocity_limit_radps, config.joint_acceleration_limit_radps2
        self.limits = [JointLimits(position_rad=(-0.01, 0.01), velocity_radps=v,
                                   acceleration_radps2=a[0]),
                       JointLimits(position_rad=config.joint2_range_rad, velocity_radps=v,
                                   acceleration_radps2=a[1]),
                       JointLimits(position_rad=config.joint3_range_rad, velocity_radps=v,
                                   acceleration_radps2=a[2])]
        self.ready = np.asarray(config.ready_pose_rad, dtype=float)
        self.lead_s = config.speedup_s + 0.5 * config.contact_s + config.planning_margin_s
        self._frame_ticks = max(1, round(1.0 / (geometry.CAMERA_FRAME_RATE_HZ
                                                 * port.control_period_s)))
        self.hits: list[HitLog] = []
        self._flight = Flight()
        self._due: tuple[BallisticFit, Landing] | None = None
        self._lost = False

    # ------------------------------------------------------------------ the hit cycle
    def start(self) -> None:
        """Hold the ready pose and start watching for the ball (a new run)."""
        self.port.schedule(self.dynamics.hold(self.port.tick, self.ready))
        self.hits = []
        self._flight = Flight()
        self._due = None
        self._lost = False

    @property
    def lost(self) -> bool:
        """Whether the robot has seen the ball fall past the paddle (it stops juggling)."""
        return self._lost

    def watch(self) -> HitObservation | None:
        """Let time pass until the next camera frame; return the observation of the coming hit
        once it is due (its landing is less than the planning lead plus one frame period away: the
        next frame would come too late), else None.

        When it returns an observation, the previous hit's result has just been measured from
        this flight (``previous``) and the robot waits for ``hit(aim)``.
        """
        if self._lost:
            return None
        port, dt = self.port, self.port.control_period_s
        flight = self._flight
        for frame in port.advance_until_frame(FRAMES_PER_WATCH * self._frame_ticks):
            seen = self.vision.add_frame(frame)
            if seen is not None and seen[0] > flight.since_s:
                flight.times.append(seen[0])
                flight.positions.append(seen[1])
        if len(flight.times) < self.config.min_observations:
            return None
        if flight.positions[-1][2] < LOST_BELOW_M:
            self._lost = True  # the robot sees the ball fall past the paddle
            return None
        fit = self.forward.fit(flight.times, flight.positions)
        landing = self.forward.predict_landing(fit)
        if landing is None:
            return None
        now = port.tick * dt
        if landing.time_s - now > self.lead_s + self._frame_ticks * dt:
            return None
        previous = self._measure_previous(fit, landing.position_m)
        self._due = (fit, landing)
        return HitObservation(state=self._state(landing), previous=previous)

    def observe(self, *, max_frames: int = 1000) -> HitObservation | None:
        """Watch until the coming hit is due; None if the robot loses the ball first (or no
        hit came due within ``max_frames`` frames)."""
        for _ in range(max_frames):
            seen = self.watch()
            if seen is not None or self._lost:
                return seen
        return None

    def hit(self, aim: ArrayLike) -> HitPlan:
        """Plan and execute the swing that sends the due ball to ``aim`` (x_m, y_m, apex_z_m).

        An aim the models cannot serve (not finite, not above the paddle, out of the joints'
        reach) gives a plan that is not executed, with the reason in its ``note``; it does not
        raise.

        Raises
        ------
        RuntimeError
            If no hit is due (``watch`` or ``observe`` has not returned an observation since
            the last hit).
        """
        if self._due is None:
            raise RuntimeError("no hit is due: call watch() or observe() until it returns an "
                               "observation, then hit(aim)")
        fit, landing = self._due
        self._due = None
        try:
            plan = self._plan(fit, landing, aim)
        except ValueError as exc:  # the models have no answer for this ball and aim
            plan = self._unplannable(landing, aim, str(exc))
        self.hits.append(HitLog(plan))
        # This ball has had its hit, swung at or not: watch for the next flight only (else
        # the ball coming in would be offered again, and measured as its own hit's result).
        self._flight = Flight(since_s=plan.time_s + self.config.post_hit_guard_s)
        return plan

    def finish(self) -> HitLog | None:
        """End the run: measure the last hit from what was seen of its flight, if it has no
        result yet and enough of the flight was seen. Returns that hit, else None."""
        flight = self._flight
        self._due = None
        if len(flight.times) < self.config.min_observations or not self.hits:
            return None
        fit = self.forward.fit(flight.times, flight.positions)
        landing = self.forward.predict_landing(fit)
        if landing is None:
            return None
        return self._measure_previous(fit, landing.position_m)

    def _measure_previous(self, fit: BallisticFit, landing_m: np.ndarray) -> HitLog | None:
        """Give the last hit its result from this flight, if it has none; return it."""
        if not self.hits or self.hits[-1].result is not None:
            return None
        measured = dataclasses.replace(
            self.hits[-1], result=np.array([landing_m[0], landing_m[1], fit.apex_height_m()]))
        self.hits[-1] = measured
        return measured

    # ------------------------------------------------------------------ one hit
    def _plan(self, fit: BallisticFit, landing: Landing, aim: ArrayLike) -> HitPlan:
        cfg = self.config
        r = cfg.ball_radius_m
        state = self._state(landing)
        index = state.hit_index
        aim = np.asarray(aim, dtype=float)
        t_c, p_c, v_in = landing.time_s, landing.position_m, landing.velocity_mps
        normal = np.array([0.0, 0.0, 1.0])
        for _ in range(CONTACT_ITERATIONS):
            out = self.inverse.outgoing_velocity(p_c, aim)
            motion = self.restitution.paddle_motion(v_in, out.velocity_mps)
            normal = motion.normal
            q2, q3 = self.kinematics.joint_angles(normal)
            centre, _ = self.kinematics.paddle_pose(q2, q3)
            t_new = self._contact_time(fit, centre, normal, r)
            if t_new is None or abs(t_new - landing.time_s) > MAX_CONTACT_SHIFT_S:
                break  # no sensible meeting point: keep the last estimate
            t_c, p_c, v_in = t_new, fit.position_at(t_new), fit.velocity_at(t_new)
        out = self.inverse.outgoing_velocity(p_c, aim)
        motion = self.restitution.paddle_motion(v_in, out.velocity_mps)
        q2, q3 = self.kinematics.joint_angles(motion.normal)
        surface = p_c - r * motion.normal
        qd3 = self.kinematics.joint3_rate(surface, motion.normal, motion.normal_speed_mps)
        q_hit = np.array([0.0, q2, q3])
        plan = HitPlan(hit_index=index, time_s=t_c, state=state, target=self.target.copy(),
                       aim=aim, contact_m=p_c, incoming_mps=v_in,
                       outgoing_mps=out.velocity_mps, joints_rad=q_hit, joint3_rate_radps=qd3)
        refusal = self._execute(plan)
        if refusal is not None:
            return dataclasses.replace(plan, executed=False, note=refusal)
        return plan

    def _unplannable(self, landing: Landing, aim: ArrayLike, note: str) -> HitPlan:
        """A hit the models had no answer for: recorded with the aim asked for (NaN where it
        was not three numbers), never executed."""
        state = self._state(landing)
        nan = np.full(3, np.nan)
        try:
            asked = np.array(aim, dtype=float).reshape(3)
        except (TypeError, ValueError):
            asked = nan
        return HitPlan(hit_index=state.hit_index, time_s=landing.time_s, state=state,
                       target=self.target.copy(), aim=asked,
                       contact_m=landing.position_m, incoming_mps=landing.velocity_mps,
                       outgoing_mps=nan, joints_rad=nan, joint3_rate_radps=math.nan,
                       executed=False, plannable=False, note=note)

    def _state(self, landing: Landing) -> HitState:
        return HitState(hit_index=len(self.hits) + 1,
                        contact_xy_m=(float(landing.position_m[0]), float(landing.position_m[1])),
                        incoming_velocity_mps=tuple(float(v) for v in landing.velocity_mps))

    @staticmethod
    def _contact_time(fit: BallisticFit, centre: np.ndarray, normal: np.ndarray,
                      radius_m: float) -> float | None:
        """Time the descending ball centre is one radius above the posed paddle's plane:
        n . (p0 + v0 tau - g tau^2 e_z / 2 - o) = r, the later root."""
        a = -0.5 * fit.gravity_mps2 * normal[2]
        b = float(normal @ fit.velocity_mps)
        c = float(normal @ (fit.position_m - centre)) - radius_m
        disc = b * b - 4.0 * a * c
        if disc < 0.0:
            return None
        return fit.t_ref_s + (-b - math.sqrt(disc)) / (2.0 * a)

    def _execute(self, plan: HitPlan) -> str | None:
        """Plan the swing and hand it to the servos. An impossible swing is not run: the
        reason is returned instead (None when the swing was scheduled)."""
        cfg = self.config
        port, dt = self.port, self.port.control_period_s
        start_tick = port.tick + 1
        available = plan.time_s - 0.5 * cfg.contact_s - start_tick * dt
        speedup = min(cfg.speedup_s, available)
        if speedup < 0.5 * cfg.speedup_s:
            return f"too late to swing ({available:.3f} s left)"
        try:
            trajectory = plan_hit(q_start=self.ready, q_hit=plan.joints_rad,
                                  qd_hit=np.array([0.0, 0.0, plan.joint3_rate_radps]),
                                  q_end=self.ready, t_hit_s=plan.time_s, speedup_s=speedup,
                                  contact_s=cfg.contact_s, slowdown_s=cfg.slowdown_s,
                                  limits=self.limits)
        except PlanInfeasible as exc:
            return str(exc)
        first = max(start_tick, math.ceil(trajectory.t_start_s / dt))
        last = math.floor(trajectory.t_end_s / dt) + 1
        ticks = np.arange(first, last + 1)
        q, qd, qdd = trajectory.evaluate(ticks * dt)
        port.schedule(self.dynamics.schedule(first, q, qd, qdd))
        return None
