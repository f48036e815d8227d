"""Tests of the restitution model: its impact law and the bisector inverse."""

from __future__ import annotations

import numpy as np
import pytest

from juggler.robot.restitution import PaddleMotion, RestitutionModel

E = 0.78


def _tangential(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    return v - (v @ n) * n


def test_restitution_straight_drop_on_still_paddle() -> None:
    model = RestitutionModel(coefficient=E)
    v_out = model.outgoing_velocity([0.0, 0.0, -4.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(v_out, [0.0, 0.0, E * 4.0], atol=1e-15)


def test_restitution_moving_paddle_adds_its_speed() -> None:
    model = RestitutionModel(coefficient=E)
    # Relative to a paddle rising at 1 m/s the ball approaches at 5 m/s and leaves at 5 e.
    v_out = model.outgoing_velocity([0.3, 0.0, -4.0], [0.0, 0.0, 1.0], 1.0)
    np.testing.assert_allclose(v_out, [0.3, 0.0, 1.0 + E * 5.0], atol=1e-14)
    same = model.outgoing_velocity([0.3, 0.0, -4.0], [0.0, 0.0, 2.0], [0.0, 0.0, 1.0])
    np.testing.assert_allclose(same, v_out, atol=1e-15)


def test_restitution_straight_drop_paddle_motion() -> None:
    model = RestitutionModel(coefficient=E)
    motion = model.paddle_motion([0.0, 0.0, -4.0], [0.0, 0.0, 3.0])
    assert isinstance(motion, PaddleMotion)
    np.testing.assert_allclose(motion.normal, [0.0, 0.0, 1.0], atol=1e-15)
    assert motion.normal_speed_mps == pytest.approx((3.0 - E * 4.0) / (1.0 + E), abs=1e-15)


def test_restitution_round_trip_exact_for_equal_speeds() -> None:
    model = RestitutionModel(coefficient=E)
    v_in = np.array([0.4, -0.3, -4.2])
    speed = np.linalg.norm(v_in)
    direction = np.array([-0.2, 0.5, 3.0])
    v_out = speed * direction / np.linalg.norm(direction)
    motion = model.paddle_motion(v_in, v_out)
    achieved = model.outgoing_velocity(v_in, motion.normal, motion.velocity_mps)
    np.testing.assert_allclose(achieved, v_out, atol=1e-12)
    # Angle of incidence equals angle of reflection about the normal.
    cos_in = -(v_in @ motion.normal) / np.linalg.norm(v_in)
    cos_out = (v_out @ motion.normal) / np.linalg.norm(v_out)
    assert cos_in == pytest.approx(cos_out, abs=1e-12)


def test_restitution_round_trip_deviation_for_unequal_speeds() -> None:
    """The bisector is exact only for |v_in| = |v_out|; the model conserves tangential velocity.

    The achieved outgoing velocity then has the desired normal component and the tangential
    component of v_in, which is (|v_in| / |v_out|) times the desired one.
    """
    model = RestitutionModel(coefficient=E)
    v_in = np.array([0.3, -0.2, -4.4])
    v_out = np.array([-0.25, 0.35, 4.0])
    motion = model.paddle_motion(v_in, v_out)
    achieved = model.outgoing_velocity(v_in, motion.normal, motion.normal_speed_mps)
    n = motion.normal
    assert achieved @ n == pytest.approx(v_out @ n, abs=1e-12)
    ratio = np.linalg.norm(v_in) / np.linalg.norm(v_out)
    expected_error = (ratio - 1.0) * _tangential(v_out, n)
    np.testing.assert_allclose(achieved - v_out, expected_error, atol=1e-12)
    # About 10 % faster in than out: the error is bounded by |ratio - 1| |v_out|, and not zero.
    error = np.linalg.norm(achieved - v_out)
    assert 1e-3 < error <= abs(ratio - 1.0) * np.linalg.norm(v_out)
    assert error < 0.05


def test_restitution_normal_points_up_and_is_unit() -> None:
    model = RestitutionModel()
    rng = np.random.default_rng(11)
    for _ in range(50):
        v_in = rng.normal(0.0, 1.0, 3) - np.array([0.0, 0.0, 5.0])
        v_out = rng.normal(0.0, 1.0, 3) + np.array([0.0, 0.0, 5.0])
        v_in[2] = -abs(v_in[2])
        v_out[2] = abs(v_out[2])
        motion = model.paddle_motion(v_in, v_out)
        assert motion.normal[2] > 0.0
        assert np.linalg.norm(motion.normal) == pytest.approx(1.0, abs=1e-14)


def test_restitution_tilted_normal_for_sideways_return() -> None:
    model = RestitutionModel()
    # A ball falling straight down sent back towards -x needs a normal tilted towards -x.
    motion = model.paddle_motion([0.0, 0.0, -4.0], [-0.5, 0.0, 4.0])
    assert motion.normal[0] < 0.0
    assert motion.normal[1] == pytest.approx(0.0, abs=1e-15)


def test_restitution_rejects_ball_not_moving_down() -> None:
    model = RestitutionModel()
    with pytest.raises(ValueError, match=r"incoming_velocity_mps must be moving down \(z < 0\)"):
        model.paddle_motion([0.0, 0.0, 1.0], [0.0, 0.0, 3.0])
    with pytest.raises(ValueError, match="incoming_velocity_mps must be moving down"):
        model.paddle_motion([0.0, 0.0, 0.0], [0.0, 0.0, 3.0])
    with pytest.raises(ValueError, match=r"outgoing_velocity_mps must be moving up \(z > 0\)"):
        model.paddle_motion([0.0, 0.0, -3.0], [0.0, 0.0, 0.0])


def test_restitution_rejects_bad_vectors() -> None:
    model = RestitutionModel()
    with pytest.raises(ValueError,
                       match=r"incoming_velocity_mps must be 3 finite numbers\. Got .* \(shape "):
        model.paddle_motion([0.0, -1.0], [0.0, 0.0, 1.0])
    with pytest.raises(ValueError,
                       match=r"outgoing_velocity_mps must be 3 finite .*\(not finite\)"):
        model.paddle_motion([0.0, 0.0, -1.0], [0.0, np.inf, 1.0])
    with pytest.raises(ValueError, match="normal must be a non-zero vector"):
        model.outgoing_velocity([0.0, 0.0, -1.0], [0.0, 0.0, 0.0], 0.0)
    with pytest.raises(ValueError, match="paddle_velocity_mps must be finite"):
        model.outgoing_velocity([0.0, 0.0, -1.0], [0.0, 0.0, 1.0], np.nan)
    with pytest.raises(ValueError, match="the ball must approach the paddle"):
        model.outgoing_velocity([0.0, 0.0, -1.0], [0.0, 0.0, 1.0], -2.0)


@pytest.mark.parametrize("coefficient", [0.0, -0.5, 1.2, np.nan])
def test_restitution_rejects_bad_coefficient(coefficient: float) -> None:
    with pytest.raises(ValueError, match=r"'coefficient' parameter must be in \(0, 1\]"):
        RestitutionModel(coefficient=coefficient)


def test_restitution_accepts_perfectly_elastic_coefficient() -> None:
    model = RestitutionModel(coefficient=1.0)
    v_out = model.outgoing_velocity([0.0, 0.0, -2.0], [0.0, 0.0, 1.0], 0.0)
    np.testing.assert_allclose(v_out, [0.0, 0.0, 2.0], atol=1e-15)
