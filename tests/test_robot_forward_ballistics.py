"""Tests of the forward ballistics model against exact and noisy drag-free flights."""

from __future__ import annotations

import numpy as np
import pytest

from juggler.geometry import GRAVITY_MPS2
from juggler.robot.forward_ballistics import BallisticFit, ForwardBallistics, Landing

G = GRAVITY_MPS2
CONTACT_HEIGHT_M = 0.032
FRAME_S = 1.0 / 30.0


def _flight(times_s: np.ndarray, p0: np.ndarray, v0: np.ndarray) -> np.ndarray:
    """Exact drag-free positions from t = 0, shape (N, 3)."""
    t = times_s[:, None]
    p = p0 + v0 * t
    p[:, 2] -= 0.5 * G * times_s**2
    return p


def _typical_toss() -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """A ball thrown up 1 m above the contact plane, tracked at 30 Hz until just above it.

    Returns the sample times, positions, and the exact landing time and landing position.
    """
    p0 = np.array([0.05, -0.08, CONTACT_HEIGHT_M])
    v0 = np.array([-0.12, 0.2, np.sqrt(2.0 * G * 1.0)])
    t_land = 2.0 * v0[2] / G
    times = np.arange(0.02, t_land - 0.05, FRAME_S)
    landing = p0 + v0 * t_land
    landing[2] = CONTACT_HEIGHT_M
    return times, _flight(times, p0, v0), t_land, landing


def test_fit_recovers_exact_parabola() -> None:
    times, positions, _, _ = _typical_toss()
    fit = ForwardBallistics().fit(times, positions)
    assert fit.n_samples == times.size
    assert fit.residual_rms_m < 1e-12
    np.testing.assert_allclose(fit.position_at(times), positions, atol=1e-12)
    assert fit.t_ref_s == pytest.approx(times.mean(), abs=0.0)


def test_predict_landing_exact_parabola_to_1e9() -> None:
    times, positions, t_land, landing_true = _typical_toss()
    landing = ForwardBallistics(contact_height_m=CONTACT_HEIGHT_M).landing_from_track(
        times, positions
    )
    assert isinstance(landing, Landing)
    assert abs(landing.time_s - t_land) < 1e-9
    np.testing.assert_allclose(landing.position_m, landing_true, atol=1e-9)
    v_true = np.array([-0.12, 0.2, np.sqrt(2.0 * G) - G * t_land])
    np.testing.assert_allclose(landing.velocity_mps, v_true, atol=1e-9)
    assert landing.velocity_mps[2] < 0.0


def test_predict_landing_with_3mm_noise_within_2cm() -> None:
    times, positions, t_land, landing_true = _typical_toss()
    rng = np.random.default_rng(20240611)
    model = ForwardBallistics()
    errors = []
    for _ in range(20):
        noisy = positions + rng.normal(0.0, 0.003, positions.shape)
        landing = model.landing_from_track(times, noisy)
        assert landing is not None
        errors.append(np.linalg.norm(landing.position_m[:2] - landing_true[:2]))
        assert abs(landing.time_s - t_land) < 0.01
    assert max(errors) < 0.02
    # The noise must actually perturb the estimate, or the bound says nothing.
    assert max(errors) > 1e-4


def test_fit_residual_rms_matches_noise_level() -> None:
    times, positions, _, _ = _typical_toss()
    rng = np.random.default_rng(7)
    noisy = positions + rng.normal(0.0, 0.003, positions.shape)
    fit = ForwardBallistics().fit(times, noisy)
    # 3-D residual of isotropic 3 mm noise: about sqrt(3) * 3 mm, less the fitted dofs.
    assert 0.003 < fit.residual_rms_m < 0.0065


def test_fit_matches_lstsq_reference() -> None:
    times, positions, _, _ = _typical_toss()
    rng = np.random.default_rng(3)
    noisy = positions + rng.normal(0.0, 0.01, positions.shape)
    fit = ForwardBallistics().fit(times, noisy)
    tau = times - fit.t_ref_s
    design = np.column_stack([np.ones_like(tau), tau])
    lhs = noisy.copy()
    lhs[:, 2] += 0.5 * G * tau**2
    solution, *_ = np.linalg.lstsq(design, lhs, rcond=None)
    np.testing.assert_allclose(fit.position_m, solution[0], atol=1e-12)
    np.testing.assert_allclose(fit.velocity_mps, solution[1], atol=1e-12)


def test_ballistic_fit_apex_height_and_time() -> None:
    fit = BallisticFit(
        t_ref_s=1.0,
        position_m=np.array([0.0, 0.0, 0.5]),
        velocity_mps=np.array([0.1, 0.0, 2.0]),
        gravity_mps2=G,
        residual_rms_m=0.0,
        n_samples=10,
    )
    assert fit.apex_time_s() == pytest.approx(1.0 + 2.0 / G, abs=1e-15)
    assert fit.apex_height_m() == pytest.approx(0.5 + 4.0 / (2.0 * G), abs=1e-15)
    assert fit.position_at(fit.apex_time_s())[2] == pytest.approx(fit.apex_height_m(), abs=1e-12)
    assert fit.velocity_at(fit.apex_time_s())[2] == pytest.approx(0.0, abs=1e-12)


def test_ballistic_fit_descending_crossing_is_later_root() -> None:
    fit = BallisticFit(
        t_ref_s=0.0,
        position_m=np.zeros(3),
        velocity_mps=np.array([0.0, 0.0, 3.0]),
        gravity_mps2=G,
        residual_rms_m=0.0,
        n_samples=3,
    )
    t = fit.descending_crossing_time_s(0.2)
    assert t is not None and t > fit.apex_time_s()
    assert fit.position_at(t)[2] == pytest.approx(0.2, abs=1e-12)
    assert fit.descending_crossing_time_s(0.0) == pytest.approx(6.0 / G, abs=1e-12)


def test_ballistic_fit_descending_crossing_none_when_too_high() -> None:
    fit = BallisticFit(
        t_ref_s=0.0,
        position_m=np.zeros(3),
        velocity_mps=np.array([0.0, 0.0, 3.0]),
        gravity_mps2=G,
        residual_rms_m=0.0,
        n_samples=3,
    )
    assert fit.descending_crossing_time_s(fit.apex_height_m() + 1e-6) is None
    model = ForwardBallistics(contact_height_m=fit.apex_height_m() + 0.1)
    assert model.predict_landing(fit) is None


def test_ballistic_fit_position_at_is_vectorised() -> None:
    times, positions, _, _ = _typical_toss()
    fit = ForwardBallistics().fit(times, positions)
    assert fit.position_at(0.3).shape == (3,)
    assert fit.velocity_at(0.3).shape == (3,)
    many = np.linspace(0.0, 0.8, 7)
    assert fit.position_at(many).shape == (7, 3)
    assert fit.velocity_at(many).shape == (7, 3)
    np.testing.assert_allclose(fit.position_at(many)[4], fit.position_at(many[4]), atol=0.0)
    np.testing.assert_allclose(fit.velocity_at(many)[4], fit.velocity_at(many[4]), atol=0.0)


def test_fit_rejects_too_few_samples() -> None:
    times, positions, _, _ = _typical_toss()
    with pytest.raises(ValueError, match="at least min_samples=3 samples, got 2"):
        ForwardBallistics().fit(times[:2], positions[:2])
    # Two samples are enough when the caller allows it: two positions fix the line exactly.
    fit = ForwardBallistics(min_samples=2).fit(times[:2], positions[:2])
    assert fit.n_samples == 2
    assert fit.residual_rms_m == pytest.approx(0.0, abs=1e-12)


def test_fit_rejects_wrong_shapes() -> None:
    times, positions, _, _ = _typical_toss()
    model = ForwardBallistics()
    with pytest.raises(ValueError, match=r"positions_m must have shape \(N, 3\), got shape"):
        model.fit(times, positions[:, :2])
    with pytest.raises(ValueError, match="times_s must be 1-D"):
        model.fit(times[:, None], positions)
    with pytest.raises(ValueError, match="same number of samples, got 10 and 9"):
        model.fit(times[:10], positions[:9])


def test_fit_rejects_non_finite_and_equal_times() -> None:
    times, positions, _, _ = _typical_toss()
    model = ForwardBallistics()
    bad = positions.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="positions_m must be finite"):
        model.fit(times, bad)
    bad_times = times.copy()
    bad_times[0] = np.inf
    with pytest.raises(ValueError, match="times_s must be finite"):
        model.fit(bad_times, positions)
    with pytest.raises(ValueError, match="at least two distinct times"):
        model.fit(np.full(5, 0.1), positions[:5])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"gravity_mps2": 0.0}, "'gravity_mps2' parameter must be a finite number > 0. Got 0.0"),
        ({"contact_height_m": np.nan}, "'contact_height_m' parameter must be finite"),
        ({"min_samples": 1}, "'min_samples' parameter must be an integer >= 2. Got 1"),
        ({"min_samples": 2.5}, "'min_samples' parameter must be an integer >= 2. Got 2.5"),
    ],
)
def test_forward_ballistics_rejects_bad_parameters(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ForwardBallistics(**kwargs)


def test_forward_ballistics_arguments_are_keyword_only() -> None:
    with pytest.raises(TypeError):
        ForwardBallistics(9.81)  # type: ignore[misc]
