"""The world's physics queries, its paddle surface's draws and its camera queue.

Each query of :class:`juggler.world.physics.Physics` is checked against the obvious
computation from MuJoCo's arrays or against a finite difference; the paddle surface's draws
are reproducible from the seed; the lab and ground truth answer through the same Physics.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from juggler.world.lab import Lab
from juggler.world.model import restitution_damping
from juggler.world.paddle_surface import MIN_CONTACT_RESTITUTION, PaddleSurface
from juggler.world.params import RESTITUTION_RANGE, load_world
from juggler.world.physics import Physics
from juggler.world.sensors import tick_at_or_after


@pytest.fixture(scope="module")
def lab() -> Lab:
    return Lab(load_world("lab1989"))


def _pose(physics: Physics, q: tuple[float, float, float], qd: tuple[float, float, float],
          ball_m: tuple[float, float, float] = (0.05, -0.04, 0.3)) -> None:
    d = physics.data
    d.qpos[physics.arm_qpos] = q
    d.qvel[physics.arm_dof] = qd
    d.qpos[physics.ball_qpos:physics.ball_qpos + 3] = ball_m
    mujoco.mj_forward(physics.model, d)


def test_physics_ball_state_is_a_copy_of_the_free_joint(lab: Lab) -> None:
    lab.reset(3)
    physics = lab.physics
    position, velocity = physics.ball_state()
    b, v = physics.ball_qpos, physics.ball_dof
    np.testing.assert_array_equal(position, physics.data.qpos[b:b + 3])
    np.testing.assert_array_equal(velocity, physics.data.qvel[v:v + 3])
    position[0] += 1.0  # a copy: the simulation is untouched
    assert physics.data.qpos[b] != position[0]
    np.testing.assert_array_equal(lab.truth.ball_position_m(), physics.ball_position_m())


def test_physics_paddle_point_velocity_matches_finite_difference(lab: Lab) -> None:
    """v = v_o + w x (p - o) for a point fixed to the paddle: the same as moving the arm along
    its joint velocities for a tiny time and differencing the point (1e-6 m/s)."""
    physics = lab.physics
    q, qd = (0.0, 0.2, -0.1), (0.0, 1.5, -2.0)
    _pose(physics, q, qd)
    origin, rotation = physics.paddle_pose()
    local = np.array([0.12, -0.07, 0.032])
    point = origin + rotation @ local
    velocity = physics.paddle_point_velocity(point)
    h = 1e-7
    moved = []
    for sign in (1.0, -1.0):
        _pose(physics, tuple(np.add(q, sign * h * np.asarray(qd))), qd)
        o, r = physics.paddle_pose()
        moved.append(o + r @ local)
    np.testing.assert_allclose(velocity, (moved[0] - moved[1]) / (2 * h), rtol=0, atol=1e-6)


def test_physics_ball_in_paddle_frame_inverts_the_pose(lab: Lab) -> None:
    physics = lab.physics
    _pose(physics, (0.0, 0.3, 0.2), (0.0, 0.0, 0.0), ball_m=(0.1, 0.05, 0.4))
    origin, rotation = physics.paddle_pose()
    local = physics.ball_in_paddle_frame()
    np.testing.assert_allclose(origin + rotation @ local, physics.ball_position_m(), atol=1e-12)


def test_physics_time_to_surface_closes_the_gap(lab: Lab) -> None:
    """Ball falling at 3 m/s onto the still, level paddle, 1.5 mm above touching: tau = gap /
    speed; clipped to the window; 0 when separating."""
    lab.reset(0, arm_positions_rad=tuple(-lab.zero_offset_rad))
    physics = lab.physics
    mujoco.mj_forward(physics.model, physics.data)
    # The contact geom carries this impact's drawn tilt: measure the gap along its normal.
    normal = physics.data.geom_xmat[physics.paddle_geom].reshape(3, 3)[:, 2]
    top = (physics.data.geom_xpos[physics.paddle_geom]
           + 0.5 * physics.paddle_thickness_m * normal)
    ball = top + (physics.ball_radius_m + 0.0015) * normal
    still = np.zeros(3)
    down = -3.0 * normal
    assert physics.time_to_surface(ball, down, still, within_s=1.0) == pytest.approx(
        0.0005, rel=1e-9)
    assert physics.time_to_surface(ball, down, still, within_s=0.0002) == 0.0002
    assert physics.time_to_surface(ball, -down, still, within_s=1.0) == 0.0
    assert physics.time_to_surface(ball, -down, still, within_s=1.0,
                                   backwards=True) == pytest.approx(0.0005, rel=1e-9)


def test_physics_contact_query_sees_the_bounce() -> None:
    """ball_touches_paddle is False in flight and True at some tick of the first bounce."""
    lab = Lab(load_world("ideal"))
    lab.reset(0)
    assert not lab.physics.ball_touches_paddle()
    seen = False
    while lab.tick < 1000 and not seen:
        lab.run_ticks(1, cameras=False)
        seen = lab.physics.ball_touches_paddle()
    assert seen and lab.truth.in_contact()


def test_physics_lab_views_are_the_physics(lab: Lab) -> None:
    """lab.model and lab.data are read-only views of lab.physics, kept for code that indexes
    them."""
    assert lab.model is lab.physics.model and lab.data is lab.physics.data
    with pytest.raises(AttributeError):
        lab.data = None  # type: ignore[misc]


def _draws(surface: PaddleSurface, seed: int, n: int) -> list[tuple[float, tuple]]:
    surface.reset(seed)
    out = []
    for _ in range(n):
        out.append((surface.restitution, surface.tilt_rad))
        surface.draw()
    return out


def test_paddle_surface_draws_reproducible_from_the_seed(lab: Lab) -> None:
    """The same seed gives the same sequence of restitutions and tilts, bit for bit; another
    seed another sequence; every draw within the allowed restitution range."""
    surface = lab.surface
    first = _draws(surface, 11, 20)
    assert _draws(surface, 11, 20) == first
    assert _draws(surface, 12, 20) != first
    assert all(RESTITUTION_RANGE[0] <= e <= RESTITUTION_RANGE[1] for e, _ in first)
    assert len({e for e, _ in first}) == 20  # lab1989 draws: they do differ


def test_paddle_surface_rim_restitution_and_floor() -> None:
    """At (x, y) the contact gets e - loss (x^2 + y^2) / half^2, never below the floor; the
    pair's damping is the one for that e."""
    p = load_world("ideal")
    p = dataclasses.replace(p, paddle=dataclasses.replace(p.paddle, restitution=0.8,
                                                          restitution_edge_loss=0.25))
    lab = Lab(p)
    surface, physics = lab.surface, lab.physics
    half = 0.5 * p.paddle.size_m
    surface.apply_at(0.5 * half, 0.0)
    assert surface.restitution == pytest.approx(0.8 - 0.25 * 0.25)
    # A draw at the bottom of the range meeting the corner: 0.3 - 0.5 < 0. Such a draw is too
    # rare to wait for, so it is set directly.
    surface._drawn_restitution = RESTITUTION_RANGE[0]
    surface.apply_at(half, half)
    assert surface.restitution == MIN_CONTACT_RESTITUTION
    assert physics.model.pair_solref[physics.ball_paddle_pair, 1] == pytest.approx(
        -restitution_damping(MIN_CONTACT_RESTITUTION, p.paddle.contact_stiffness))


def test_sensors_frames_delivered_after_latency(lab: Lab) -> None:
    """Exposure k at k / 30 s is delivered on the first tick at or after k / 30 + latency,
    stamped k / 30 + offset, both cameras together."""
    lab.reset(0)
    cams = lab.params.cameras
    frames = []
    delivered_at = []
    while len(frames) < 6:
        got = lab.port.advance_until_frame(1000)
        frames += got
        delivered_at += [lab.tick] * len(got)
    for k in range(3):
        pair = frames[2 * k:2 * k + 2]
        assert {f.camera for f in pair} == {"x", "y"}
        t_k = k / cams.frame_rate_hz
        assert all(f.timestamp_s == pytest.approx(t_k + cams.timestamp_offset_s) for f in pair)
        assert delivered_at[2 * k] == tick_at_or_after(t_k + cams.latency_s,
                                                       lab.control_period_s)


def test_sensors_tick_rounding_forgives_float_error() -> None:
    t = 0.017 + 0.002  # 0.019000000000000003: / 0.001 = 19.000000000000004
    assert t / 0.001 > 19
    assert tick_at_or_after(t, 0.001) == 19
    assert tick_at_or_after(0.0191, 0.001) == 20
    assert tick_at_or_after(0.0, 0.001) == 0
