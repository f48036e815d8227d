"""The juggling loop: watch, predict, aim, plan, hit, measure, repeat.

Per hit, through the paper's chain of models:

1. vision turns each pair of frames into a ball position with its timestamp;
2. forward ballistics fits the incoming flight and predicts where and when it lands;
3. the learner turns the target into the aim, from the robot's estimate of the hit's state;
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

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from juggler import geometry
from juggler.interface import RobotPort
from juggler.learning import HitRecord, HitState, Learner
from juggler.robot.config import RobotConfig
from juggler.robot.dynamics import FeedforwardDynamics
from juggler.robot.forward_ballistics import BallisticFit, ForwardBallistics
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


@dataclass
class HitPlan:
    """What the robot decided for one hit, from its own estimates only."""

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
    note: str = ""


@dataclass
class HitLog:
    """The robot's record of one hit: its plan and the result it measured (None if unseen)."""

    plan: HitPlan
    result: np.ndarray | None = None

    def record(self) -> HitRecord | None:
        """The learner's view of this hit (None until the result has been measured)."""
        if self.result is None:
            return None
        p = self.plan
        return HitRecord(state=p.state, target=tuple(p.target), aim=tuple(p.aim),
                         result=tuple(self.result))


@dataclass
class Flight:
    """Observations (t, position) of the current flight."""

    times: list[float] = field(default_factory=list)
    positions: list[np.ndarray] = field(default_factory=list)
    since_s: float = -math.inf


class JugglingController:
    """The robot's controller: the seven models and the loop that runs them."""

    def __init__(self, port: RobotPort, learner: Learner, *,
                 config: RobotConfig | None = None,
                 target: tuple[float, float, float] = (0.0, 0.0, 1.0),
                 online_learning: bool = False) -> None:
        self.port = port
        self.learner = learner
        self.config = config = config or RobotConfig()
        self.target = np.asarray(target, dtype=float)
        self.online_learning = online_learning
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
        self.hits: list[HitLog] = []

    # ------------------------------------------------------------------ the loop
    def run(self, *, max_hits: int, stop: Callable[[], bool] | None = None,
            timeout_s: float = 600.0) -> list[HitLog]:
        """Juggle until ``stop()`` says so, the robot sees the ball fall past the paddle, or
        ``max_hits`` hits have been made and the last one's result measured."""
        port, dt = self.port, self.port.control_period_s
        port.schedule(self.dynamics.hold(port.tick, self.ready))
        flight = Flight()
        frame_ticks = max(1, round(1.0 / (geometry.CAMERA_FRAME_RATE_HZ * dt)))
        end_tick = port.tick + round(timeout_s / dt)
        while port.tick < end_tick:
            for frame in port.advance_until_frame(4 * frame_ticks):
                seen = self.vision.add_frame(frame)
                if seen is not None and seen[0] > flight.since_s:
                    flight.times.append(seen[0])
                    flight.positions.append(seen[1])
            if stop is not None and stop():
                break
            if len(flight.times) < self.config.min_observations:
                continue
            if flight.positions[-1][2] < LOST_BELOW_M:
                break  # the robot sees the ball fall past the paddle
            fit = self.forward.fit(flight.times, flight.positions)
            landing = self.forward.predict_landing(fit)
            if landing is None:
                continue
            now = port.tick * dt
            if landing.time_s - now > self.lead_s + frame_ticks * dt:
                continue
            # Commit: measure the previous hit's result from this flight, then plan the next.
            self._measure_previous(fit, landing.position_m)
            if len(self.hits) >= max_hits:
                break
            try:
                plan = self._plan(fit, landing, now)
            except ValueError as exc:  # the models have no answer for this ball
                self.hits.append(HitLog(self._unplannable(fit, landing, str(exc))))
                break
            self.hits.append(HitLog(plan))
            flight = Flight(since_s=plan.time_s + self.config.post_hit_guard_s)
        else:
            return self.hits
        # The run is over: measure the last hit from what was seen of its flight.
        if len(flight.times) >= self.config.min_observations and self.hits:
            fit = self.forward.fit(flight.times, flight.positions)
            landing = self.forward.predict_landing(fit)
            if landing is not None:
                self._measure_previous(fit, landing.position_m)
        return self.hits

    def _measure_previous(self, fit: BallisticFit, landing_m: np.ndarray) -> None:
        if not self.hits or self.hits[-1].result is not None:
            return
        last = self.hits[-1]
        last.result = np.array([landing_m[0], landing_m[1], fit.apex_height_m()])
        if self.online_learning and last.plan.executed:
            record = last.record()
            if record is not None:
                self.learner.update(record)

    # ------------------------------------------------------------------ one hit
    def _plan(self, fit: BallisticFit, landing, now_s: float) -> HitPlan:
        cfg = self.config
        r = cfg.ball_radius_m
        state = self._state(landing)
        index = state.hit_index
        aim = np.asarray(self.learner.propose_aim(self.target, state), dtype=float)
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
        self._execute(plan, now_s)
        return plan

    def _unplannable(self, fit: BallisticFit, landing, note: str) -> HitPlan:
        state = self._state(landing)
        nan = np.full(3, np.nan)
        return HitPlan(hit_index=state.hit_index, time_s=landing.time_s, state=state,
                       target=self.target.copy(), aim=self.target.copy(),
                       contact_m=landing.position_m, incoming_mps=landing.velocity_mps,
                       outgoing_mps=nan, joints_rad=nan, joint3_rate_radps=math.nan,
                       executed=False, note=note)

    def _state(self, landing) -> HitState:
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

    def _execute(self, plan: HitPlan, now_s: float) -> None:
        """Plan the swing and hand it to the servos; an impossible plan is reported, not run."""
        cfg = self.config
        port, dt = self.port, self.port.control_period_s
        start_tick = port.tick + 1
        available = plan.time_s - 0.5 * cfg.contact_s - start_tick * dt
        speedup = min(cfg.speedup_s, available)
        if speedup < 0.5 * cfg.speedup_s:
            plan.executed, plan.note = False, f"too late to swing ({available:.3f} s left)"
            return
        try:
            trajectory = plan_hit(q_start=self.ready, q_hit=plan.joints_rad,
                                  qd_hit=np.array([0.0, 0.0, plan.joint3_rate_radps]),
                                  q_end=self.ready, t_hit_s=plan.time_s, speedup_s=speedup,
                                  contact_s=cfg.contact_s, slowdown_s=cfg.slowdown_s,
                                  limits=self.limits)
        except PlanInfeasible as exc:
            plan.executed, plan.note = False, str(exc)
            return
        first = max(start_tick, math.ceil(trajectory.t_start_s / dt))
        last = math.floor(trajectory.t_end_s / dt) + 1
        ticks = np.arange(first, last + 1)
        q, qd, qdd = trajectory.evaluate(ticks * dt)
        port.schedule(self.dynamics.schedule(first, q, qd, qdd))
