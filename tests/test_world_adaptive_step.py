"""The adaptive physics step against the fixed fine step and a converged reference.

The adaptive step (``simulation.step_mode = "adaptive"``, the default) steps the ball's free
flight with one RK4 step per control tick (longer while the servo references are held) and
only the contact, and the last few centimetres before it, with the fine implicitfast step of
the fixed-step world. These tests hold it to the issue's bounds, on the same seeds:

- the ball's flight within 1 mm of a converged reference (RK4 at 0.05 ms);
- the bounce's measured restitution within 0.5 % of the fixed fine step's;
- camera frames on the same ticks, with the same stamps, showing the ball where it was at
  the exposure (a step overshooting an exposure tick would show it millimetres off).

Servo tracking at the hit is compared in ``test_robot_world_servos``.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from juggler.world.lab import Lab
from juggler.world.params import BUILTIN_WORLDS, WorldParams, load_world

TOSS_POSITION_M = (0.0, 0.0, 0.25)
TOSS_MPS = (0.4, -0.3, 4.0)  # up, over and down again: ~0.85 s before it reaches the paddle
SPIN_RADPS = (0.0, 20.0, 5.0)  # lab1989's Magnus lift bends the flight
FLIGHT_S = 0.84  # the ball is still ~0.1 m above the paddle, outside the fine zone
REFERENCE_STEP_S = 5e-5


def _world(name: str, mode: str, **simulation) -> WorldParams:
    p = load_world(name)
    return dataclasses.replace(p, simulation=dataclasses.replace(
        p.simulation, step_mode=mode, **simulation))


def _toss(lab: Lab) -> None:
    lab.reset(0)
    d, b, v = lab.data, lab.physics.ball_qpos, lab.physics.ball_dof
    d.qpos[b:b + 3] = TOSS_POSITION_M
    d.qvel[v:v + 3] = TOSS_MPS
    d.qvel[v + 3:v + 6] = SPIN_RADPS
    mujoco.mj_forward(lab.model, d)


def _reference_flight(name: str) -> np.ndarray:
    """Ball position after FLIGHT_S, stepped by hand with RK4 at REFERENCE_STEP_S (converged:
    halving the step changes it by less than 1e-9 m)."""
    lab = Lab(_world(name, "fixed", timestep_s=REFERENCE_STEP_S))
    _toss(lab)
    lab.model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    mujoco.mj_step(lab.model, lab.data, round(FLIGHT_S / REFERENCE_STEP_S))
    return lab.truth.ball_position_m()


def _lab_flight(name: str, mode: str) -> tuple[np.ndarray, Lab]:
    lab = Lab(_world(name, mode))
    _toss(lab)
    lab.run_ticks(round(FLIGHT_S / lab.control_period_s), cameras=False)
    assert not lab.truth.impacts
    return lab.truth.ball_position_m(), lab


@pytest.mark.parametrize("world", BUILTIN_WORLDS)
def test_adaptive_step_flight_within_1mm_of_converged_reference(world: str) -> None:
    """A 0.84 s toss (drag, spin and Magnus lift in lab1989) ends within 1 mm of the converged
    reference with the adaptive step; the fixed fine step is itself the less accurate.

    Measured (error after 0.84 s): adaptive < 0.0001 mm in both worlds; fixed step 0.81 mm
    (lab1989, implicitfast at 0.2 ms) and 0.41 mm (ideal, at 0.1 ms): semi-implicit Euler's
    lag of g dt t / 2 in z.
    """
    reference = _reference_flight(world)
    adaptive, lab = _lab_flight(world, "adaptive")
    fixed, _ = _lab_flight(world, "fixed")
    error = np.linalg.norm(adaptive - reference)
    assert error < 1e-3, f"adaptive step {error * 1e3:.4f} mm off"
    assert error < np.linalg.norm(fixed - reference)
    assert lab.fine_ticks <= 1  # the flight was stepped coarsely (the first tick is fine)


def _drop_restitution(lab: Lab, raise_m: float) -> float:
    """Measured restitution -v_out,z / v_in,z of the first bounce of seed 0's drop, released
    ``raise_m`` above the world's release height."""
    lab.reset(0)
    lab.data.qpos[lab.physics.ball_qpos + 2] += raise_m
    mujoco.mj_forward(lab.model, lab.data)
    impacts = lab.truth.impacts
    while lab.tick < 2000 and not (impacts and impacts[0].outgoing_velocity_mps is not None):
        lab.run_ticks(1, cameras=False)
        impacts = lab.truth.impacts
    assert impacts and impacts[0].outgoing_velocity_mps is not None, "no bounce"
    return float(-impacts[0].outgoing_velocity_mps[2] / impacts[0].incoming_velocity_mps[2])


RAISES_M = np.linspace(0.0, 0.002, 11)
"""Release heights over 2 mm: the touch falls at every phase of the fine step's grid (the
5.4 m/s ball covers one 0.2 ms step in ~1.1 mm)."""


@pytest.mark.parametrize("world", BUILTIN_WORLDS)
def test_adaptive_step_restitution_within_half_percent_of_fixed_step(world: str) -> None:
    """The contact is stepped exactly as in the fixed-step world, so the restitution is the
    same: averaged over the touch's phase on the fine step's grid, within 0.5 %.

    A single bounce's measured restitution depends on where between two fine steps the touch
    falls (the first step in contact starts at a penetration between 0 and v dt): over the 11
    releases, e spans 0.87 % (lab1989) and 0.95 % (ideal) peak to peak in *both* modes. The
    adaptive flight, being more exact, moves the touch by ~0.1-0.3 ms and so to another phase:
    one drop of seed 0 then differs by up to 0.59 %, which is that scatter, not a change of the
    bounce. Measured mean over the phases, adaptive / fixed - 1: lab1989 -0.04 %, ideal
    +0.06 %.
    """
    means = {}
    for mode in ("fixed", "adaptive"):
        lab = Lab(_world(world, mode))
        means[mode] = np.mean([_drop_restitution(lab, dz) for dz in RAISES_M])
    assert means["adaptive"] == pytest.approx(means["fixed"], rel=0.005)


def _frames(mode: str) -> tuple[list, list, float]:
    """A drop of seed 0 in lab1989, 0.7 s with both cameras: the frames, the ball's position
    at every exposure as the rig computed it (carried back to the exposure), and the time of
    the bounce."""
    lab = Lab(_world("lab1989", mode))
    lab.reset(0)
    seen: list[np.ndarray] = []
    sensors = lab.sensors
    expose = sensors.expose

    def spy(tick: int) -> None:
        t_exposure = sensors._next_exposure * sensors._frame_period_s
        position, velocity = lab.physics.ball_state()
        seen.append(position - velocity * (tick * lab.control_period_s - t_exposure))
        expose(tick)

    sensors.expose = spy
    frames = []
    for _ in range(70):
        frames += lab.port.advance(10)
    return frames, seen, lab.truth.impacts[0].time_s


def test_adaptive_step_frames_at_their_exposures() -> None:
    """The same frames on the same ticks as the fixed step, stamped alike, and the ball at
    each exposure of the fall within the flight's accuracy (measured max 0.48 mm, the fixed
    step's own lag; a step ending a tick late would put it ~5 mm off at impact speed). After
    the bounce the two part by the bounce's phase scatter (see the restitution test)."""
    fixed, fixed_ball, bounce_s = _frames("fixed")
    adaptive, adaptive_ball, _ = _frames("adaptive")
    assert [(f.camera, f.timestamp_s) for f in adaptive] == [
        (f.camera, f.timestamp_s) for f in fixed]
    assert len(adaptive) == 2 * 21  # 0.7 s at 30 Hz, less the latency's last frame
    falling = round(bounce_s * 30.0 - 0.5)  # exposures before the bounce
    assert falling >= 15
    offsets = np.linalg.norm(np.array(adaptive_ball[:falling]) - np.array(fixed_ball[:falling]),
                             axis=1)
    assert offsets.max() < 1e-3, offsets.max()


def test_adaptive_step_restores_the_fine_step_on_return() -> None:
    """Between calls the model carries its own options (the fine step, implicitfast), so that
    code stepping it directly, such as ``juggler bench``'s bare loop, steps it as built."""
    lab = Lab(load_world("lab1989"))
    lab.reset(0)
    lab.run_ticks(100)
    assert lab.model.opt.timestep == lab.params.simulation.timestep_s
    assert lab.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert lab.fine_ticks == 0  # the ball is still high: every tick was a flight tick


def test_fixed_step_mode_steps_every_tick_finely() -> None:
    """``simulation.step_mode = "fixed"`` forces the fixed fine step throughout."""
    lab = Lab(_world("lab1989", "fixed"))
    lab.reset(0)
    lab.run_ticks(100)
    assert lab.fine_ticks == 100


def test_flight_steps_skip_collision_detection_with_the_same_numbers() -> None:
    """A flight step runs with MuJoCo's contact pass off (the ball is too far from the paddle
    to touch within it); a lab whose flight steps keep it on gives the same state to the bit
    over a drop, a bounce and the flight after it."""
    labs = []
    for skip in (True, False):
        lab = Lab(load_world("lab1989"))
        if not skip:
            lab.physics.flight_disableflags = lab.physics.fine_disableflags
        lab.reset(4)
        lab.run_ticks(1400)  # released at 1.5 m: falls, bounces (~0.55 s), rises, falls
        labs.append(lab)
    skipping, checking = labs
    assert skipping.physics.flight_disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert len(skipping.truth.impacts) >= 1 and 0 < skipping.fine_ticks < 1400
    np.testing.assert_array_equal(skipping.data.qpos, checking.data.qpos)
    np.testing.assert_array_equal(skipping.data.qvel, checking.data.qvel)
    assert [repr(i) for i in skipping.truth.impacts] == [repr(i) for i in
                                                         checking.truth.impacts]
    # the model's own option is restored on return, for code that steps it itself
    assert skipping.model.opt.disableflags == skipping.physics.fine_disableflags


@pytest.mark.parametrize("period_s", [0.008, 0.01])
def test_adaptive_step_at_long_control_periods_bounces_as_the_fixed_step(period_s) -> None:
    """At control periods of 8-10 ms a flight tick closes up to ~90 mm: the fine zone widens
    with the period (``fine_gap_m``), so that the ball is never carried into the paddle by a
    flight tick, which looks for no contact. With a fixed 30 mm gap, 10 drops of seed 0 lost
    3 bounces at 10 ms, and at 8 ms bounced with a restitution of 0.804 (std 0.050) against
    the fixed step's 0.787 (0.005). Now: 0.788 (0.003) at both, no drop lost."""
    from juggler.experiments.drop import drop_test
    from juggler.world.lab import FINE_GAP_M, fine_gap_m

    assert fine_gap_m(0.001) == FINE_GAP_M == fine_gap_m(0.0002)
    assert fine_gap_m(period_s) == pytest.approx(FINE_GAP_M * period_s / 0.001)
    drops = {}
    for mode in ("fixed", "adaptive"):
        world = _world("lab1989", mode, control_period_s=period_s)
        world = dataclasses.replace(world, cameras=dataclasses.replace(world.cameras,
                                                                       frame_rate_hz=100.0))
        drops[mode] = drop_test(world, drops=10, seed=0)
    assert drops["fixed"].lost_drops == drops["adaptive"].lost_drops == 0
    fixed, adaptive = drops["fixed"].summary(), drops["adaptive"].summary()
    assert adaptive["restitution_mean"] == pytest.approx(fixed["restitution_mean"], rel=0.005)
    assert adaptive["restitution_std"] < 0.01


def _held_joint2_after_a_kick(world: str, mode: str, kv2: float) -> np.ndarray:
    """Joint 2's angle (true, less its zero offset) every 4 ticks over 0.4 s, after a kick
    of 0.5 rad/s with its servo holding the ready reference."""
    params = load_world(world).with_value("arm.servo_kv_nms_per_rad", (150.0, kv2, 200.0))
    lab = Lab(params.with_value("simulation.step_mode", mode))
    lab.reset(0)
    lab.data.qvel[lab.physics.arm_dof[1]] = 0.5
    angles = []
    for _ in range(100):
        lab.run_ticks(4, cameras=False)
        angles.append(lab.physics.joint_positions_rad()[1] - lab.zero_offset_rad[1])
    return np.array(angles)


@pytest.mark.parametrize(("world", "kv2"), [("ideal", 40.0), ("lab1989", 100.0)])
def test_adaptive_step_follows_a_stiffer_servo_as_the_fixed_step(world, kv2) -> None:
    """The held steps' 8 ms were sized for the built-in servos (|λ| 98 1/s): with joint 2's
    velocity gain at 40 or 100 N m s/rad (|λ| ~950 and ~2400 1/s), steps that long drifted
    the held joint by 11 and 72 mrad. The step now follows the stiffest servo
    (``servo_rate_per_s``): shorter held steps at 40 (one tick), the fixed step throughout
    at 100 (one flight tick alone would take |λ| dt to 2.4); within 10 µrad of the fixed
    step, as the built-in worlds are."""
    adaptive, fixed = (_held_joint2_after_a_kick(world, mode, kv2)
                       for mode in ("adaptive", "fixed"))
    np.testing.assert_allclose(adaptive, fixed, atol=1e-5)
    params = load_world(world).with_value("arm.servo_kv_nms_per_rad", (150.0, kv2, 200.0))
    lab = Lab(params)
    assert (lab.adaptive, lab._held_step_max_ticks) == ((True, 1) if kv2 == 40.0 else (False, 1))


def test_the_built_in_worlds_keep_their_steps() -> None:
    """The built-in servos' fastest mode allows the full 8 ms held step and the adaptive
    step: their numbers do not change."""
    for name in BUILTIN_WORLDS:
        lab = Lab(load_world(name))
        assert lab.physics.servo_rate_per_s == pytest.approx(98.15, abs=0.01)
        assert (lab.adaptive, lab._held_step_max_ticks) == (True, 8)
