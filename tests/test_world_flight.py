"""Ball flight in the simulated lab: the drag-free parabola and the quadratic-drag apex loss."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from juggler.world.lab import Lab
from juggler.world.params import WorldParams, load_world

G = 9.81  # the parabola's gravity, written out independently of juggler.geometry


def _with_timestep(params: WorldParams, timestep_s: float) -> WorldParams:
    return dataclasses.replace(
        params, simulation=dataclasses.replace(params.simulation, timestep_s=timestep_s))


def _fly(lab: Lab, velocity_mps: tuple[float, float, float], seconds: float
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reset, give the ball ``velocity_mps`` at t = 0 and fly it; return (p0, t, p(t))."""
    lab.reset(0)
    v = lab.physics.ball_dof
    lab.data.qvel[v:v + 3] = velocity_mps
    lab.data.qvel[v + 3:v + 6] = 0.0
    p0 = lab.truth.ball_position_m()
    n = round(seconds / lab.control_period_s)
    times, positions = np.empty(n), np.empty((n, 3))
    for k in range(n):
        lab.run_ticks(1, cameras=False)
        times[k] = lab.truth.time_s
        positions[k] = lab.truth.ball_position_m()
    assert not lab.truth.impacts, "the ball touched the paddle during the flight"
    return p0, times, positions


def _parabola_error(p0: np.ndarray, v0: tuple[float, float, float], t: np.ndarray,
                    p: np.ndarray) -> np.ndarray:
    expected = p0 + np.outer(t, v0)
    expected[:, 2] -= 0.5 * G * t**2
    return p - expected


# Upward and sideways: z(1 s) = 1.5 + 4.0 - 4.905 = 0.595 m, well above the paddle.
TOSS_MPS = (0.3, -0.2, 4.0)


@pytest.fixture(scope="module")
def ideal_lab() -> Lab:
    return Lab(load_world("ideal"))


def test_flight_free_matches_parabola_within_1mm(ideal_lab: Lab) -> None:
    """Ideal world as configured: every tick of a 1 s flight within 1 mm of the parabola
    (measured 2e-14 m with the adaptive step's RK4 flight ticks; 0.49 mm with the fixed step)."""
    p0, t, p = _fly(ideal_lab, TOSS_MPS, 1.0)
    err = np.abs(_parabola_error(p0, TOSS_MPS, t, p)).max()
    assert err < 1e-3, f"max deviation from the parabola {err * 1e3:.3f} mm"


@pytest.mark.parametrize("step_mode", ["adaptive", "fixed"])
def test_flight_free_error_is_only_the_integrators(step_mode: str) -> None:
    """The only departure from the parabola is the integrator's. The adaptive step flies the
    ball with RK4, exact for constant gravity (measured 2e-14 m); the fixed step's
    semi-implicit Euler (x from the new velocity) lags by g dt t / 2 in z and is exact in x
    and y. A wrong gravity, drag leaking into the ideal world or a mis-timed clock would all
    show here."""
    params = load_world("ideal")
    lab = Lab(dataclasses.replace(params, simulation=dataclasses.replace(
        params.simulation, step_mode=step_mode)))
    p0, t, p = _fly(lab, TOSS_MPS, 1.0)
    err = _parabola_error(p0, TOSS_MPS, t, p)
    dt = lab.params.simulation.timestep_s
    np.testing.assert_allclose(err[:, :2], 0.0, atol=1e-9)
    if step_mode == "adaptive":
        np.testing.assert_allclose(err[:, 2], 0.0, atol=1e-9)
    else:
        assert np.all(np.abs(err[:, 2]) <= 0.5 * G * dt * t + 1e-6)
    v_end = lab.truth.ball_velocity_mps()
    np.testing.assert_allclose(v_end, [TOSS_MPS[0], TOSS_MPS[1], TOSS_MPS[2] - G * t[-1]],
                               atol=1e-9)
    assert v_end[2] < 0.0  # came over the top: the whole parabola was exercised


def test_flight_free_matches_parabola_within_1mm_at_finer_timestep() -> None:
    """With the fixed step forced, an eighth of a millisecond per physics step (a valid world
    value) also meets the 1 mm over 1 s requirement (max deviation 0.61 mm)."""
    params = _with_timestep(load_world("ideal"), 0.000125)
    lab = Lab(dataclasses.replace(params, simulation=dataclasses.replace(
        params.simulation, step_mode="fixed")))
    p0, t, p = _fly(lab, TOSS_MPS, 1.0)
    err = np.abs(_parabola_error(p0, TOSS_MPS, t, p)).max()
    assert err < 1e-3, f"max deviation from the parabola {err * 1e3:.3f} mm"


def _drag_world(drag: bool) -> WorldParams:
    """lab1989 with Magnus lift off; without ``drag`` also without drag (same integrator)."""
    p = load_world("lab1989")
    ball = dataclasses.replace(p.ball, magnus_coefficient=0.0,
                               drag_coefficient=p.ball.drag_coefficient if drag else 0.0)
    return dataclasses.replace(p, ball=ball)


def _apex_rise(lab: Lab, v0: float) -> float:
    """Rise of the ball centre from its release to its apex when tossed straight up at v0."""
    p0, _, p = _fly(lab, (0.0, 0.0, v0), 1.2 * v0 / G)
    assert np.all(lab.truth.ball_angular_velocity_radps() == 0.0), "the ball spins"
    assert np.abs(p[:, :2] - p0[:2]).max() < 1e-9, "the ball drifted sideways"
    return float(p[:, 2].max() - p0[2])


def test_flight_drag_apex_loss_matches_quadratic_drag() -> None:
    """A 1 m toss in lab1989's air (rho 1.2, Cd 0.5, 70 g ball, no Magnus, no spin) loses
    h0 - h of its drag-free rise, h = m/(2k) ln(1 + k v0^2/(m g)), k = rho Cd pi r^2 / 2.

    Measured (adaptive step): loss 13.58 mm against the formula's 13.54 mm (+0.3 %); a
    drag-free run of the same world falls 0.05 mm short of 1 m (the air's viscous term); the
    drag-only difference of the two runs is 13.54 mm (-0.01 %). With the fixed step the loss
    was 14.02 mm (+3.5 %), 0.49 mm of it the integrator's lag.
    """
    with_drag = _drag_world(True)
    m, r = with_drag.ball.mass_kg, with_drag.ball_radius_m
    k = 0.5 * with_drag.air.density_kgpm3 * with_drag.ball.drag_coefficient * math.pi * r * r
    h0 = 1.0
    v0 = math.sqrt(2.0 * G * h0)
    h = m / (2.0 * k) * math.log(1.0 + k * v0**2 / (m * G))
    expected_loss = h0 - h
    assert expected_loss > 0.01  # the test means something: more than a centimetre

    rise_drag = _apex_rise(Lab(with_drag), v0)
    rise_free = _apex_rise(Lab(_drag_world(False)), v0)
    assert abs(rise_free - h0) < 1e-3  # the drag-free reference is the ideal parabola
    loss = h0 - rise_drag
    assert loss == pytest.approx(expected_loss, rel=0.10)
    assert rise_free - rise_drag == pytest.approx(expected_loss, rel=0.03)
