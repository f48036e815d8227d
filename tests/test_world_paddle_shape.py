"""The paddle's shape: a warped (curved) surface and a rim that bounces deader than the centre.

A ball dropped straight onto the still paddle at (x, y) meets the surface's tangent plane
there. On a surface of height c y^2 / 2 the plane is tilted by a = atan(c y) about x, so a
frictionless bounce leaves with its tangential velocity kept and its normal one reversed and
scaled by e:  v_out = v_in - (1 + e) (v_in . n) n,  n = (0, -sin a, cos a).
The rim's loss lowers e to e - loss (x^2 + y^2) / half^2.
A Gaussian bump h = a exp(-|p - c|^2 / (2 w^2)) met on its flank at x = c_x - w has the slope
s = (a / w) exp(-1/2) along x: the normal tilts by t = atan(s) about y (towards -x), and a
ball dropped straight down leaves at v_x / v_z = -(1 + e) tan t / (e - tan^2 t).
Restitution that falls with impact speed: e(v) = e0 - k (|v_n| - v0) (Cross 1999).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from juggler.world.lab import Impact, Lab
from juggler.world.params import WorldFileError, apply_overrides, load_world

G = 9.81
CURVATURE = 0.5  # 1/m: exaggerated so that the tilt is large next to the contact's own error


def _world(**paddle: object) -> Lab:
    p = load_world("ideal")
    return Lab(dataclasses.replace(p, paddle=dataclasses.replace(p.paddle, **paddle)))


def _drop_at(lab: Lab, x: float, y: float, speed_mps: float = 4.0) -> Impact:
    lab.reset(0)
    b = lab.physics.ball_qpos
    lab.data.qpos[b:b + 3] = (x, y, lab.params.ball_radius_m + 0.05 + speed_mps**2 / (2 * G))
    while lab.tick < 3000 and not (
            lab.truth.impacts and lab.truth.impacts[0].outgoing_velocity_mps is not None):
        lab.run_ticks(1, cameras=False)
    assert lab.truth.impacts and lab.truth.impacts[0].outgoing_velocity_mps is not None
    return lab.truth.impacts[0]


@pytest.mark.parametrize("y", [-0.15, -0.05, 0.1, 0.2])
def test_warped_paddle_bounces_off_its_tangent_plane(y: float) -> None:
    """Concave along y: a drop at y > 0 is sent back towards -y, at the tangent plane's angle
    within 3 % (the plane's tilt is atan(c y)); x is untouched."""
    lab = _world(surface_curvature_per_m=(0.0, CURVATURE))
    impact = _drop_at(lab, 0.0, y)
    a = math.atan(CURVATURE * y)
    assert impact.tilt_rad == pytest.approx((a, 0.0), abs=2e-3)
    e = lab.params.paddle.restitution
    n = np.array([0.0, -math.sin(a), math.cos(a)])
    v_in = impact.incoming_velocity_mps
    expected = v_in - (1 + e) * (v_in @ n) * n
    v_out = impact.outgoing_velocity_mps
    assert np.sign(v_out[1]) == -np.sign(y)
    assert v_out[1] == pytest.approx(expected[1], rel=0.03)
    assert abs(v_out[0]) < 1e-3


def test_warped_surface_is_higher_at_the_edges() -> None:
    """The ball meets a concave paddle earlier off-centre: the surface rises by c y^2 / 2."""
    lab = _world(surface_curvature_per_m=(0.0, CURVATURE))
    y = 0.2
    z_touch = _drop_at(lab, 0.0, y).position_m[2] - lab.params.ball_radius_m
    # The ball centre is one radius from the tangent plane, along its normal.
    a = math.atan(CURVATURE * y)
    rise = 0.5 * CURVATURE * y * y + lab.params.ball_radius_m * (1 / math.cos(a) - 1)
    assert z_touch == pytest.approx(rise, abs=1e-3)


@pytest.mark.parametrize(("x", "y"), [(0.0, 0.0), (0.1, 0.0), (0.0, -0.15), (0.16, 0.16)])
def test_rim_loss_lowers_restitution_with_distance_from_centre(x: float, y: float) -> None:
    """e(x, y) = e - loss (x^2 + y^2) / half^2: the impact's coefficient and the measured
    bounce (within 2 %, the contact's own accuracy)."""
    loss = 0.1
    lab = _world(restitution=0.8, restitution_edge_loss=loss)
    impact = _drop_at(lab, x, y)
    half = 0.5 * lab.params.paddle.size_m
    expected = 0.8 - loss * (x * x + y * y) / (half * half)
    assert impact.restitution == pytest.approx(expected, abs=2e-3)
    measured = -impact.outgoing_velocity_mps[2] / impact.incoming_velocity_mps[2]
    assert measured == pytest.approx(expected, rel=0.02)


def test_flat_paddle_is_unchanged_by_the_shape_code() -> None:
    """With no warp and no rim loss the contact is the flat, uniform one: a drop at y = 0.2
    bounces straight up."""
    impact = _drop_at(_world(), 0.0, 0.2)
    assert impact.tilt_rad == (0.0, 0.0)
    assert np.abs(impact.outgoing_velocity_mps[:2]).max() < 1e-3


def test_rim_loss_that_kills_the_corners_is_refused() -> None:
    with pytest.raises(WorldFileError, match="restitution_edge_loss"):
        apply_overrides(load_world("ideal"),
                        {"paddle": {"restitution": 0.7, "restitution_edge_loss": 0.3}}, "w.toml")


def test_release_position_places_the_ball_over_that_point() -> None:
    """[release] position_m holds the ball over (x, y); on the flat ideal paddle it lands there
    (no jitter, no air) within 1 mm."""
    p = load_world("ideal")
    lab = Lab(dataclasses.replace(p, release=dataclasses.replace(p.release,
                                                                position_m=(0.1, -0.05))))
    lab.reset(0)
    while lab.tick < 2000 and not lab.truth.impacts:
        lab.run_ticks(1, cameras=False)
    np.testing.assert_allclose(lab.truth.impacts[0].position_m[:2], (0.1, -0.05), atol=1e-3)


def test_release_position_off_the_paddle_range_is_refused() -> None:
    with pytest.raises(WorldFileError, match=r"position_m = \[0.5, 0.0\]"):
        apply_overrides(load_world("ideal"), {"release": {"position_m": [0.5, 0.0]}}, "w.toml")


BUMP = (0.1, 0.0, 0.005, 0.05)  # centre x, y, amplitude, width (m): the steepest bump allowed
                                # at this width, slope 0.061 on its flank


def test_bump_flank_deflects_the_ball_by_the_normal_angle() -> None:
    """Dropped on the rising flank of a bump (one width before its centre), the ball leaves
    tilted towards -x at the analytic angle of the bounce off the tangent plane, within 3 %."""
    cx, cy, a, w = BUMP
    lab = _world(bumps=(BUMP,))
    impact = _drop_at(lab, cx - w, cy)
    slope = a / w * math.exp(-0.5)
    t = math.atan(slope)
    assert impact.tilt_rad == pytest.approx((0.0, -t), abs=1e-3)
    e = lab.params.paddle.restitution
    v_out = impact.outgoing_velocity_mps
    expected_ratio = -(1 + e) * math.tan(t) / (e - math.tan(t) ** 2)
    assert v_out[0] / v_out[2] == pytest.approx(expected_ratio, rel=0.03)
    assert abs(v_out[1]) < 1e-3
    # The ball meets the surface raised by the bump there, a exp(-1/2).
    z_touch = impact.position_m[2] - lab.params.ball_radius_m
    rise = a * math.exp(-0.5) + lab.params.ball_radius_m * (1 / math.cos(t) - 1)
    assert z_touch == pytest.approx(rise, abs=1e-3)


def test_bump_top_and_far_field_bounce_straight() -> None:
    """On the bump's top (zero slope) and far from it the bounce is straight up."""
    lab = _world(bumps=(BUMP,))
    for x in (BUMP[0], -0.15):
        v_out = _drop_at(lab, x, 0.0).outgoing_velocity_mps
        assert np.abs(v_out[:2]).max() < 2e-3, x


def test_dent_slopes_the_other_way() -> None:
    """A dent (amplitude < 0) on the same spot sends the ball towards +x, as much."""
    cx, cy, a, w = BUMP
    v_bump = _drop_at(_world(bumps=(BUMP,)), cx - w, cy).outgoing_velocity_mps
    v_dent = _drop_at(_world(bumps=((cx, cy, -a, w),)), cx - w, cy).outgoing_velocity_mps
    assert v_dent[0] == pytest.approx(-v_bump[0], rel=0.03)


def test_bump_slope_matches_finite_differences() -> None:
    """The surface's analytic gradient (two overlapping bumps) against central differences."""
    bumps = ((0.05, -0.02, 0.004, 0.06), (-0.03, 0.04, -0.003, 0.04))
    surface = _world(bumps=bumps).surface
    h = 1e-6
    for x, y in [(0.0, 0.0), (0.08, -0.05), (-0.05, 0.06)]:
        _, sx, sy = surface.bump_height_and_slope(x, y)
        fx = (surface.bump_height_and_slope(x + h, y)[0]
              - surface.bump_height_and_slope(x - h, y)[0]) / (2 * h)
        fy = (surface.bump_height_and_slope(x, y + h)[0]
              - surface.bump_height_and_slope(x, y - h)[0]) / (2 * h)
        assert (sx, sy) == pytest.approx((fx, fy), abs=1e-7)


@pytest.mark.parametrize("bumps", [[[0.0, 0.0, 0.006, 0.05]], [[0.0, 0.0, 0.004, 0.01]],
                                   [[0.0, 0.0, 0.004]], [[0.0, 0.0, 0.001, 0.05]] * 17])
def test_bumps_out_of_range_are_refused(bumps: list) -> None:
    with pytest.raises(WorldFileError, match=r"w.toml: \[paddle\]: bumps = "):
        apply_overrides(load_world("ideal"), {"paddle": {"bumps": bumps}}, "w.toml")


SPEED_SLOPE = 0.03  # s/m: exaggerated (tennis balls lose ~0.005-0.01 per m/s) to stand clear
                    # of the contact's own +-1 % accuracy


def test_restitution_falls_with_impact_speed() -> None:
    """Drops from two heights (impact ~5.5 and ~3.2 m/s) bounce with e0 - k (|v_n| - v0): the
    impact's coefficient to 0.002 and the measured bounce within 2 % (the contact's own
    accuracy, as for a constant e); the slower bounce is livelier by 0.07, four times that.
    Measured: 0.7581 against 0.7473 at 5.49 m/s, 0.8218 against 0.8172 at 3.16 m/s."""
    e0 = 0.75
    lab = _world(restitution=e0, restitution_speed_slope_s_per_m=SPEED_SLOPE,
                 restitution_reference_speed_mps=5.4)
    measured = []
    for speed_mps in (5.4, 3.0):
        impact = _drop_at(lab, 0.0, 0.0, speed_mps=speed_mps)
        v_in = -impact.incoming_velocity_mps[2]
        assert v_in == pytest.approx(speed_mps, rel=0.06)  # _drop_at falls 5 cm further
        expected = e0 - SPEED_SLOPE * (v_in - 5.4)
        assert impact.restitution == pytest.approx(expected, abs=2e-3)
        measured.append(impact.outgoing_velocity_mps[2] / v_in)
        assert measured[-1] == pytest.approx(expected, rel=0.02)
    assert measured[1] - measured[0] > 0.05


def test_speed_dependent_restitution_is_clipped_to_the_allowed_range() -> None:
    """A slow impact on a steep law stays within RESTITUTION_RANGE (0.95 at most)."""
    lab = _world(restitution=0.9, restitution_speed_slope_s_per_m=0.05,
                 restitution_reference_speed_mps=10.0)
    assert _drop_at(lab, 0.0, 0.0, speed_mps=3.0).restitution == pytest.approx(0.95)
