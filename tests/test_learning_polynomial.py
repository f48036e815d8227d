"""Tests of the state-based polynomial learner, the paper's equation 7."""

from __future__ import annotations

import json

import numpy as np
import pytest

from juggler.learning import (
    COMPONENTS,
    TERMS,
    HitRecord,
    HitState,
    NotFittedError,
    PolynomialStateLearner,
    coefficient_of_determination,
    state_features,
)
from juggler.learning.base import TooFewRecordsError
from juggler.learning.features import on_face

TARGET = np.array([0.0, 0.0, 1.0])

# The paper's fitted Δaim surfaces (section 4): rows x, y, z; columns 1, x, y, xy, x², y².
PAPER_COEFFICIENTS = np.array(
    [
        [-0.089, 0.037, -0.426, -0.772, 1.385, -0.603],
        [0.092, 0.188, -1.020, -1.812, 0.037, 7.517],
        [0.196, -0.534, 0.212, -1.648, -2.344, -2.886],
    ]
)


def _records(
    contact_xy: np.ndarray, needed: np.ndarray, *, aim: np.ndarray = TARGET
) -> list[HitRecord]:
    """Records hit with ``aim`` whose correction needed (result - aim) is ``needed``."""
    return [
        HitRecord(
            HitState(2, tuple(xy), (0.0, 0.0, -1.0)), tuple(TARGET), tuple(aim), tuple(aim + v)
        )
        for xy, v in zip(contact_xy, needed, strict=True)
    ]


def _paper_surface_records(n: int, noise_m: float, seed: int) -> list[HitRecord]:
    rng = np.random.default_rng(seed)
    contact_xy = rng.uniform(-0.25, 0.25, size=(n, 2))
    needed = state_features(contact_xy) @ PAPER_COEFFICIENTS.T
    needed += rng.normal(0.0, noise_m, size=needed.shape)
    return _records(contact_xy, needed)


def _r2_by_hand(records: list[HitRecord], coefficients: np.ndarray) -> np.ndarray:
    """R² = 1 - SS_res / SS_tot, written out term by term, independently of the module."""
    r2 = []
    for c in range(3):
        observed = np.array([r.result[c] - r.aim[c] for r in records])
        b = coefficients[c]
        predicted = np.array(
            [
                b[0] + b[1] * x + b[2] * y + b[3] * x * y + b[4] * x * x + b[5] * y * y
                for x, y in (r.state.contact_xy_m for r in records)
            ]
        )
        ss_res = sum((o - p) ** 2 for o, p in zip(observed, predicted, strict=True))
        mean = sum(observed) / len(observed)
        ss_tot = sum((o - mean) ** 2 for o in observed)
        r2.append(1.0 - ss_res / ss_tot)
    return np.array(r2)


def test_state_features_are_the_six_terms_in_order() -> None:
    assert TERMS == ("1", "x", "y", "xy", "x2", "y2")
    np.testing.assert_allclose(state_features((2.0, 3.0)), [1.0, 2.0, 3.0, 6.0, 4.0, 9.0])
    assert state_features(np.zeros((5, 2))).shape == (5, 6)
    with pytest.raises(ValueError, match=r"must have shape \(2,\) or \(n, 2\). Got \(3,\)"):
        state_features((1.0, 2.0, 3.0))


def test_polynomial_recovers_exact_coefficients_from_noiseless_data() -> None:
    learner = PolynomialStateLearner().fit(_paper_surface_records(40, 0.0, seed=1))
    np.testing.assert_allclose(learner.coefficients_, PAPER_COEFFICIENTS, rtol=0, atol=1e-10)
    np.testing.assert_allclose(learner.r2_, 1.0, rtol=0, atol=1e-12)
    assert learner.n_samples_ == 40


def test_polynomial_recovers_known_coefficients_from_noisy_data() -> None:
    # 1000 hits over +-0.25 m with 1 cm noise: standard errors are about 0.002 for the constant
    # and linear terms and 0.015-0.02 for xy, x² and y², so these bands are 4-5 sigma wide.
    learner = PolynomialStateLearner().fit(_paper_surface_records(1000, 0.01, seed=2))
    np.testing.assert_allclose(learner.coefficients_[:, :3], PAPER_COEFFICIENTS[:, :3], atol=0.01)
    np.testing.assert_allclose(learner.coefficients_[:, 3:], PAPER_COEFFICIENTS[:, 3:], atol=0.1)


def test_polynomial_r2_equals_one_minus_ss_res_over_ss_tot() -> None:
    records = _paper_surface_records(200, 0.05, seed=3)
    learner = PolynomialStateLearner().fit(records)
    expected = _r2_by_hand(records, learner.coefficients_)
    np.testing.assert_allclose(learner.r2_, expected, rtol=0, atol=1e-12)
    assert np.all((learner.r2_ > 0.0) & (learner.r2_ < 1.0))


def test_polynomial_r2_is_near_zero_for_pure_noise() -> None:
    rng = np.random.default_rng(4)
    n = 3000
    records = _records(rng.uniform(-0.25, 0.25, (n, 2)), rng.normal(0.0, 0.07, (n, 3)))
    learner = PolynomialStateLearner().fit(records)
    # Five non-constant terms fitted to noise explain about 5 / n of its variance.
    assert np.all(learner.r2_ >= 0.0)
    assert np.all(learner.r2_ < 0.01)


def test_polynomial_r2_of_a_constant_response_is_one_not_nan() -> None:
    rng = np.random.default_rng(5)
    needed = np.tile([0.1, 0.0, -0.3], (10, 1))
    learner = PolynomialStateLearner().fit(_records(rng.uniform(-0.2, 0.2, (10, 2)), needed))
    np.testing.assert_array_equal(learner.r2_, [1.0, 1.0, 1.0])
    np.testing.assert_allclose(learner.coefficients_[:, 0], [0.1, 0.0, -0.3], atol=1e-12)
    np.testing.assert_allclose(learner.coefficients_[:, 1:], 0.0, atol=1e-12)


def test_coefficient_of_determination_handles_constant_observations() -> None:
    observed = np.array([[2.0, 0.0], [2.0, 0.0], [2.0, 0.0]])
    np.testing.assert_array_equal(coefficient_of_determination(observed, observed), [1.0, 1.0])
    np.testing.assert_array_equal(coefficient_of_determination(observed, observed + 0.1), [0, 0])
    np.testing.assert_allclose(
        coefficient_of_determination([1.0, 2.0, 3.0], [1.0, 2.0, 2.0]), 1.0 - 1.0 / 2.0
    )


def test_polynomial_aim_is_target_minus_the_surface_at_the_contact_point() -> None:
    learner = PolynomialStateLearner().fit(_paper_surface_records(30, 0.0, seed=6))
    x, y = 0.1, -0.15
    expected_correction = PAPER_COEFFICIENTS @ [1.0, x, y, x * y, x * x, y * y]
    aim = learner.propose_aim(TARGET, HitState(3, (x, y), (0.0, 0.0, -1.0)))
    np.testing.assert_allclose(aim, TARGET - expected_correction, rtol=0, atol=1e-10)


def test_polynomial_learns_from_records_hit_with_a_corrected_aim() -> None:
    # After learning, aim = target - Δaim; result - aim still measures the full correction.
    rng = np.random.default_rng(7)
    contact_xy = rng.uniform(-0.2, 0.2, (20, 2))
    needed = state_features(contact_xy) @ PAPER_COEFFICIENTS.T
    records = _records(contact_xy, needed, aim=np.array([0.13, -0.16, 0.67]))
    learner = PolynomialStateLearner().fit(records)
    np.testing.assert_allclose(learner.coefficients_, PAPER_COEFFICIENTS, atol=1e-10)


def test_polynomial_online_updates_match_the_batch_fit() -> None:
    records = _paper_surface_records(15, 0.02, seed=8)
    online = PolynomialStateLearner()
    for record in records:
        online.update(record)
    batch = PolynomialStateLearner().fit(records)
    np.testing.assert_allclose(online.coefficients_, batch.coefficients_, rtol=0, atol=1e-12)
    np.testing.assert_allclose(online.r2_, batch.r2_, rtol=0, atol=1e-12)
    assert online.n_samples_ == batch.n_samples_ == 15


def test_polynomial_raises_not_fitted_until_min_records_are_in() -> None:
    records = _paper_surface_records(7, 0.0, seed=9)
    learner = PolynomialStateLearner(min_records=7)
    state = HitState(2, (0.0, 0.0), (0.0, 0.0, -1.0))
    message = r"PolynomialStateLearner is not fitted yet: call fit\(records\) with at least 7"
    for record in records[:6]:
        learner.update(record)
        with pytest.raises(NotFittedError, match=message):
            learner.propose_aim(TARGET, state)
    assert np.isnan(learner.coefficients_).all() and learner.n_samples_ == 0
    with pytest.raises(NotFittedError, match=message):
        learner.describe()
    learner.update(records[6])
    assert learner.is_fitted and learner.propose_aim(TARGET, state).shape == (3,)


def test_polynomial_fit_refuses_too_few_records_and_keeps_its_state() -> None:
    learner = PolynomialStateLearner().fit(_paper_surface_records(10, 0.0, seed=10))
    before = learner.coefficients_.copy()
    with pytest.raises(ValueError, match=r"needs at least 6 records .* Got 3\."):
        learner.fit(_paper_surface_records(3, 0.0, seed=11))
    np.testing.assert_array_equal(learner.coefficients_, before)
    assert learner.n_samples_ == 10


@pytest.mark.parametrize("bad", [5, 0, 6.0])
def test_polynomial_validates_min_records(bad: object) -> None:
    message = rf"The 'min_records' parameter must be an int >= 6\. Got {bad!r} instead\."
    with pytest.raises(ValueError, match=message):
        PolynomialStateLearner(min_records=bad)  # type: ignore[arg-type]


def test_polynomial_describe_is_json_ready_and_matches_the_fit() -> None:
    learner = PolynomialStateLearner().fit(_paper_surface_records(50, 0.05, seed=12))
    description = json.loads(json.dumps(learner.describe()))
    assert description["terms"] == list(TERMS)
    assert description["n_samples"] == 50
    for row, component in enumerate(COMPONENTS):
        assert description["coefficients"][component] == learner.coefficients_[row].tolist()
        assert description["r2"][component] == float(learner.r2_[row])


def test_polynomial_reset_forgets_records_and_surfaces() -> None:
    learner = PolynomialStateLearner().fit(_paper_surface_records(10, 0.0, seed=13))
    learner.reset()
    assert learner.records_ == [] and learner.n_samples_ == 0 and not learner.is_fitted
    assert np.isnan(learner.r2_).all()


def test_polynomial_face_only_leaves_out_hits_over_the_edge() -> None:
    """``face_only=True`` learns as if the hits over the paddle's edge were never made: the
    same surfaces as a fit to the face's records alone; the paper's default keeps them, so a
    rim hit a metre off moves its surfaces."""
    rng = np.random.default_rng(4)
    xy = rng.uniform(-0.19, 0.19, size=(30, 2))  # the whole ball within the 0.23 m half-face
    face = _records(xy, state_features(xy) @ PAPER_COEFFICIENTS.T)
    rim = _records(np.array([[0.225, 0.0], [0.0, -0.23]]), np.array([[1.0, -0.8, -0.5]] * 2))
    assert not any(on_face(r) for r in rim) and all(on_face(r) for r in face)
    mixed = face[:10] + rim + face[10:]
    only_face = PolynomialStateLearner().fit(face)
    filtered = PolynomialStateLearner(face_only=True).fit(mixed)
    np.testing.assert_array_equal(filtered.coefficients_, only_face.coefficients_)
    online = PolynomialStateLearner(face_only=True)
    for record in mixed:
        online.update(record)
    assert len(online.records_) == len(face)
    np.testing.assert_allclose(online.coefficients_, only_face.coefficients_, atol=1e-12)
    paper = PolynomialStateLearner().fit(mixed)
    assert np.max(np.abs(paper.coefficients_ - only_face.coefficients_)) > 0.1


def test_polynomial_face_only_counts_only_face_records_towards_min_records() -> None:
    rim = _records(np.array([[0.3, 0.3]] * 6), np.zeros((6, 3)))
    PolynomialStateLearner().fit(rim)  # the paper's learner takes them
    with pytest.raises(TooFewRecordsError, match="6 records on the paddle's face"):
        PolynomialStateLearner(face_only=True).fit(rim)
    with pytest.raises(ValueError, match="face_only"):
        PolynomialStateLearner(face_only="yes")
