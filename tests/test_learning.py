"""Tests of the learning package's data types, contract, registry, baseline and schedule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from juggler.learning import (
    LEARNERS,
    ByHitIndex,
    ConstantCorrectionLearner,
    HitRecord,
    HitState,
    Learner,
    LearnerSpecError,
    LookupTableLearner,
    NoLearner,
    NotFittedError,
    PolynomialStateLearner,
    make_learner,
)

TARGET = (0.0, 0.0, 1.0)


def _state(hit_index: int = 1, xy: tuple[float, float] = (0.0, 0.0)) -> HitState:
    return HitState(hit_index, xy, (0.0, 0.0, -1.5))


def _record(
    result: tuple[float, float, float],
    *,
    hit_index: int = 1,
    xy: tuple[float, float] = (0.0, 0.0),
    aim: tuple[float, float, float] = TARGET,
    target: tuple[float, float, float] = TARGET,
) -> HitRecord:
    return HitRecord(_state(hit_index, xy), target, aim, result)


def _spread_records(n: int) -> list[HitRecord]:
    """``n`` records with contact points spread over the paddle and smooth results."""
    rng = np.random.default_rng(7)
    records = []
    for hit_index, (x, y) in enumerate(rng.uniform(-0.2, 0.2, size=(n, 2)), start=1):
        result = (0.1 * x, -0.2 * y + x * y, 1.0 + 0.3 * x**2)
        records.append(_record(result, hit_index=hit_index, xy=(x, y)))
    return records


# -- records ------------------------------------------------------------------------------


def test_hit_record_stores_plain_float_tuples_and_exposes_arrays() -> None:
    record = HitRecord(
        HitState(np.int64(2), np.array([0.1, -0.2]), [0, 0, -1]),
        np.array([0.0, 0.0, 1.0]),
        [0.1, -0.1, 0.8],
        (0.3, 0.2, 1.1),
    )
    assert record.state.hit_index == 2 and type(record.state.hit_index) is int
    assert record.state.contact_xy_m == (0.1, -0.2)
    assert all(type(v) is float for v in record.target + record.aim + record.result)
    np.testing.assert_allclose(record.error, [0.3, 0.2, 0.1])
    np.testing.assert_allclose(record.correction_needed, [0.2, 0.3, 0.3])
    np.testing.assert_array_equal(record.state.contact_xy, [0.1, -0.2])


def test_hit_record_correction_needed_is_used_correction_plus_error() -> None:
    record = _record((0.05, -0.02, 0.97), aim=(0.13, -0.16, 0.67))
    used_correction = np.subtract(record.target, record.aim)
    np.testing.assert_allclose(record.correction_needed, used_correction + record.error)


def test_hit_record_is_frozen() -> None:
    record = _record((0.0, 0.0, 1.0))
    with pytest.raises(AttributeError):
        record.result = (1.0, 1.0, 1.0)  # type: ignore[misc]


@pytest.mark.parametrize(
    ("field", "value"),
    [("target", (0.0, 1.0)), ("aim", (0.0, math.nan, 1.0)), ("result", "abc")],
)
def test_hit_record_rejects_bad_vectors_naming_field_and_value(field: str, value: object) -> None:
    fields = {"target": TARGET, "aim": TARGET, "result": TARGET, field: value}
    with pytest.raises(ValueError, match=rf"HitRecord\.{field} must be 3 finite numbers"):
        HitRecord(_state(), **fields)


def test_hit_record_rejects_a_state_that_is_not_a_hit_state() -> None:
    with pytest.raises(TypeError, match="HitRecord.state must be a HitState. Got tuple"):
        HitRecord((1, (0, 0), (0, 0, 0)), TARGET, TARGET, TARGET)  # type: ignore[arg-type]


@pytest.mark.parametrize("hit_index", [0, -1, 1.0, True])
def test_hit_state_rejects_bad_hit_index(hit_index: object) -> None:
    with pytest.raises(ValueError, match=rf"hit_index must be an int >= 1.*Got {hit_index!r}"):
        HitState(hit_index, (0.0, 0.0), (0.0, 0.0, -1.0))  # type: ignore[arg-type]


def test_hit_state_rejects_bad_contact_point_and_velocity() -> None:
    with pytest.raises(ValueError, match=r"HitState\.contact_xy_m must be 2 finite"):
        HitState(1, (0.0, 0.0, 0.0), (0.0, 0.0, -1.0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"HitState\.incoming_velocity_mps must be 3 finite"):
        HitState(1, (0.0, 0.0), (0.0, math.inf, -1.0))


# -- registry -----------------------------------------------------------------------------


def test_make_learner_builds_each_named_learner_with_parameters() -> None:
    assert isinstance(make_learner("none"), NoLearner)
    constant = make_learner("constant", trials_per_iteration=5)
    assert isinstance(constant, ConstantCorrectionLearner)
    assert constant.trials_per_iteration == 5
    assert make_learner("lookup", cells_per_side=8).get_params()["cells_per_side"] == 8
    assert isinstance(make_learner("polynomial"), PolynomialStateLearner)
    composite = make_learner("by_hit_index", first=NoLearner(), rest=NoLearner())
    assert isinstance(composite, ByHitIndex)


def test_make_learner_unknown_name_lists_valid_names() -> None:
    with pytest.raises(ValueError, match="Unknown learner 'bogus'") as excinfo:
        make_learner("bogus")
    for name in ("none", "constant", "lookup", "polynomial", "by_hit_index"):
        assert repr(name) in str(excinfo.value)


def test_make_learner_unknown_parameter_lists_accepted_ones() -> None:
    with pytest.raises(LearnerSpecError, match="takes no parameter alpha.*trials_per_iteration"):
        make_learner("constant", alpha=1.0)


def test_learners_registry_keys_are_the_class_names() -> None:
    assert list(LEARNERS) == ["none", "constant", "lookup", "polynomial", "by_hit_index",
                             "newton", "lwr", "rls", "gp", "sweetspot"]
    assert all(cls.name == key for key, cls in LEARNERS.items())


# -- the contract, for every learner ---------------------------------------------------------


def _every_learner() -> list[Learner]:
    return [
        NoLearner(),
        ConstantCorrectionLearner(trials_per_iteration=2),
        LookupTableLearner(),
        PolynomialStateLearner(),
        ByHitIndex(ConstantCorrectionLearner(), PolynomialStateLearner()),
    ]


@pytest.mark.parametrize("learner", _every_learner(), ids=lambda learner: learner.name)
def test_learner_contract_methods_return_self_and_aims_have_shape_3(learner: Learner) -> None:
    records = _spread_records(20)
    assert learner.fit(records) is learner
    assert learner.is_fitted
    assert learner.update(records[3]) is learner
    target = np.array(TARGET)
    aim = learner.propose_aim(target, _state(hit_index=2, xy=(0.05, -0.1)))
    assert aim.shape == (3,) and aim.dtype == float
    assert np.all(np.isfinite(aim))
    aim[:] = 99.0  # the aim is the caller's own array, not the learner's state or the target
    np.testing.assert_array_equal(target, TARGET)
    assert not np.allclose(learner.propose_aim(target, _state(2, (0.05, -0.1))), 99.0)
    assert learner.reset() is learner


@pytest.mark.parametrize("learner", _every_learner(), ids=lambda learner: learner.name)
def test_learner_get_params_rebuilds_an_equal_learner(learner: Learner) -> None:
    params = learner.get_params()
    clone = type(learner)(**params)
    assert clone.get_params() == params
    assert repr(clone) == repr(learner)


@pytest.mark.parametrize("learner", _every_learner(), ids=lambda learner: learner.name)
def test_learner_fit_is_deterministic_and_forgets_earlier_data(learner: Learner) -> None:
    records = _spread_records(12)
    other = [_record((0.3, 0.3, 1.3), xy=(0.1, 0.1), hit_index=i) for i in range(1, 9)]
    state = _state(2, (0.1, -0.05))
    first = learner.fit(records).propose_aim(TARGET, state)
    second = learner.fit(other).fit(records).propose_aim(TARGET, state)
    np.testing.assert_array_equal(first, second)


@pytest.mark.parametrize("learner", _every_learner(), ids=lambda learner: learner.name)
def test_learner_rejects_bad_target_state_and_record(learner: Learner) -> None:
    learner.fit(_spread_records(12))
    with pytest.raises(ValueError, match=r"The 'target' argument must be 3 finite numbers"):
        learner.propose_aim((0.0, 1.0), _state())
    with pytest.raises(TypeError, match="The 'state' argument must be a HitState"):
        learner.propose_aim(TARGET, (0.0, 0.0))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="The 'record' argument must be a HitRecord"):
        learner.update("not a record")  # type: ignore[arg-type]


# -- NoLearner ----------------------------------------------------------------------------


def test_no_learner_aims_at_the_target_whatever_it_has_seen() -> None:
    learner = NoLearner().fit([_record((0.5, -0.5, 2.0))] * 3)
    learner.update(_record((-0.5, 0.5, 0.2)))
    target = (0.1, -0.2, 0.9)
    np.testing.assert_array_equal(learner.propose_aim(target, _state(1, (0.2, 0.2))), target)
    assert learner.get_params() == {}


# -- ByHitIndex ---------------------------------------------------------------------------


def test_by_hit_index_routes_first_hit_and_later_hits_to_their_learners() -> None:
    first, rest = ConstantCorrectionLearner(), ConstantCorrectionLearner()
    composite = ByHitIndex(first, rest)
    composite.update(_record((0.1, 0.0, 1.0), hit_index=1))
    composite.update(_record((0.0, 0.2, 1.0), hit_index=2))
    composite.update(_record((0.0, 0.2, 1.0), hit_index=7))
    np.testing.assert_allclose(first.correction_, [0.1, 0.0, 0.0])
    np.testing.assert_allclose(rest.correction_, [0.0, 0.4, 0.0])
    np.testing.assert_allclose(composite.propose_aim(TARGET, _state(1)), [-0.1, 0.0, 1.0])
    np.testing.assert_allclose(composite.propose_aim(TARGET, _state(3)), [0.0, -0.4, 1.0])


def test_by_hit_index_takes_learners_by_name_as_the_command_line_does() -> None:
    composite = ByHitIndex(first="constant", rest="none")
    assert type(composite.first) is ConstantCorrectionLearner
    assert type(composite.rest).__name__ == "NoLearner"
    with pytest.raises(LearnerSpecError, match="Unknown learner 'nosuch'"):
        ByHitIndex(first="nosuch")


def test_by_hit_index_fit_splits_records_by_hit_index() -> None:
    first, rest = ConstantCorrectionLearner(), PolynomialStateLearner()
    records = _spread_records(10)  # hit indices 1..10
    ByHitIndex(first, rest).fit(records)
    assert first.iterations_ == 1
    assert rest.n_samples_ == 9
    assert records[0] not in rest.records_


def test_by_hit_index_with_one_shared_learner_learns_from_all_hits() -> None:
    shared = ConstantCorrectionLearner()
    ByHitIndex(shared, shared).fit([_record((0.1, 0.0, 1.0), hit_index=i) for i in (1, 2, 3)])
    assert shared.iterations_ == 3


def test_by_hit_index_keeps_pretrained_learners_and_needs_both_fitted() -> None:
    first = ConstantCorrectionLearner().fit([_record((0.2, 0.0, 1.0))])
    composite = ByHitIndex(first, PolynomialStateLearner())
    np.testing.assert_allclose(first.correction_, [0.2, 0.0, 0.0])
    assert not composite.is_fitted
    with pytest.raises(NotFittedError, match="PolynomialStateLearner is not fitted yet"):
        composite.propose_aim(TARGET, _state(2))
    np.testing.assert_allclose(composite.propose_aim(TARGET, _state(1)), [-0.2, 0.0, 1.0])


def test_by_hit_index_rejects_parameters_that_are_not_learners() -> None:
    with pytest.raises(TypeError, match="The 'rest' parameter must be a Learner. Got int"):
        ByHitIndex(NoLearner(), 5)  # type: ignore[arg-type]
