"""Trajectory + dynamics + the ideal world's joint servos: the planned hit is what the arm does.

A hit is planned with ``plan_hit`` (three-phase quintic, the controller's phase durations and
ready pose), turned into servo references with feed-forward torques by
``FeedforwardDynamics.schedule`` exactly as the controller does, and played into the ideal
world's servos. The ball is parked out of reach so that only the arm is measured.

Measured at the hit (tick of t_hit = 0.4 s), over the four hitting states below, with the
adaptive step (world version 2): joint angles within 0.79 mrad (joint 3, which trails the plan
by 0.17-0.50 ms x its rate, less than a tick of motion: a tick's reference is held through the
tick and the encoders are read at its end; joints 1 and 2 within 0.14 mrad), joint-3 rate
within 0.111 %; over the whole swing the angle error stays within 1.69 mrad. These are the
servo's own: the converged integration (implicitfast at 0.01 ms) is within 0.006 mrad of them
and trails by 0.109 % in rate; the old fixed 0.1 ms step showed 0.74 mrad, 0.089 % and
1.58 mrad, its integration error flattering the rate. A hit past joint 3's motor (4 rad/s) is
refused by the planner's per-joint acceleration limit. The bounds are set just above these.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from juggler.interface import ServoSchedule
from juggler.robot.config import RobotConfig
from juggler.robot.controller import JugglingController
from juggler.robot.dynamics import FeedforwardDynamics
from juggler.robot.trajectory import JointLimits, PlanInfeasible, plan_hit
from juggler.world.lab import Lab

CONFIG = RobotConfig()
READY = np.array(CONFIG.ready_pose_rad)
T_HIT_S = 0.4
# (q_hit (q1, q2, q3) rad, joint-3 rate rad/s): a centre hit (the juggling loop's, ~0.9 rad/s),
# a rolled hit, a pitched one and a hard one near joint 3's acceleration limit (62 of 65
# rad/s^2).
HITS = [
    ((0.0, 0.0, -0.002), 0.93),
    ((0.0, 0.33, 0.0), 1.28),
    ((0.0, 0.0, -0.29), 1.19),
    ((0.0, 0.3, 0.1), 1.6),
]
# Past joint 3's motor: needs ~130 rad/s^2, ~450 N m against 250 N m (refused by the planner).
TOO_HARD_HIT = ((0.0, 0.3, 0.2), 4.0)

ANGLE_AT_HIT_RAD = 0.001  # measured max 0.79 mrad (joint 3 of the 1.6 rad/s hit)
RATE_AT_HIT_REL = 0.0012  # measured max 0.111 %; converged 0.109 % (see the module docstring)
ANGLE_ALONG_SWING_RAD = 0.002  # measured max 1.69 mrad
CONFIG_DT_S = 0.001  # the ideal world's control period


def _controller_limits() -> list[JointLimits]:
    v, a = CONFIG.joint_velocity_limit_radps, CONFIG.joint_acceleration_limit_radps2
    return [JointLimits((-0.01, 0.01), v, a[0]), JointLimits(CONFIG.joint2_range_rad, v, a[1]),
            JointLimits(CONFIG.joint3_range_rad, v, a[2])]


def _play(lab: Lab, q_hit, qd3: float) -> dict[str, np.ndarray]:
    """Plan, schedule and run one hit; return the planned and measured joint states per tick."""
    lab.reset(0, arm_positions_rad=CONFIG.ready_pose_rad)
    b = lab.physics.ball_qpos
    lab.data.qpos[b:b + 3] = (3.0, 3.0, 1.5)  # out of the paddle's way
    mujoco.mj_forward(lab.model, lab.data)
    port, dt = lab.port, lab.port.control_period_s
    dynamics = FeedforwardDynamics(CONFIG)
    trajectory = plan_hit(q_start=READY, q_hit=np.array(q_hit), qd_hit=np.array([0.0, 0.0, qd3]),
                          q_end=READY, t_hit_s=T_HIT_S, speedup_s=CONFIG.speedup_s,
                          contact_s=CONFIG.contact_s, slowdown_s=CONFIG.slowdown_s,
                          limits=_controller_limits())
    port.schedule(dynamics.hold(port.tick, READY))
    port.advance(50)
    # As the controller does: rows from the next tick to one past the end of the slow-down.
    first = max(port.tick + 1, math.ceil(trajectory.t_start_s / dt))
    last = math.floor(trajectory.t_end_s / dt) + 1
    ticks = np.arange(first, last + 1)
    q, qd, qdd = trajectory.evaluate(ticks * dt)
    port.schedule(dynamics.schedule(first, q, qd, qdd))
    measured_q, measured_qd, planned_q = [], [], []
    hit_tick = round(T_HIT_S / dt)
    at_hit = None
    while port.tick < last + 50:
        port.advance(1)
        reading = port.read_encoders()
        measured_q.append(reading.positions_rad)
        measured_qd.append(reading.velocities_radps)
        planned_q.append(trajectory.evaluate(port.tick * dt)[0])
        if port.tick == hit_tick:
            at_hit = reading
    assert at_hit is not None
    return {"q_hit": at_hit.positions_rad, "qd_hit": at_hit.velocities_radps,
            "q": np.array(measured_q), "qd": np.array(measured_qd), "plan_q": np.array(planned_q)}


@pytest.fixture(scope="module")
def played(lab: Lab) -> list[dict[str, np.ndarray]]:
    return [_play(lab, q_hit, qd3) for q_hit, qd3 in HITS]


@pytest.mark.parametrize("case", range(len(HITS)))
def test_servos_track_hit_angles_within_1mrad(played, case: int) -> None:
    """Joint angles at t_hit within 1 mrad of the plan (measured max 0.79 mrad)."""
    q_hit, _ = HITS[case]
    error = np.abs(played[case]["q_hit"] - np.array(q_hit))
    assert error.max() < ANGLE_AT_HIT_RAD, error


@pytest.mark.parametrize("case", range(len(HITS)))
def test_servos_track_joint3_hit_rate_within_0p12_percent(played, case: int) -> None:
    """Joint-3 rate at t_hit within 0.12 % of the plan (measured max 0.111 %, the converged
    servo 0.109 %), joints 1-2 near rest (< 0.01 rad/s; measured max 0.0023 rad/s)."""
    _, qd3 = HITS[case]
    qd = played[case]["qd_hit"]
    assert abs(qd[2] / qd3 - 1.0) < RATE_AT_HIT_REL, qd
    assert np.abs(qd[:2]).max() < 0.01


@pytest.mark.parametrize("case", range(len(HITS)))
def test_servos_track_whole_swing_and_return_to_ready(played, case: int) -> None:
    """Through speed-up, contact and slow-down the arm stays within 2 mrad of the plan
    (measured max 1.69 mrad) and ends at rest at the ready pose."""
    run = played[case]
    error = np.abs(run["q"] - run["plan_q"]).max()
    assert error < ANGLE_ALONG_SWING_RAD, error
    np.testing.assert_allclose(run["q"][-1], READY, atol=2e-4)
    assert np.abs(run["qd"][-1]).max() < 0.01


@pytest.mark.parametrize("case", range(len(HITS)))
def test_servos_joint3_error_at_hit_within_one_tick_of_motion(played, case: int) -> None:
    """The joint-3 angle error at the hit is less than one tick's worth of motion at the
    hitting rate (the reference of a tick is applied through it): measured 0.17-0.50 ms x
    rate, the arm trailing the plan."""
    q_hit, qd3 = HITS[case]
    dt = CONFIG_DT_S
    error = played[case]["q_hit"][2] - q_hit[2]
    assert -qd3 * dt < error < 0.0, error


def test_plan_past_joint3_motor_is_refused() -> None:
    """A 4 rad/s hit from the ready pose needs ~130 rad/s^2 of joint 3, ~450 N m against its
    250 N m motor: the controller's limits (65 rad/s^2 for joint 3) refuse it, naming joint 3,
    instead of letting the servo saturate (0.116 rad off the plan when it was allowed)."""
    q_hit, qd3 = TOO_HARD_HIT
    with pytest.raises(PlanInfeasible) as refused:
        plan_hit(q_start=READY, q_hit=np.array(q_hit), qd_hit=np.array([0.0, 0.0, qd3]),
                 q_end=READY, t_hit_s=T_HIT_S, speedup_s=CONFIG.speedup_s,
                 contact_s=CONFIG.contact_s, slowdown_s=CONFIG.slowdown_s,
                 limits=_controller_limits())
    assert (refused.value.joint, refused.value.quantity) == (2, "acceleration")
    assert "joint 3" in str(refused.value) and refused.value.limit == 65.0


def test_plan_hit_outside_joint_limits_raises_plan_infeasible() -> None:
    """With the controller's limits: joint 2 rolled past 0.6 rad, or joint 3 driven past its
    8 rad/s, is refused with the joint and the quantity named."""
    common = dict(q_start=READY, q_end=READY, t_hit_s=T_HIT_S, speedup_s=CONFIG.speedup_s,
                  contact_s=CONFIG.contact_s, slowdown_s=CONFIG.slowdown_s,
                  limits=_controller_limits())
    with pytest.raises(PlanInfeasible) as position:
        plan_hit(q_hit=np.array([0.0, 0.7, 0.0]), qd_hit=np.array([0.0, 0.0, 1.0]), **common)
    assert (position.value.joint, position.value.quantity) == (1, "position")
    assert position.value.limit == 0.6 and position.value.value > 0.6
    with pytest.raises(PlanInfeasible) as velocity:
        plan_hit(q_hit=np.array([0.0, 0.0, 0.0]), qd_hit=np.array([0.0, 0.0, 9.0]), **common)
    assert (velocity.value.joint, velocity.value.quantity) == (2, "velocity")


class RecordingPort:
    """Passes everything to the lab's port and keeps every schedule sent."""

    def __init__(self, port) -> None:
        self._port = port
        self.schedules: list[ServoSchedule] = []

    control_period_s = property(lambda self: self._port.control_period_s)
    tick = property(lambda self: self._port.tick)

    def read_encoders(self):
        return self._port.read_encoders()

    def schedule(self, schedule: ServoSchedule) -> None:
        self.schedules.append(schedule)
        self._port.schedule(schedule)

    def advance(self, n_ticks: int):
        return self._port.advance(n_ticks)

    def advance_until_frame(self, max_ticks: int):
        return self._port.advance_until_frame(max_ticks)


def _first_hit(lab: Lab, port: RecordingPort, *, aim: tuple[float, float, float]):
    """Drive the robot through its first hit with a fixed aim; let that ball come down."""
    robot = JugglingController(port, config=CONFIG)
    robot.start()
    assert robot.observe() is not None, "the first hit never came due"
    plan = robot.hit(aim)
    lab.port.advance(round(0.3 / lab.control_period_s))  # past the contact
    return plan


def test_controller_reports_infeasible_plan_without_executing(lab: Lab) -> None:
    """An aim 20 m off the paddle needs joint 2 rolled to 0.69 rad (limit 0.6): the first
    hit's plan is reported (executed False, the limit in the note) and no swing is sent; the
    arm stays at the ready pose and the ball bounces off the still paddle.

    (The aim (3, 0, 1) m is not enough: it needs only q2 = 0.33 rad and is executed.)
    """
    lab.reset(0, arm_positions_rad=CONFIG.ready_pose_rad)
    port = RecordingPort(lab.port)
    plan = _first_hit(lab, port, aim=(20.0, 0.0, 1.0))
    assert plan.executed is False
    assert "joint 2" in plan.note and "position limit 0.6" in plan.note, plan.note
    assert plan.joints_rad[1] > 0.6
    assert len(port.schedules) == 1  # only the initial hold of the ready pose
    np.testing.assert_array_equal(port.schedules[0].positions_rad, READY[None, :])
    np.testing.assert_allclose(lab.truth.joint_positions_rad(), READY, atol=1e-3)
    assert lab.truth.impacts, "the ball came down"
    assert np.linalg.norm(lab.truth.impacts[0].paddle_velocity_mps) < 0.02  # paddle still


def test_controller_executes_feasible_off_centre_aim(lab: Lab) -> None:
    """Contrast: the aim (3, 0, 1) m rolls joint 2 to 0.33 rad, within limits, and is swung."""
    lab.reset(0, arm_positions_rad=CONFIG.ready_pose_rad)
    port = RecordingPort(lab.port)
    plan = _first_hit(lab, port, aim=(3.0, 0.0, 1.0))
    assert plan.executed is True and plan.note == ""
    assert 0.3 < plan.joints_rad[1] < 0.36
    assert len(port.schedules) == 2  # the hold, then the swing


@pytest.mark.parametrize("world", ["ideal", "lab1989"])
def test_servos_adaptive_step_tracks_as_the_fixed_step(world: str) -> None:
    """The adaptive step (one RK4 step per tick while the ball is away) swings the arm as the
    fixed fine step does: at the hit within 0.2 mrad on every joint, for the four hits.

    Measured max difference at the hit: 0.056 mrad (ideal), 0.113 mrad (lab1989, its joint
    friction and zero offsets); along the whole swing 0.14 and 0.29 mrad. implicitfast at 1 ms
    instead of RK4 would be 0.45-0.51 mrad off at the hit, Euler 1.6 mrad.
    """
    import dataclasses

    from juggler.world.params import load_world

    p = load_world(world)
    labs = {mode: Lab(dataclasses.replace(p, simulation=dataclasses.replace(
        p.simulation, step_mode=mode))) for mode in ("fixed", "adaptive")}
    for q_hit, qd3 in HITS:
        fixed, adaptive = (_play(labs[mode], q_hit, qd3) for mode in ("fixed", "adaptive"))
        assert np.abs(adaptive["q_hit"] - fixed["q_hit"]).max() < 2e-4, (q_hit, qd3)
