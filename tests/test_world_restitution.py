"""Bounce of the ball on the paddle: the contact's restitution and the moving-paddle law.

The ideal world's ball (10 g) is light next to the paddle's effective mass at its centre
(joint-3 inertia over L^2, about 6 kg), so the paddle acts as the infinitely heavy bat of the
impact law v_out,n = -e v_in,n + (1 + e) u_n: the finite-mass correction, about m/M = 0.2 %,
is inside the tolerances below.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from juggler.interface import ServoSchedule
from juggler.world.lab import Impact, Lab
from juggler.world.params import load_world

G = 9.81


@pytest.fixture(scope="module", params=[0.75, 0.80], ids=["e0.75", "e0.80"])
def lab(request: pytest.FixtureRequest) -> Lab:
    """The ideal world with the configured restitution ``e``."""
    p = load_world("ideal")
    p = dataclasses.replace(p, paddle=dataclasses.replace(p.paddle, restitution=request.param))
    return Lab(p)


def _first_bounce(lab: Lab, max_ticks: int = 2000) -> Impact:
    while lab.tick < max_ticks and not (
            lab.truth.impacts and lab.truth.impacts[0].outgoing_velocity_mps is not None):
        lab.run_ticks(1, cameras=False)
    assert lab.truth.impacts, "no impact"
    impact = lab.truth.impacts[0]
    assert impact.outgoing_velocity_mps is not None, "the ball did not leave the paddle"
    return impact


@pytest.mark.parametrize("impact_speed_mps", [1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0])
def test_restitution_still_paddle_within_2_percent(lab: Lab, impact_speed_mps: float) -> None:
    """A straight drop on the still, level paddle bounces with e within +-2 % of the configured
    value for impact speeds 1-6 m/s (the release height sets the speed).

    Measured e/e_config - 1 (e = 0.75 | 0.80; adaptive step): 1 m/s +1.52 | +0.86 %,
    1.5 m/s +0.86 | +0.32 %, 2 m/s +1.11 | +0.55 %, 3 m/s +1.75 | +1.00 %, 4 m/s +1.33 |
    +0.70 %, 5 m/s +0.95 | +0.42 %, 6 m/s +1.59 | +0.87 % (the touch's phase on the fine
    step's grid moves single bounces by about +-0.45 %, see ``test_world_adaptive_step``).
    """
    e = lab.params.paddle.restitution
    lab.reset(0)
    # Release height for the impact speed: h = r + v^2 / (2 g) above the paddle surface.
    z = lab.physics.ball_qpos + 2
    lab.data.qpos[z] = lab.params.ball_radius_m + impact_speed_mps**2 / (2 * G)
    impact = _first_bounce(lab)
    v_in, v_out = impact.incoming_velocity_mps, impact.outgoing_velocity_mps
    assert -v_in[2] == pytest.approx(impact_speed_mps, rel=0.01)
    np.testing.assert_allclose(impact.paddle_velocity_mps, 0.0, atol=1e-3)
    measured = -v_out[2] / v_in[2]
    assert measured == pytest.approx(e, rel=0.02)
    assert abs(v_out[0]) + abs(v_out[1]) < 1e-3 * impact_speed_mps  # straight back up


@pytest.mark.parametrize("paddle_speed_mps", [0.5, 1.0, 2.0])
def test_restitution_moving_paddle_follows_impact_law(lab: Lab,
                                                      paddle_speed_mps: float) -> None:
    """The paddle, pitched up by joint 3 at a constant rate w = u / L, meets a ball falling at
    2.94 m/s while level; the ball leaves at -e v_in,n + (1 + e) u_n within 3 %.

    The arm starts at speed (its qvel set at reset) and the servo tracks the ramp q3(t) =
    w (t - 0.3 s), so the paddle centre passes the ball at t = 0.3 s, level. Normal components
    use the paddle normal at the first contact tick. Measured v_out / law - 1 (e = 0.75 |
    0.80; adaptive step): u 0.5 m/s +1.23 | +0.69 %, 1 m/s +1.39 | +0.84 %, 2 m/s +0.97 |
    +0.56 %.
    """
    e = lab.params.paddle.restitution
    dt = lab.control_period_s
    rate = paddle_speed_mps / lab.params.arm.link_length_m
    t_hit = 0.3
    q0 = -rate * t_hit
    lab.reset(0, arm_positions_rad=(0.0, 0.0, q0))
    lab.data.qvel[lab.physics.arm_dof[2]] = rate
    lab.data.qpos[lab.physics.ball_qpos + 2] = lab.params.ball_radius_m + 0.5 * G * t_hit**2
    hold = lab.data.ctrl[6:9].copy()  # the gravity feed-forward of the start pose
    n = round(2 * t_hit / dt)
    positions = np.zeros((n, 3))
    positions[:, 2] = q0 + rate * dt * np.arange(n)
    velocities = np.zeros((n, 3))
    velocities[:, 2] = rate
    lab.port.schedule(ServoSchedule(0, positions, velocities, np.tile(hold, (n, 1))))

    while not lab.truth.impacts and lab.tick < n:
        lab.run_ticks(1, cameras=False)
    assert lab.truth.impacts, "no impact"
    normal = lab.truth.paddle_normal()
    assert abs(lab.truth.joint_positions_rad()[2]) < 0.01  # roughly level at impact
    impact = _first_bounce(lab)
    assert impact.time_s == pytest.approx(t_hit, abs=0.002)

    u_n = float(normal @ impact.paddle_velocity_mps)
    v_in_n = float(normal @ impact.incoming_velocity_mps)
    v_out_n = float(normal @ impact.outgoing_velocity_mps)
    assert u_n == pytest.approx(paddle_speed_mps, rel=0.01)  # the known paddle speed
    assert v_in_n == pytest.approx(-math.sqrt(2 * G * 0.5 * G * t_hit**2), rel=0.01)
    predicted = -e * v_in_n + (1 + e) * u_n
    assert v_out_n == pytest.approx(predicted, rel=0.03)
    # The still-paddle law would be wrong by (1 + e) u: the test tells the two apart.
    assert abs(v_out_n - (-e * v_in_n)) > 0.1 * predicted


def test_the_truth_log_carries_a_drop_to_its_touch_and_its_separation() -> None:
    """A drop on the still, level ideal paddle (no air): the impact's time, touch velocity and
    separation velocity are the free fall's, to the bit of the tick's carry-over, and the
    apex after it is the separation speed's v^2 / 2g above the touch (measured: within 1e-6
    s, 1e-6 relative and 0.05 mm). The forward carry (to the touch) and the backward one (to
    the separation) were tested only through a restitution band of 2 %."""
    from juggler import geometry
    from juggler.world.lab import Lab
    from juggler.world.params import load_world

    lab = Lab(load_world("ideal"))
    lab.reset(0)
    drop_m = lab.truth.ball_position_m()[2]
    lab.run_ticks(2500, cameras=False)
    first = lab.truth.impacts[0]
    g = geometry.GRAVITY_MPS2
    fall = drop_m - first.position_m[2]
    assert first.time_s == pytest.approx(math.sqrt(2.0 * fall / g), abs=2e-6)
    assert first.incoming_velocity_mps[2] == pytest.approx(-math.sqrt(2.0 * g * fall), rel=1e-5)
    rise = first.outgoing_velocity_mps[2] ** 2 / (2.0 * g)
    assert first.apex_after_m == pytest.approx(first.position_m[2] + rise, abs=1e-4)
