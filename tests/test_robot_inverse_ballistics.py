"""Tests of the inverse ballistics model, round trip through forward ballistics."""

from __future__ import annotations

import numpy as np
import pytest

from juggler.geometry import GRAVITY_MPS2
from juggler.robot.forward_ballistics import ForwardBallistics
from juggler.robot.inverse_ballistics import InverseBallistics, OutgoingFlight

G = GRAVITY_MPS2
LANDING_HEIGHT_M = 0.032


@pytest.mark.parametrize(
    ("contact", "aim"),
    [
        ([0.0, 0.0, LANDING_HEIGHT_M], [0.0, 0.0, 1.0]),
        ([0.07, -0.05, 0.06], [0.0, 0.0, 0.9]),
        ([-0.1, 0.12, 0.01], [0.05, -0.03, 1.4]),
    ],
)
def test_inverse_ballistics_round_trip_through_forward_fit(contact: list, aim: list) -> None:
    contact_m = np.array(contact)
    aim_m = np.array(aim)
    flight = InverseBallistics(landing_height_m=LANDING_HEIGHT_M).outgoing_velocity(
        contact_m, aim_m
    )
    # Simulate the drag-free flight analytically and track it at 30 Hz as vision would.
    times = np.arange(0.0, flight.flight_time_s, 1.0 / 30.0)
    positions = contact_m + flight.velocity_mps * times[:, None]
    positions[:, 2] -= 0.5 * G * times**2
    forward = ForwardBallistics(contact_height_m=LANDING_HEIGHT_M)
    fit = forward.fit(times, positions)
    landing = forward.predict_landing(fit)
    assert landing is not None
    np.testing.assert_allclose(landing.position_m[:2], aim_m[:2], atol=1e-6)
    assert fit.apex_height_m() == pytest.approx(aim_m[2], abs=1e-6)
    assert landing.time_s == pytest.approx(flight.flight_time_s, abs=1e-6)
    assert fit.apex_time_s() == pytest.approx(flight.apex_time_s, abs=1e-6)


def test_inverse_ballistics_vertical_hit_from_landing_height() -> None:
    flight = InverseBallistics(landing_height_m=0.0).outgoing_velocity([0.0, 0.0, 0.0], [0, 0, 1])
    assert isinstance(flight, OutgoingFlight)
    vz = np.sqrt(2.0 * G)
    np.testing.assert_allclose(flight.velocity_mps, [0.0, 0.0, vz], atol=1e-15)
    assert flight.apex_time_s == pytest.approx(vz / G, abs=1e-15)
    # Symmetric flight: the fall takes as long as the rise.
    assert flight.flight_time_s == pytest.approx(2.0 * vz / G, abs=1e-12)


def test_inverse_ballistics_raised_contact_shortens_rise() -> None:
    model = InverseBallistics()
    low = model.outgoing_velocity([0.0, 0.0, 0.032], [0.1, 0.0, 1.0])
    high = model.outgoing_velocity([0.0, 0.0, 0.1], [0.1, 0.0, 1.0])
    assert high.velocity_mps[2] < low.velocity_mps[2]
    assert high.flight_time_s < low.flight_time_s
    assert high.velocity_mps[0] > low.velocity_mps[0]


def test_inverse_ballistics_rejects_apex_below_contact() -> None:
    with pytest.raises(ValueError, match=r"above the contact height 0\.5 m, got apex_z=0\.4 m"):
        InverseBallistics().outgoing_velocity([0.0, 0.0, 0.5], [0.0, 0.0, 0.4])


def test_inverse_ballistics_rejects_apex_below_landing_height() -> None:
    model = InverseBallistics(landing_height_m=0.3)
    with pytest.raises(ValueError, match=r"above the landing height 0\.3 m, got apex_z=0\.2 m"):
        model.outgoing_velocity([0.0, 0.0, 0.0], [0.0, 0.0, 0.2])


def test_inverse_ballistics_rejects_bad_inputs() -> None:
    model = InverseBallistics()
    with pytest.raises(ValueError,
                       match=r"contact_position_m must be 3 finite numbers\. .*\(shape \(2,\)\)"):
        model.outgoing_velocity([0.0, 0.0], [0.0, 0.0, 1.0])
    with pytest.raises(ValueError,
                       match=r"aim must be 3 finite numbers\. Got .* \(shape \(1, 3\)\)"):
        model.outgoing_velocity([0.0, 0.0, 0.0], [[0.0, 0.0, 1.0]])
    with pytest.raises(ValueError,
                       match=r"contact_position_m must be 3 finite .*\(not finite\)"):
        model.outgoing_velocity([0.0, np.nan, 0.0], [0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="'gravity_mps2' parameter must be a finite number > 0"):
        InverseBallistics(gravity_mps2=-9.81)
    with pytest.raises(ValueError, match="'landing_height_m' parameter must be finite"):
        InverseBallistics(landing_height_m=np.inf)
