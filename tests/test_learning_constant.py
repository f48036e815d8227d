"""Tests of the constant-correction learner, the paper's equations 4-6."""

from __future__ import annotations

import numpy as np
import pytest

from juggler.learning import ConstantCorrectionLearner, HitRecord, HitState

TARGET = (0.0, 0.0, 1.0)
FIRST_HIT = HitState(1, (0.0, 0.0), (0.0, 0.0, -1.5))

# The paper's Figure 2: averaged results of the first three iterations, and the aims they led to.
FIGURE_2_RESULTS = [(-0.26, 0.46, 1.21), (0.15, -0.23, 1.12), (-0.02, -0.07, 1.00)]
FIGURE_2_AIMS = [(0.0, 0.0, 1.0), (0.26, -0.46, 0.79), (0.11, -0.23, 0.67), (0.13, -0.16, 0.67)]


Vector = tuple[float, float, float]


def _record(result: Vector, *, aim: Vector = TARGET, target: Vector = TARGET) -> HitRecord:
    return HitRecord(FIRST_HIT, target, aim, result)


def test_constant_correction_reproduces_the_papers_figure_2() -> None:
    learner = ConstantCorrectionLearner()
    aims = [learner.propose_aim(TARGET, FIRST_HIT)]
    for result in FIGURE_2_RESULTS:
        learner.update(_record(result, aim=tuple(aims[-1])))
        aims.append(learner.propose_aim(TARGET, FIRST_HIT))
    np.testing.assert_allclose(aims, FIGURE_2_AIMS, rtol=0, atol=1e-12)
    assert learner.iterations_ == 3
    np.testing.assert_allclose(learner.correction_, [-0.13, 0.16, 0.33], rtol=0, atol=1e-12)


def test_constant_correction_proposes_target_minus_initial_correction_before_any_update() -> None:
    assert np.array_equal(ConstantCorrectionLearner().propose_aim(TARGET, FIRST_HIT), TARGET)
    # The paper started the second hit from the first hit's learned aim (0.13, -0.16, 0.67).
    learner = ConstantCorrectionLearner(initial_correction=(-0.13, 0.16, 0.33))
    np.testing.assert_allclose(learner.propose_aim(TARGET, FIRST_HIT), [0.13, -0.16, 0.67])
    assert learner.iterations_ == 0


def test_constant_correction_averaging_equals_one_trial_at_the_mean() -> None:
    mean = np.array([-0.26, 0.46, 1.21])
    spread = np.array(
        [
            [0.05, -0.02, 0.01],
            [-0.05, 0.02, 0.0],
            [0.1, 0.1, -0.03],
            [-0.07, -0.1, 0.02],
            [-0.03, 0.0, 0.0],
        ]
    )
    assert np.allclose(spread.mean(axis=0), 0.0)
    averaged = ConstantCorrectionLearner(trials_per_iteration=5)
    for offset in spread:
        averaged.update(_record(tuple(mean + offset)))
    single = ConstantCorrectionLearner().update(_record(tuple(mean)))
    np.testing.assert_allclose(averaged.correction_, single.correction_, rtol=0, atol=1e-12)
    assert averaged.iterations_ == single.iterations_ == 1


def test_constant_correction_buffers_until_the_iteration_is_complete() -> None:
    learner = ConstantCorrectionLearner(trials_per_iteration=3)
    learner.update(_record((0.3, 0.0, 1.0))).update(_record((0.0, 0.3, 1.0)))
    assert learner.iterations_ == 0 and len(learner.pending_) == 2
    np.testing.assert_array_equal(learner.correction_, np.zeros(3))
    learner.update(_record((0.0, 0.0, 1.3)))
    assert learner.iterations_ == 1 and learner.pending_ == []
    np.testing.assert_allclose(learner.correction_, [0.1, 0.1, 0.1])


def test_constant_correction_switches_to_three_trial_averages_between_iterations() -> None:
    learner = ConstantCorrectionLearner()
    learner.update(_record((0.2, 0.0, 1.0)))
    assert learner.set_trials_per_iteration(3) is learner
    assert learner.get_params()["trials_per_iteration"] == 3
    for _ in range(3):
        learner.update(_record((-0.1, 0.0, 1.0)))
    assert learner.iterations_ == 2
    np.testing.assert_allclose(learner.correction_, [0.1, 0.0, 0.0])


def test_constant_correction_refuses_to_change_trials_mid_iteration() -> None:
    learner = ConstantCorrectionLearner(trials_per_iteration=3)
    learner.update(_record((0.2, 0.0, 1.0)))
    with pytest.raises(RuntimeError, match="while 1 of 3 trials .* are buffered"):
        learner.set_trials_per_iteration(1)
    assert learner.trials_per_iteration == 3


def test_constant_correction_refuses_mixed_targets_in_one_iteration() -> None:
    learner = ConstantCorrectionLearner(trials_per_iteration=2)
    learner.update(_record((0.2, 0.0, 1.0)))
    with pytest.raises(ValueError, match="must share a target"):
        learner.update(_record((0.2, 0.0, 1.0), target=(0.1, 0.0, 1.0)))
    assert len(learner.pending_) == 1


def test_constant_correction_uses_each_iterations_own_target() -> None:
    learner = ConstantCorrectionLearner()
    learner.update(_record((0.3, 0.0, 1.0), target=(0.1, 0.0, 1.0)))
    np.testing.assert_allclose(learner.correction_, [0.2, 0.0, 0.0])


def test_constant_correction_fit_equals_reset_then_updates() -> None:
    records = [_record(result) for result in FIGURE_2_RESULTS]
    learner = ConstantCorrectionLearner(trials_per_iteration=2)
    learner.update(_record((5.0, 5.0, 5.0)))
    learner.fit(records)
    assert learner.iterations_ == 1 and len(learner.pending_) == 1
    expected = np.mean([r.result for r in records[:2]], axis=0) - TARGET
    np.testing.assert_allclose(learner.correction_, expected)


def test_constant_correction_reset_returns_to_initial_correction() -> None:
    learner = ConstantCorrectionLearner(initial_correction=(0.1, 0.2, 0.3))
    learner.update(_record((1.0, 1.0, 1.0)))
    learner.reset()
    np.testing.assert_array_equal(learner.correction_, [0.1, 0.2, 0.3])
    assert learner.iterations_ == 0


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "3"])
def test_constant_correction_validates_trials_per_iteration(bad: object) -> None:
    message = rf"The 'trials_per_iteration' parameter must be an int >= 1\. Got {bad!r} instead\."
    with pytest.raises(ValueError, match=message):
        ConstantCorrectionLearner(trials_per_iteration=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=message):
        ConstantCorrectionLearner().set_trials_per_iteration(bad)  # type: ignore[arg-type]


def test_constant_correction_validates_initial_correction() -> None:
    with pytest.raises(ValueError, match="The 'initial_correction' parameter must be 3 finite"):
        ConstantCorrectionLearner(initial_correction=(0.0, 0.0))
