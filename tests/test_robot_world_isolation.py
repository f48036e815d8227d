"""The robot juggles on what a real lab would give it, and records only what it knows.

The controller is run on a strict proxy of ``lab.port`` that offers exactly the
``RobotPort`` members and raises on anything else (so not even the port's private link to the
lab is reachable), while every public member of the lab's ``GroundTruth`` is booby-trapped for
the duration of the run. The robot still juggles. Its logs (``HitLog``/``HitPlan``/
``HitRecord``) hold only plain numbers of its own making: its plan and its measured result.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from juggler import task
from juggler.interface import CameraFrame, EncoderReading, RobotPort
from juggler.learning import HitRecord, HitState
from juggler.robot.config import RobotConfig
from juggler.robot.controller import HitLog, HitPlan, JugglingController
from juggler.world.ground_truth import GroundTruth
from juggler.world.lab import Lab

PORT_MEMBERS = frozenset({"control_period_s", "tick", "read_encoders", "schedule", "advance",
                          "advance_until_frame"})
HITS = 3


class RobotReachedTooFar(AssertionError):
    """The robot asked for something a real lab would not give it."""


class StrictPort:
    """Only the RobotPort members, forwarded to the wrapped port; anything else raises."""

    __slots__ = ("_wrapped", "_used")

    def __init__(self, port: RobotPort) -> None:
        object.__setattr__(self, "_wrapped", port)
        object.__setattr__(self, "_used", set())

    def __getattribute__(self, name: str):
        if name.startswith("__") and name.endswith("__"):
            return object.__getattribute__(self, name)  # Python's own machinery (repr etc.)
        if name not in PORT_MEMBERS:
            raise RobotReachedTooFar(f"the robot asked the port for {name!r}")
        object.__getattribute__(self, "_used").add(name)
        value = getattr(object.__getattribute__(self, "_wrapped"), name)
        if name == "read_encoders":
            return _checked(value, EncoderReading)
        if name in ("advance", "advance_until_frame"):
            return _checked_frames(value)
        return value

    def __setattr__(self, name: str, value) -> None:
        raise RobotReachedTooFar(f"the robot tried to set {name!r} on the port")

    @staticmethod
    def used(port: StrictPort) -> set[str]:
        return set(object.__getattribute__(port, "_used"))


def _checked(method, kind):
    def call(*args, **kwargs):
        result = method(*args, **kwargs)
        assert type(result) is kind
        return result
    return call


def _checked_frames(method):
    def call(*args, **kwargs):
        frames = method(*args, **kwargs)
        assert all(type(f) is CameraFrame and f.image.dtype == bool for f in frames)
        return frames
    return call


@pytest.fixture(scope="module")
def strict_run(lab: Lab) -> tuple[list[HitLog], set[str]]:
    """Juggle HITS hits on the strict port with ground truth out of bounds."""
    config = RobotConfig()
    lab.reset(0, arm_positions_rad=config.ready_pose_rad)
    port = StrictPort(lab.port)
    controller = JugglingController(port, config=config)
    with pytest.MonkeyPatch.context() as patch:
        for name in [n for n in dir(GroundTruth) if not n.startswith("_")]:
            def trap(self, name=name):
                raise RobotReachedTooFar(f"ground truth {name!r} read during the run")
            patch.setattr(GroundTruth, name, property(trap))
        with pytest.raises(RobotReachedTooFar):  # the trap works
            _ = lab.truth.impacts
        controller.start()
        for _ in range(HITS):
            assert controller.observe() is not None, "the robot lost the ball"
            controller.hit(task.TARGET)
        # The next observation measures the last hit, before that ball comes down.
        last = controller.observe()
        assert last is not None and last.previous is controller.hits[-1]
    # Let it come down so that ground truth has the last hit's landing and apex too.
    lab.port.advance(500)
    return list(controller.hits), StrictPort.used(port)


def test_isolation_strict_port_refuses_everything_else(lab: Lab) -> None:
    """The proxy is strict: the port's link to the lab, the lab's members and any attribute
    writes all raise; the RobotPort members work."""
    port = StrictPort(lab.port)
    for name in ("_lab", "truth", "data", "model", "log", "reset", "_port", "_wrapped"):
        with pytest.raises(RobotReachedTooFar):
            getattr(port, name)
    with pytest.raises(RobotReachedTooFar):
        port.tick = 5
    assert port.control_period_s == lab.control_period_s
    assert isinstance(port.read_encoders(), EncoderReading)


def test_isolation_robot_juggles_on_strict_port(strict_run, lab: Lab) -> None:
    """The run completes its hits with nothing but the port: every hit executed and its
    result measured, and (checked after the run) the ball came down on the paddle each time."""
    logs, used = strict_run
    assert len(logs) == HITS
    assert all(log.plan.executed and log.result is not None for log in logs)
    assert used <= PORT_MEMBERS
    assert {"control_period_s", "tick", "schedule", "advance_until_frame"} <= used
    impacts = lab.truth.impacts
    assert len(impacts) >= HITS + 1
    assert all(lab.truth.on_paddle(i.position_m) for i in impacts[:HITS + 1])


def test_isolation_robot_results_are_its_measurements(strict_run, lab: Lab) -> None:
    """Each result is the robot's own estimate: close to ground truth (within 1 cm, 2 cm in z)
    but not a copy of it; each planned contact time likewise (within 1 ms, not equal)."""
    logs, _ = strict_run
    impacts = lab.truth.impacts
    for k, log in enumerate(logs):
        true_result = np.array([*impacts[k + 1].position_m[:2], impacts[k].apex_after_m])
        assert np.abs(log.result - true_result).max() < 0.02
        assert np.abs(log.result[:2] - true_result[:2]).max() < 0.01
        # (x is exactly 0 in both: the ideal drop and hits stay in the y-z plane.)
        assert not np.any(log.result[1:] == true_result[1:])
        assert abs(log.plan.time_s - impacts[k].time_s) < 0.001
        assert log.plan.time_s != impacts[k].time_s


HIT_PLAN_FIELDS = {"hit_index", "time_s", "state", "target", "aim", "contact_m",
                   "incoming_mps", "outgoing_mps", "joints_rad", "joint3_rate_radps",
                   "executed", "plannable", "note"}


def test_isolation_hit_log_fields_are_robot_side() -> None:
    """The record types have exactly the robot-side fields: the plan (its estimates and
    commands) and the measured result; the learner's record adds nothing else."""
    assert {f.name for f in dataclasses.fields(HitLog)} == {"plan", "result"}
    assert {f.name for f in dataclasses.fields(HitPlan)} == HIT_PLAN_FIELDS
    assert {f.name for f in dataclasses.fields(HitRecord)} == {"state", "target", "aim",
                                                              "result"}
    assert {f.name for f in dataclasses.fields(HitState)} == {"hit_index", "contact_xy_m",
                                                             "incoming_velocity_mps"}


def _leaves(value, path: str = "log"):
    """Every leaf of a log, with its path; dataclasses and tuples are opened."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            yield from _leaves(getattr(value, f.name), f"{path}.{f.name}")
    elif isinstance(value, tuple | list):
        for i, v in enumerate(value):
            yield from _leaves(v, f"{path}[{i}]")
    else:
        yield path, value


def test_isolation_hit_logs_hold_only_plain_numbers(strict_run) -> None:
    """Every leaf of the logs and of the learner's records is a plain number, a float array of
    at most 3 entries, a bool or the note string: no world object (lab, impact, frame, truth)
    is kept, and the records' task vectors are the plan's."""
    logs, _ = strict_run
    for log in logs:
        record = log.record()
        assert record is not None
        assert record.state is log.plan.state
        assert record.aim == tuple(log.plan.aim) and record.result == tuple(log.result)
        for path, leaf in [*_leaves(log), *_leaves(record, "record")]:
            if isinstance(leaf, np.ndarray):
                assert leaf.dtype == np.float64 and leaf.shape in ((3,), (2,)), path
            else:
                assert isinstance(leaf, int | float | bool | str | np.floating), (path, leaf)


def test_a_hit_that_cannot_be_planned_does_not_offer_its_ball_again(lab: Lab) -> None:
    """Driven by hand: after an aim the models cannot serve (an apex below the contact), the
    next observation is a later flight (the ball's bounce off the held paddle), not the same
    ball again; the refused hit gets that bounce as its measured result but no learner record,
    as a swing that was not executed."""
    config = RobotConfig()
    lab.reset(0, arm_positions_rad=config.ready_pose_rad)
    robot = JugglingController(lab.port, config=config)
    robot.start()
    assert robot.observe() is not None
    robot.hit(task.TARGET)
    assert robot.observe() is not None
    refused = robot.hit((0.0, 0.0, 0.01))
    assert not refused.plannable and not refused.executed
    after = robot.observe()
    assert after is not None and after.state.hit_index == 3
    assert lab.tick * lab.control_period_s > refused.time_s + config.post_hit_guard_s
    assert after.previous is robot.hits[1] and after.previous.result is not None
    assert after.previous.record() is None
    assert robot.hits[0].record() is not None


def test_the_contact_is_found_on_the_tilted_paddle(lab: Lab) -> None:
    """Aims off the centre tilt the paddle, which meets the ball earlier or later than the flat
    plane: the controller re-finds the contact on the posed paddle (CONTACT_ITERATIONS).
    Measured on the ideal world: with the re-finding, the planned contact is within 0.2 ms and
    0.6 mm of the true touch; without it, 5.7 ms and 24 mm off on the third of these hits."""
    config = RobotConfig()
    lab.reset(0, arm_positions_rad=config.ready_pose_rad)
    robot = JugglingController(lab.port, config=config)
    robot.start()
    for aim in [(0.1, 0.0, 1.0), (-0.1, 0.08, 1.0), (0.0, -0.1, 1.0)]:
        assert robot.observe() is not None
        assert robot.hit(aim).executed
    lab.port.advance(300)
    impacts = lab.truth.impacts
    assert len(impacts) >= len(robot.hits)
    for log, impact in zip(robot.hits, impacts, strict=False):
        assert abs(log.plan.time_s - impact.time_s) < 0.0005
        assert np.linalg.norm(log.plan.contact_m - impact.position_m) < 0.002
