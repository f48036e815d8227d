"""Forward and inverse ballistics against flights in the ideal world (no air, no spin).

Forward: the robot's own vision samples the flight at 30 Hz (frames from the port), the
drag-free least-squares fit predicts where and when the ball centre comes down to
``z = ball radius``; ground truth (``lab.truth.impacts[0]``) gives the real first touch.
Measured over the drop and three tosses: landing within 0.42 mm, time within 0.12 ms with the
whole track; with only the track the controller has when it commits (observations up to
0.26 s before landing) within 1.05 mm and 0.25 ms.

Inverse: a ball launched from just above the level, still paddle with the velocity
``InverseBallistics`` gives for an aim lands and peaks where aimed; measured within 0.04 mm
(landing x, y) and 0.25 mm (apex, the integrator's) over four aims and contact points with
the fixed step; with the adaptive step's RK4 flight 0.001 mm and 0.004 mm.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from juggler.robot.config import RobotConfig
from juggler.robot.forward_ballistics import ForwardBallistics
from juggler.robot.inverse_ballistics import InverseBallistics
from juggler.robot.vision import Vision
from juggler.world.lab import Impact, Lab

CONFIG = RobotConfig()
R = CONFIG.ball_radius_m
# How far ahead of the landing the controller commits: speed-up + half contact + margin.
LEAD_S = CONFIG.speedup_s + 0.5 * CONFIG.contact_s + CONFIG.planning_margin_s

# (name, start position or None for the solenoid's, start velocity or None)
FLIGHTS = [
    ("drop", None, None),
    ("toss_up", None, (0.3, -0.2, 1.0)),
    ("toss_offset", (0.1, 0.05, 1.2), (-0.25, 0.15, 0.5)),
    ("toss_high", (-0.2, -0.1, 1.0), (0.2, 0.2, 2.0)),
]


@pytest.fixture(scope="module")
def tracks(lab: Lab) -> dict[str, tuple[np.ndarray, np.ndarray, Impact]]:
    """Each flight as the robot saw it until the first touch, with the truth of that touch."""
    out = {}
    for name, position, velocity in FLIGHTS:
        lab.reset(0)
        if position is not None:
            lab.data.qpos[lab.physics.ball_qpos:lab.physics.ball_qpos + 3] = position
        if velocity is not None:
            lab.data.qvel[lab.physics.ball_dof:lab.physics.ball_dof + 3] = velocity
        mujoco.mj_forward(lab.model, lab.data)
        vision = Vision(CONFIG)
        times, positions = [], []
        while not lab.truth.impacts and lab.tick < 3000:
            for frame in lab.port.advance_until_frame(100):
                seen = vision.add_frame(frame)
                if seen is not None:
                    times.append(seen[0])
                    positions.append(seen[1])
        assert lab.truth.impacts, f"{name}: the ball never came down"
        impact = lab.truth.impacts[0]
        before = np.array(times) < impact.time_s
        out[name] = (np.array(times)[before], np.array(positions)[before], impact)
    return out


@pytest.mark.parametrize("name", [f[0] for f in FLIGHTS])
def test_forward_ballistics_predicts_ideal_landing_within_5mm_5ms(tracks, name: str) -> None:
    """The whole 30 Hz track up to the touch: landing point within 5 mm, time within 5 ms
    (measured <= 0.42 mm and <= 0.12 ms)."""
    times, positions, impact = tracks[name]
    assert len(times) >= 15
    landing = ForwardBallistics(contact_height_m=R).landing_from_track(times, positions)
    assert landing is not None
    assert np.linalg.norm(landing.position_m - impact.position_m) < 0.005
    assert abs(landing.time_s - impact.time_s) < 0.005
    # The incoming velocity the robot plans with is right too (measured <= 2.6 mm/s).
    assert np.linalg.norm(landing.velocity_mps - impact.incoming_velocity_mps) < 0.02


@pytest.mark.parametrize("name", [f[0] for f in FLIGHTS])
def test_forward_ballistics_committed_track_predicts_landing(tracks, name: str) -> None:
    """Only the observations the controller has when it commits, 0.26 s before the landing:
    still within 5 mm and 5 ms (measured <= 1.05 mm and <= 0.25 ms)."""
    times, positions, impact = tracks[name]
    early = times < impact.time_s - LEAD_S
    assert early.sum() >= CONFIG.min_observations
    landing = ForwardBallistics(contact_height_m=R).landing_from_track(times[early],
                                                                       positions[early])
    assert landing is not None
    assert np.linalg.norm(landing.position_m - impact.position_m) < 0.005
    assert abs(landing.time_s - impact.time_s) < 0.005


def test_forward_ballistics_drop_lands_under_the_solenoid(tracks) -> None:
    """The solenoid drop falls straight: the track is vertical at the paddle centre and the
    fit's residual is at the pixel-quantisation level (< 2 mm)."""
    times, positions, impact = tracks["drop"]
    fit = ForwardBallistics(contact_height_m=R).fit(times, positions)
    assert np.abs(fit.velocity_mps[:2]).max() < 0.005
    assert fit.residual_rms_m < 0.002
    assert np.abs(impact.position_m[:2]).max() < 1e-6


AIMS = [
    # (contact x, y on the paddle, aim (x_land, y_land, apex z))
    ((0.0, 0.0), (0.1, -0.05, 1.0)),
    ((0.0, 0.0), (0.0, 0.0, 1.0)),
    ((0.1, -0.1), (-0.1, 0.1, 0.8)),
    ((-0.05, 0.08), (0.05, -0.1, 1.3)),
]


@pytest.mark.parametrize(("contact_xy", "aim"), AIMS,
                         ids=[f"aim{a[1][0]:+.2f}{a[1][1]:+.2f}{a[1][2]:.1f}" for a in AIMS])
def test_inverse_ballistics_flight_lands_at_aim_within_5mm(lab: Lab, contact_xy, aim) -> None:
    """Launch from 1 mm above the level paddle with the inverse-ballistics velocity: the next
    touch lands within 5 mm of the aimed (x, y) and the apex is within 5 mm of the aimed
    height (measured <= 0.001 mm and <= 0.004 mm)."""
    contact = np.array([*contact_xy, R + 0.001])
    out = InverseBallistics(landing_height_m=R).outgoing_velocity(contact, aim)
    lab.reset(0)
    lab.data.qpos[lab.physics.ball_qpos:lab.physics.ball_qpos + 3] = contact
    lab.data.qvel[lab.physics.ball_dof:lab.physics.ball_dof + 3] = out.velocity_mps
    mujoco.mj_forward(lab.model, lab.data)
    apex = -np.inf
    while not lab.truth.impacts and lab.tick < 3000:
        lab.run_ticks(1, cameras=False)
        apex = max(apex, lab.truth.ball_position_m()[2])
    assert lab.truth.impacts, "the ball never came down"
    landing = lab.truth.impacts[0]
    assert np.linalg.norm(landing.position_m[:2] - np.asarray(aim[:2])) < 0.005
    assert abs(apex - aim[2]) < 0.005
    # It comes down when inverse ballistics said it would (within 2 ticks).
    assert landing.time_s == pytest.approx(out.flight_time_s, abs=0.002)
