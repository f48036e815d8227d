"""What the robot cannot see of its own hits (``UnseenErrors``), from ground truth.

A learner drives the robot's measured result to the target. In a miscalibrated world the
measured result is biased, and the ball meets the real paddle off its centre: invisible to the
robot, reported by evaluation. Measured here (seed 0, no learning): in the ideal world the
measurement bias is under 1 mm on every axis; in lab1989 the first hits' measured landing is
about 30 mm short of the true one in x and the apex 17 mm low.
"""

from __future__ import annotations

import numpy as np
import pytest

from juggler.experiments.juggle import summarize
from juggler.experiments.results import HitResult, UnseenErrors, millimetres
from juggler.experiments.runner import run_episode
from juggler.learning import NoLearner
from juggler.learning.records import HitState
from juggler.world.lab import Lab
from juggler.world.params import load_world

STATE = HitState(hit_index=2, contact_xy_m=(0.0, 0.0), incoming_velocity_mps=(0.0, 0.0, -4.6))


def _row(result, true_result, contact) -> HitResult:
    return HitResult(hit=2, time_s=1.0, executed=True, success=True, state=STATE,
                     target=(0.0, 0.0, 1.0), aim=(0.0, 0.0, 1.0), result=result,
                     true_result=true_result, true_contact_xy_m=contact)


def test_unseen_errors_means_rms_and_sums() -> None:
    rows = [_row((0.01, 0.0, 1.0), (0.0, 0.0, 1.02), (0.03, 0.04)),
            _row((0.03, 0.02, 1.0), (0.0, 0.0, 1.0), (-0.03, 0.0)),
            _row(None, (0.0, 0.0, 1.0), None),           # not measured, no ball met
            _row((0.5, 0.5, 0.5), (None, None, 1.0), (0.0, 0.0))]  # no next landing
    unseen = UnseenErrors.of(rows)
    assert unseen.measured_hits == 2 and unseen.contacts == 3
    assert unseen.measurement_bias_m == pytest.approx((0.02, 0.01, -0.01))
    assert unseen.contact_mean_xy_m == pytest.approx((0.0, 0.04 / 3))
    assert unseen.contact_rms_m == pytest.approx(np.sqrt((0.05**2 + 0.03**2) / 3))
    # Sums add: two halves give the whole.
    assert UnseenErrors.of(rows[:1]) + UnseenErrors.of(rows[1:]) == unseen
    empty = UnseenErrors.of([])
    assert empty.to_dict() == {"measured_hits": 0, "measurement_bias_m": None, "contacts": 0,
                               "contact_mean_xy_m": None, "contact_rms_m": None}
    assert millimetres((0.0123, -0.004)) == "(+12.3, -4.0) mm" and millimetres(None) == "-"


def test_ideal_world_measures_its_hits_without_bias(lab: Lab) -> None:
    """The ideal world is the robot's models made real: what it measures is the truth, within
    1 mm on average, and every ball met the paddle well inside its face."""
    run = run_episode(lab, NoLearner(), seed=np.random.SeedSequence(0), max_hits=15)
    unseen = UnseenErrors.of(run.rows)
    assert unseen.measured_hits >= 14 and unseen.contacts == 16
    assert np.abs(unseen.measurement_bias_m).max() < 0.001
    for row in run.rows:
        if row.true_contact_xy_m is not None:
            assert np.abs(row.true_contact_xy_m).max() < 0.1, row
    for impact in lab.truth.impacts:
        # The face frame of a paddle near its home pose: within 5 cm of the fixed frame's x, y.
        assert np.abs(np.subtract(impact.paddle_xy_m, impact.position_m[:2])).max() < 0.05
    assert summarize("ideal", 0, [run])["unseen"] == unseen.to_dict()


def test_lab1989_measurement_is_biased_where_the_robot_cannot_see() -> None:
    """lab1989's cameras and arm are miscalibrated: its measured results are off the true ones
    by centimetres in x and z (measured about -30 mm and -17 mm), the same on every run."""
    lab = Lab(load_world("lab1989"))
    rows = []
    for seed in range(8):
        rows += run_episode(lab, NoLearner(), seed=np.random.SeedSequence(seed),
                            max_hits=3).rows
    unseen = UnseenErrors.of(rows)
    assert unseen.measured_hits >= 5
    bias_x, _, bias_z = unseen.measurement_bias_m
    assert bias_x < -0.015 and bias_z < -0.008
