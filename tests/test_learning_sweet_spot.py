"""The sweet-spot learner: its response-surface peak on records with a known sweet spot, its
refusal where there is none, the shift it hands its base learner, and the rim loss it reads
in the lab1989 world."""

from __future__ import annotations

import numpy as np
import pytest

from juggler.learning import (
    ConstantCorrectionLearner,
    HitRecord,
    HitState,
    LearnerSpecError,
    NoLearner,
    SweetSpotLearner,
    describe_learner,
    learner_from_description,
    make_learner,
)
from juggler.learning.sweet_spot import recoil_apex_m, surface_data, sweet_spot

TARGET = (0.0, 0.0, 1.0)
CENTRE = np.array([-0.03, 0.02])


def _records(n: int, *, curvature: float = -2.0, noise_m: float = 0.01, seed: int = 0,
             tilt: float = 0.0, ball_mass_kg: float = 0.0) -> list[HitRecord]:
    """Hits aimed at the target whose apex falls by ``-curvature |p - CENTRE|²`` (m, p in m)
    away from ``CENTRE``, plus ``tilt * x``, the arm's recoil under a ball of
    ``ball_mass_kg`` (as the robot's chain predicts it) and noise; landing x, y on target."""
    rng = np.random.default_rng(seed)
    records = []
    for k in range(n):
        p = rng.normal(0.0, 0.065, size=2)
        apex = 1.0 + curvature * np.sum((p - CENTRE) ** 2) + tilt * p[0] + rng.normal(0, noise_m)
        state = HitState(1 if k % 10 == 0 else 2, tuple(p), (0.0, 0.0, -4.6))
        recoil = recoil_apex_m(HitRecord(state, TARGET, TARGET, TARGET), ball_mass_kg)
        records.append(HitRecord(state, TARGET, TARGET, (0.0, 0.0, apex + recoil)))
    return records


def _rigid(base, **parameters) -> SweetSpotLearner:
    """The learner for records without the arm's recoil in them (``ball_mass_kg=0``)."""
    return SweetSpotLearner(base, ball_mass_kg=0.0, **parameters)


def test_sweet_spot_finds_the_peak_of_a_known_surface() -> None:
    """400 hits with 5 mm of apex noise and a 2 /m curvature: the peak is found within 5 mm
    of the true centre (its error is 1.5 mm on average over 100 seeds, 4.8 mm at most), and
    its standard error says so: over 100 seeds the error is within 3 standard errors in all
    but a few."""
    centre, se = sweet_spot(*surface_data(_records(400, noise_m=0.005)))
    assert centre is not None and np.linalg.norm(centre - CENTRE) < 0.005
    assert 0.0005 < se < 0.005
    within = 0
    for seed in range(100):
        centre, se = sweet_spot(*surface_data(_records(200, seed=seed)))
        within += np.linalg.norm(centre - CENTRE) <= 3 * se
    assert within >= 95


def test_sweet_spot_refuses_a_flat_or_convex_surface() -> None:
    """No rim loss (a flat surface, noise only) or a surface that rises towards the rim:
    no peak is trusted and the learner is its base, unshifted."""
    for curvature in (0.0, +2.0):
        learner = _rigid(ConstantCorrectionLearner()).fit(
            _records(200, curvature=curvature, seed=1))
        np.testing.assert_array_equal(learner.shift_m_, [0.0, 0.0])
        assert not learner.centre_se_m_ <= learner.max_centre_se_m
    assert sweet_spot(np.zeros((5, 2)), np.zeros(5), np.zeros(5)) == (None, float("inf"))


def test_the_target_is_moved_by_the_sweet_spot_and_the_base_learns_as_given() -> None:
    """After 400 hits the aim is the base learner's for ``target + (ĉ, 0)``; the base learner
    (a constant correction) learned the same records as it would alone."""
    records = _records(400, noise_m=0.005)
    learner = _rigid(ConstantCorrectionLearner())
    for record in records:
        learner.update(record)
    alone = ConstantCorrectionLearner()
    for record in records:
        alone.update(record)
    assert np.linalg.norm(learner.shift_m_ - CENTRE) < 0.005
    state = HitState(2, (0.0, 0.0), (0.0, 0.0, -4.6))
    moved = np.array(TARGET) + np.append(learner.shift_m_, 0.0)
    np.testing.assert_allclose(learner.propose_aim(TARGET, state),
                               alone.propose_aim(moved, state))


def test_a_base_trained_apart_is_wrapped_as_given_and_forgotten_only_by_reset() -> None:
    trained = ConstantCorrectionLearner().fit(_records(20, noise_m=0.005))
    correction = trained.correction_.copy()
    state = HitState(2, (0.0, 0.0), (0.0, 0.0, -4.6))
    learner = _rigid(trained)
    np.testing.assert_array_equal(trained.correction_, correction)
    np.testing.assert_array_equal(learner.propose_aim(TARGET, state),
                                  trained.propose_aim(TARGET, state))
    assert np.any(correction != 0.0)
    learner.reset()
    np.testing.assert_array_equal(trained.correction_, np.zeros(3))


def test_online_updates_and_fit_agree_on_the_sweet_spot() -> None:
    records = _records(120, seed=2, ball_mass_kg=0.07)
    online = SweetSpotLearner(ConstantCorrectionLearner())
    for record in records:
        online.update(record)
    refitted = SweetSpotLearner(ConstantCorrectionLearner()).fit(records)
    np.testing.assert_allclose(online.shift_m_, refitted.shift_m_)
    np.testing.assert_allclose(online.centre_m_, refitted.centre_m_)


def test_shift_waits_for_min_records_and_stays_in_the_trust_region() -> None:
    records = _records(200)
    learner = _rigid(ConstantCorrectionLearner(), min_records=50).fit(records[:49])
    np.testing.assert_array_equal(learner.shift_m_, [0.0, 0.0])
    small = _rigid(ConstantCorrectionLearner(), max_shift_m=0.01).fit(records)
    assert np.linalg.norm(small.shift_m_) == pytest.approx(0.01)
    np.testing.assert_allclose(small.shift_m_ / 0.01,
                               small.centre_m_ / np.linalg.norm(small.centre_m_))


def test_a_tilted_surface_moves_the_estimate_as_its_docstring_says() -> None:
    """A term linear in x (an effect other than the rim) moves the peak by tilt / (2 |k|)
    along x: the stated limit of the method, checked with tilt 0.04, k = -2 (10 mm)."""
    records = _records(400, tilt=0.04, noise_m=0.002)
    learner = _rigid(ConstantCorrectionLearner()).fit(records)
    np.testing.assert_allclose(learner.centre_m_, CENTRE + [0.04 / 4.0, 0.0], atol=0.002)


def test_parameters_are_checked_and_the_base_round_trips_by_name() -> None:
    with pytest.raises(LearnerSpecError, match="min_records.*>= 8"):
        make_learner("sweetspot", min_records=3)
    with pytest.raises(LearnerSpecError, match="max_shift_m"):
        make_learner("sweetspot", max_shift_m=-0.1)
    with pytest.raises(LearnerSpecError, match="'ball_mass_kg' parameter must be a finite "
                                               "float >= 0"):
        make_learner("sweetspot", ball_mass_kg=-0.07)
    assert make_learner("sweetspot", ball_mass_kg=0).ball_mass_kg == 0.0
    with pytest.raises(LearnerSpecError, match="'servo_held' parameter must be true or false"):
        make_learner("sweetspot", servo_held="yes")
    with pytest.raises(LearnerSpecError, match="Unknown learner 'nope'"):
        make_learner("sweetspot", base="nope")
    learner = make_learner("sweetspot", base="rls", min_records=20)
    rebuilt = learner_from_description(describe_learner(learner))
    assert rebuilt.base.name == "rls" and rebuilt.min_records == 20
    assert make_learner("sweetspot").base.name == "gp"


def _ideal_with(ball_mass_kg: float | None = None, **paddle) -> tuple[list[HitRecord],
                                                                      np.ndarray]:
    """Two runs of 150 hits without learning on the ideal world with lab1989's paddle tilt
    noise (so the hits spread over the paddle), ``paddle`` settings, the ball's mass (None:
    the ideal world's 10 g) and the x camera 20 mm off along x; the records, and from ground
    truth the true centre in the robot's coordinates (minus the mean of true minus predicted
    contact point, m)."""
    from juggler.experiments.juggle import juggle
    from juggler.world.params import apply_overrides, load_world

    changes = {"paddle": {"surface_tilt_std_rad": 0.009, **paddle},
               "cameras": {"pose_error_x_camera": [0.02, 0.0, 0.0, 0.0, 0.0, 0.0]}}
    if ball_mass_kg is not None:
        changes["ball"] = {"mass_kg": ball_mass_kg}
    world = apply_overrides(load_world("ideal"), changes, "test")
    rows = [row for run in juggle(world, NoLearner, runs=2, max_hits=150, seed=4)
            for row in run.rows]
    records = [row.record() for row in rows if row.record() is not None]
    offsets = [np.subtract(row.true_contact_xy_m, row.state.contact_xy_m) for row in rows
               if row.executed and row.true_contact_xy_m is not None]
    return records, -np.mean(offsets, axis=0)


def test_in_a_world_with_a_rim_loss_the_learner_finds_the_true_centre() -> None:
    """lab1989's rim loss on the ideal world, seen through a camera 20 mm off: the true
    centre lies 20 mm off in the robot's coordinates, and the learner's sweet spot (told the
    world's 10 g ball) is there within a quarter of that, 5 mm; without the rim loss it
    finds no peak it trusts and does not move the target.

    The bound was 3 mm, from one machine's 0.1 mm in x and 1.1 mm in y. The same seed's runs
    on other numerics (MuJoCo 4.0.1 and 4.1.0; OpenBLAS's Haswell, Sandybridge, Nehalem and
    Prescott kernels, ``juggler.numerics``) measured 0.1-1.9 mm in x and 1.5-3.6 mm in y:
    a bias of about 2 mm in y that the learner's own standard error (~1 mm) does not cover.
    With ideal's version 3 (its restitution setting 0.704, was 0.72) the pinned numerics
    measure 1.5 mm in x and 0.2 mm in y, the standard error 0.9 mm."""
    records, truth = _ideal_with(restitution_edge_loss=0.085)
    assert abs(truth[0] + 0.02) < 0.002  # the camera's error, as ground truth sees it
    learner = SweetSpotLearner(NoLearner(), ball_mass_kg=0.01).fit(records)
    assert learner.centre_se_m_ < 0.003
    np.testing.assert_allclose(learner.shift_m_, truth, atol=0.005)
    flat, _ = _ideal_with(restitution_edge_loss=0.0)
    unmoved = SweetSpotLearner(NoLearner(), ball_mass_kg=0.01).fit(flat)
    np.testing.assert_array_equal(unmoved.shift_m_, [0.0, 0.0])


def test_the_recoil_correction_takes_most_of_a_heavy_balls_bias_out_of_the_peak() -> None:
    """The same world with lab1989's 70 g ball: the arm's recoil deadens the paddle's far
    side, so the apexes' peak lies 13.4 mm short of the true centre in y. The learner's
    recoil correction (its default, the nominal 70 g ball, joint 3 held by its servo) leaves
    2.8 mm, past the centre; a free arm's recoil (``servo_held=False``) over-corrects to
    6.1 mm past, as the docstring says; x stays within 2 mm (measured 0.9 mm).

    Measured with ideal's version 3; with version 2's restitution setting (0.72) they were
    13.6, 2.2 and 5.4 mm, and x within 1 mm, the bound then."""
    records, truth = _ideal_with(ball_mass_kg=0.07, restitution_edge_loss=0.085)
    rigid = SweetSpotLearner(NoLearner(), ball_mass_kg=0.0).fit(records)
    assert truth[1] - rigid.centre_m_[1] > 0.010
    corrected = SweetSpotLearner(NoLearner()).fit(records)
    assert corrected.ball_mass_kg == 0.07 and corrected.servo_held
    assert abs(corrected.centre_m_[1] - truth[1]) < 0.004
    assert abs(corrected.centre_m_[0] - truth[0]) < 0.002
    free = SweetSpotLearner(NoLearner(), servo_held=False).fit(records)
    assert 0.004 < free.centre_m_[1] - truth[1] < 0.007  # a pin around the measured 6.1 mm
    assert free.centre_m_[1] > corrected.centre_m_[1]
    assert len(corrected.recoil_m_) == len(corrected.records_)
    assert all(-0.1 < recoil < 0.0 for recoil in corrected.recoil_m_)


def test_a_recoil_in_the_records_is_taken_out_with_the_balls_mass() -> None:
    """Synthetic records with the arm's recoil under a 70 g ball added to their apexes, as
    the robot's chain predicts it: told the mass, the learner finds the centre within 5 mm;
    taking the arm as rigid, it is pulled more than 10 mm towards joint 3 (-y). (Measured:
    0.2 mm, and 29.8 mm on this surface, whose curvature is milder than lab1989's rim.)"""
    records = _records(400, noise_m=0.005, ball_mass_kg=0.07)
    told = SweetSpotLearner(ConstantCorrectionLearner(), ball_mass_kg=0.07).fit(records)
    assert np.linalg.norm(told.centre_m_ - CENTRE) < 0.005
    rigid = _rigid(ConstantCorrectionLearner()).fit(records)
    assert CENTRE[1] - rigid.centre_m_[1] > 0.010


def test_records_without_a_first_hit_fit_the_same_surface() -> None:
    """All hits later ones (no first-hit offset to fit): the peak is still found, and the
    same records with every tenth hit a first hit give nearly the same peak."""
    records = _records(400, noise_m=0.005)
    contacts, residuals, first = surface_data(records)
    with_first, se = sweet_spot(contacts, residuals, first)
    without, se_without = sweet_spot(contacts, residuals, np.zeros(len(residuals)))
    assert without is not None and np.linalg.norm(without - CENTRE) < 0.005
    np.testing.assert_allclose(without, with_first, atol=0.001)
    assert se_without == pytest.approx(se, rel=0.05)
