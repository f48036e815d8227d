"""Tests of the three-phase quintic hit trajectories."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from juggler.robot.trajectory import (
    HitTrajectory,
    JointLimits,
    PlanInfeasible,
    _bernstein_within,
    evaluate_quintic,
    plan_hit,
    quintic_coefficients,
)

# Joints two and three of the paper: joint two holds a roll angle, joint three swings through.
PLAN = {
    "q_start": [0.05, -0.3],
    "q_hit": [0.02, 0.1],
    "qd_hit": [0.0, 4.0],
    "q_end": [0.0, -0.2],
    "t_hit_s": 1.25,
    "speedup_s": 0.25,
    "contact_s": 0.02,
    "slowdown_s": 0.3,
}


def _plan(**overrides: object) -> HitTrajectory:
    return plan_hit(**{**PLAN, **overrides})


def test_quintic_coefficients_meet_boundary_conditions() -> None:
    T = 0.4
    a = quintic_coefficients(T, 0.1, -0.5, 2.0, 1.3, 0.7, -3.0)
    assert a.shape == (6,)
    q0, qd0, qdd0 = evaluate_quintic(a, 0.0)
    q1, qd1, qdd1 = evaluate_quintic(a, T)
    np.testing.assert_allclose([q0, qd0, qdd0], [0.1, -0.5, 2.0], atol=1e-12)
    np.testing.assert_allclose([q1, qd1, qdd1], [1.3, 0.7, -3.0], atol=1e-9)


def test_quintic_coefficients_match_linear_solve_reference() -> None:
    rng = np.random.default_rng(5)
    for _ in range(10):
        T = rng.uniform(0.05, 2.0)
        b = rng.normal(0.0, 2.0, 6)
        powers = np.arange(6)
        rows = [
            np.where(powers == 0, 1.0, 0.0),
            np.where(powers == 1, 1.0, 0.0),
            np.where(powers == 2, 2.0, 0.0),
            T**powers,
            powers * T ** np.maximum(powers - 1, 0),
            powers * (powers - 1) * T ** np.maximum(powers - 2, 0),
        ]
        reference = np.linalg.solve(np.array(rows), b)
        np.testing.assert_allclose(quintic_coefficients(T, *b), reference, rtol=1e-9, atol=1e-9)


def test_quintic_coefficients_broadcast_over_joints() -> None:
    a = quintic_coefficients(0.5, [0.0, 1.0, 2.0], 0.0, 0.0, [1.0, 1.0, 0.0], 0.0, 0.0)
    assert a.shape == (6, 3)
    np.testing.assert_allclose(a[:, 1], [1.0, 0.0, 0.0, 0.0, 0.0, 0.0], atol=1e-15)
    with pytest.raises(ValueError, match="duration_s must be a finite number > 0, got 0.0"):
        quintic_coefficients(0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0)


def test_plan_hit_phase_times() -> None:
    plan = _plan()
    assert plan.t_hit_s == 1.25
    assert plan.contact_start_s == pytest.approx(1.24, abs=1e-15)
    assert plan.contact_end_s == pytest.approx(1.26, abs=1e-15)
    assert plan.t_start_s == pytest.approx(0.99, abs=1e-15)
    assert plan.t_end_s == pytest.approx(1.56, abs=1e-15)
    assert plan.n_joints == 2


def test_plan_hit_reaches_hitting_state_at_t_hit() -> None:
    plan = _plan()
    q, qd, qdd = plan.evaluate(plan.t_hit_s)
    np.testing.assert_allclose(q, PLAN["q_hit"], atol=1e-12)
    np.testing.assert_allclose(qd, PLAN["qd_hit"], atol=1e-12)
    np.testing.assert_allclose(qdd, 0.0, atol=1e-12)


def test_plan_hit_starts_and_ends_at_rest() -> None:
    plan = _plan()
    for t, pose in ((plan.t_start_s, PLAN["q_start"]), (plan.t_end_s, PLAN["q_end"])):
        q, qd, qdd = plan.evaluate(t)
        np.testing.assert_allclose(q, pose, atol=1e-9)
        np.testing.assert_allclose(qd, 0.0, atol=1e-9)
        np.testing.assert_allclose(qdd, 0.0, atol=1e-9)
    # Held at rest outside the plan.
    q, qd, qdd = plan.evaluate([plan.t_start_s - 1.0, plan.t_end_s + 1.0])
    np.testing.assert_allclose(q, [PLAN["q_start"], PLAN["q_end"]], atol=0.0)
    np.testing.assert_allclose(qd, 0.0, atol=0.0)
    np.testing.assert_allclose(qdd, 0.0, atol=0.0)


def test_plan_hit_continuous_at_every_phase_boundary() -> None:
    plan = _plan()
    boundaries = [plan.t_start_s, plan.contact_start_s, plan.contact_end_s, plan.t_end_s]
    # Each side of a boundary evaluated from its own phase's formula.
    speedup_end = evaluate_quintic(plan.speedup_coefficients, plan.contact_start_s - plan.t_start_s)
    slowdown_start = evaluate_quintic(plan.slowdown_coefficients, 0.0)
    contact_start = plan.evaluate(plan.contact_start_s)
    contact_end = plan.evaluate(plan.contact_end_s)
    for left, right in ((speedup_end, contact_start), (contact_end, slowdown_start)):
        for a, b in zip(left, right, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-9)
    # And through the public evaluate just either side of each boundary.
    eps = 1e-13  # small enough that jerk * eps stays far below the tolerance
    for t in boundaries:
        before = plan.evaluate(np.array([t - eps]))
        after = plan.evaluate(np.array([t + eps]))
        for a, b in zip(before, after, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-9)


def test_plan_hit_contact_phase_is_constant_velocity() -> None:
    plan = _plan()
    t = np.linspace(plan.contact_start_s, plan.contact_end_s, 5)
    q, qd, qdd = plan.evaluate(t)
    expected = np.asarray(PLAN["q_hit"]) + np.outer(t - plan.t_hit_s, PLAN["qd_hit"])
    np.testing.assert_allclose(q, expected, atol=1e-12)
    np.testing.assert_allclose(qd, np.broadcast_to(PLAN["qd_hit"], (5, 2)), atol=0.0)
    np.testing.assert_allclose(qdd, 0.0, atol=0.0)


def test_plan_hit_velocity_is_derivative_of_position() -> None:
    plan = _plan()
    t = np.linspace(plan.t_start_s - 0.05, plan.t_end_s + 0.05, 2001)
    q, qd, qdd = plan.evaluate(t)
    np.testing.assert_allclose(np.gradient(q, t, axis=0), qd, atol=2e-3)
    np.testing.assert_allclose(np.gradient(qd, t, axis=0), qdd, atol=0.5)


def test_hit_trajectory_evaluate_shapes() -> None:
    plan = _plan()
    q, qd, qdd = plan.evaluate(1.1)
    assert q.shape == qd.shape == qdd.shape == (2,)
    q, qd, qdd = plan.evaluate(np.linspace(0.0, 2.0, 17))
    assert q.shape == qd.shape == qdd.shape == (17, 2)
    q, _, _ = plan.evaluate([])
    assert q.shape == (0, 2)
    with pytest.raises(ValueError, match=r"t_s must be a scalar or have shape \(M,\)"):
        plan.evaluate(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="t_s must be finite"):
        plan.evaluate([0.0, np.nan])


def test_hit_trajectory_scalar_evaluate_matches_vector() -> None:
    plan = _plan()
    t = np.linspace(plan.t_start_s - 0.1, plan.t_end_s + 0.1, 101)
    q, qd, qdd = plan.evaluate(t)
    for i in range(0, 101, 7):
        qs, qds, qdds = plan.evaluate(float(t[i]))
        np.testing.assert_allclose(qs, q[i], atol=1e-15)
        np.testing.assert_allclose(qds, qd[i], atol=1e-15)
        np.testing.assert_allclose(qdds, qdd[i], atol=1e-15)


def test_hit_trajectory_sample_agrees_with_evaluate() -> None:
    plan = _plan()
    t, q, qd, qdd = plan.sample(0.001)
    assert t.shape == (571,)
    assert q.shape == qd.shape == qdd.shape == (571, 2)
    assert t[0] == plan.t_start_s
    assert t[-1] == pytest.approx(plan.t_end_s, abs=1e-12)
    np.testing.assert_allclose(np.diff(t), 0.001, atol=1e-12)
    for a, b in zip((q, qd, qdd), plan.evaluate(t), strict=True):
        np.testing.assert_allclose(a, b, atol=0.0)
    np.testing.assert_allclose(qd[-1], 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="dt_s must be a finite number > 0, got -0.001"):
        plan.sample(-0.001)


def test_hit_trajectory_peaks_match_dense_sampling() -> None:
    plan = _plan()
    _, q, qd, qdd = plan.sample(1e-5)
    np.testing.assert_allclose(plan.peak_velocity_radps(), np.abs(qd).max(axis=0), rtol=1e-6)
    np.testing.assert_allclose(plan.peak_acceleration_radps2(), np.abs(qdd).max(axis=0), rtol=1e-4)
    low, high = plan.position_range_rad()
    np.testing.assert_allclose(low, q.min(axis=0), atol=1e-9)
    np.testing.assert_allclose(high, q.max(axis=0), atol=1e-9)
    # Joint three swings through: its peak speed is at least the hitting speed.
    assert plan.peak_velocity_radps()[1] >= 4.0


def test_plan_hit_within_limits_passes() -> None:
    limits = [JointLimits(position_rad=(-1.0, 1.0), velocity_radps=10.0, acceleration_radps2=500.0)]
    plan = _plan(limits=limits * 2)
    assert isinstance(plan, HitTrajectory)


@pytest.mark.parametrize(
    ("limit", "quantity", "pattern"),
    [
        (
            JointLimits(position_rad=(-1.0, 1.0), velocity_radps=3.0, acceleration_radps2=1e4),
            "velocity",
            r"joint 2: peak \|velocity\| 4\.\d+ rad/s exceeds the velocity limit 3 rad/s",
        ),
        (
            JointLimits(position_rad=(-1.0, 1.0), velocity_radps=10.0, acceleration_radps2=20.0),
            "acceleration",
            r"joint 2: peak \|acceleration\| [\d.]+ rad/s\^2 exceeds the acceleration limit 20",
        ),
        (
            JointLimits(position_rad=(-0.25, 1.0), velocity_radps=10.0, acceleration_radps2=1e4),
            "position",
            r"joint 2: position reaches -0\.3\d* rad, below the lower position limit -0\.25 rad",
        ),
        (
            JointLimits(position_rad=(-1.0, 0.1), velocity_radps=10.0, acceleration_radps2=1e4),
            "position",
            r"joint 2: position reaches 0\.\d+ rad, above the upper position limit 0\.1 rad",
        ),
    ],
)
def test_plan_hit_infeasible_names_joint_and_limit(
    limit: JointLimits, quantity: str, pattern: str
) -> None:
    loose = JointLimits(position_rad=(-1.0, 1.0), velocity_radps=10.0, acceleration_radps2=1e4)
    with pytest.raises(PlanInfeasible, match=pattern) as info:
        _plan(limits=[loose, limit])
    assert info.value.joint == 1
    assert info.value.quantity == quantity
    assert isinstance(info.value, ValueError)


def test_plan_hit_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError, match=r"qd_hit must have the same length as q_hit \(2\)"):
        _plan(qd_hit=[1.0])
    with pytest.raises(ValueError,
                       match=r"q_start must be a non-empty vector .*\(shape \(\)\)"):
        _plan(q_start=0.0)
    with pytest.raises(ValueError,
                       match=r"q_end must be a non-empty vector .*\(not finite\)"):
        _plan(q_end=[0.0, np.nan])
    with pytest.raises(ValueError, match="speedup_s must be a finite number > 0, got 0.0"):
        _plan(speedup_s=0.0)
    with pytest.raises(ValueError, match="contact_s must be a finite number >= 0, got -0.01"):
        _plan(contact_s=-0.01)
    with pytest.raises(ValueError, match=r"limits must have one entry per joint \(2\), got 1"):
        _plan(limits=[JointLimits(position_rad=(-1, 1), velocity_radps=1, acceleration_radps2=1)])
    with pytest.raises(TypeError):
        plan_hit([0.0], [0.0], [0.0], [0.0], 1.0, 0.1, 0.0, 0.1)  # type: ignore[misc]


def test_plan_hit_zero_contact_duration() -> None:
    plan = _plan(contact_s=0.0)
    q, qd, qdd = plan.evaluate(plan.t_hit_s)
    np.testing.assert_allclose(q, PLAN["q_hit"], atol=1e-12)
    np.testing.assert_allclose(qd, PLAN["qd_hit"], atol=1e-12)
    before = plan.evaluate(np.array([plan.t_hit_s - 1e-12]))
    np.testing.assert_allclose(before[1][0], PLAN["qd_hit"], atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"position_rad": (1.0, -1.0)}, "'position_rad' field must satisfy lower < upper"),
        ({"position_rad": (1.0,)}, "'position_rad' field must be a \\(lower, upper\\) pair"),
        ({"velocity_radps": 0.0}, "'velocity_radps' field must be > 0. Got 0.0"),
        ({"acceleration_radps2": np.nan}, "'acceleration_radps2' field must be > 0. Got nan"),
    ],
)
def test_joint_limits_rejects_bad_fields(kwargs: dict, message: str) -> None:
    fields = {"position_rad": (-1.0, 1.0), "velocity_radps": 1.0, "acceleration_radps2": 1.0}
    with pytest.raises(ValueError, match=message):
        JointLimits(**{**fields, **kwargs})


def _exact_within(plan: HitTrajectory, limits: list[JointLimits]) -> bool:
    low, high = plan.position_range_rad()
    speed, accel = plan.peak_velocity_radps(), plan.peak_acceleration_radps2()
    return all(lim.position_rad[0] <= low[j] and high[j] <= lim.position_rad[1]
               and speed[j] <= lim.velocity_radps and accel[j] <= lim.acceleration_radps2
               for j, lim in enumerate(limits))


@settings(max_examples=300, derandomize=True, deadline=None, database=None)
@given(q_start=st.floats(-0.5, 0.5), q_hit=st.floats(-0.5, 0.5), qd_hit=st.floats(-6.0, 6.0),
       q_end=st.floats(-0.5, 0.5), speedup=st.floats(0.05, 0.5), slowdown=st.floats(0.05, 0.5),
       position=st.floats(0.05, 1.5), speed=st.floats(0.5, 12.0), accel=st.floats(5.0, 800.0))
def test_bernstein_bound_decides_as_the_exact_ranges(q_start, q_hit, qd_hit, q_end, speedup,
                                                     slowdown, position, speed, accel) -> None:
    """The cheap limit test (Bernstein bounds, exact ranges only where they cannot clear a
    piece) accepts exactly the plans whose exact extremes keep every limit."""
    plan = plan_hit(q_start=[q_start, 0.0], q_hit=[q_hit, 0.0], qd_hit=[qd_hit, 0.0],
                    q_end=[q_end, 0.0], t_hit_s=1.0, speedup_s=speedup, contact_s=0.01,
                    slowdown_s=slowdown)
    limits = [JointLimits((-position, position), speed, accel),
              JointLimits((-0.01, 0.01), 8.0, 250.0)]  # a joint that never moves, as lab1989's 1
    assert _bernstein_within(plan, limits) == _exact_within(plan, limits)
