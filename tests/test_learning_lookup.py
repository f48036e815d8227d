"""Tests of the paddle grid, the Figure 5 error map and the look-up table learner."""

from __future__ import annotations

import numpy as np
import pytest

from juggler.learning import (
    HitRecord,
    HitState,
    LookupTableLearner,
    NotFittedError,
    cell_edges,
    cell_index,
    mean_error_map,
)

TARGET = (0.0, 0.0, 1.0)
Vector = tuple[float, float, float]


def _centre(ix: int, iy: int) -> tuple[float, float]:
    """Centre (m) of cell (ix, iy) of the default 4 x 4 grid of 0.125 m cells."""
    return (-0.25 + 0.125 * (ix + 0.5), -0.25 + 0.125 * (iy + 0.5))


def _record(xy: tuple[float, float], result: Vector, aim: Vector = TARGET) -> HitRecord:
    return HitRecord(HitState(2, xy, (0.0, 0.0, -1.0)), TARGET, aim, result)


# -- the grid -----------------------------------------------------------------------------


def test_cell_edges_are_the_papers_0125_m_cells() -> None:
    np.testing.assert_allclose(cell_edges(), [-0.25, -0.125, 0.0, 0.125, 0.25])


@pytest.mark.parametrize(
    ("xy", "cell"),
    [
        ((0.0, 0.0), (2, 2)),  # cells are half-open [lo, hi): the centre starts cell 2
        ((-0.25, -0.25), (0, 0)),
        ((0.2, -0.2), (3, 0)),  # first index along x, second along y
        ((0.124, -0.126), (2, 0)),
        ((0.25, 0.25), (3, 3)),  # the far edge belongs to the edge cell
        ((-1.0, 0.3), (0, 3)),  # off the paddle: clamped
    ],
)
def test_cell_index_bins_along_x_then_y_and_clamps(
    xy: tuple[float, float], cell: tuple[int, int]
) -> None:
    assert cell_index(xy) == cell


def test_cell_index_follows_the_grid_parameters() -> None:
    assert cell_index((0.05, -0.05), half_width_m=0.1, cells_per_side=2) == (1, 0)
    assert cell_index((0.06, -0.06), half_width_m=0.1, cells_per_side=8) == (6, 1)


# -- the error map ------------------------------------------------------------------------


def test_mean_error_map_averages_errors_per_cell_and_leaves_empty_cells_nan() -> None:
    records = [
        _record(_centre(3, 0), (0.1, 0.2, 1.3)),
        _record((0.24, -0.24), (0.3, 0.0, 0.9)),  # also cell (3, 0)
        _record(_centre(1, 2), (-0.05, 0.0, 1.0), aim=(0.5, 0.5, 0.5)),
    ]
    error_map = mean_error_map(records)
    assert error_map.mean.shape == (4, 4, 3)
    np.testing.assert_allclose(error_map.mean[3, 0], [0.2, 0.1, 0.1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(error_map.mean[1, 2], [-0.05, 0.0, 0.0], rtol=0, atol=1e-15)
    assert error_map.count[3, 0] == 2 and error_map.count[1, 2] == 1
    assert error_map.count.sum() == 3
    empty = error_map.count == 0
    assert np.isnan(error_map.mean[empty]).all()
    assert not np.isnan(error_map.mean[~empty]).any()
    np.testing.assert_allclose(error_map.edges_m, cell_edges())


def test_mean_error_map_can_average_the_correction_needed_instead() -> None:
    records = [_record(_centre(0, 0), (-0.05, 0.0, 1.0), aim=(0.5, 0.5, 0.5))]
    needed = mean_error_map(records, use="correction_needed").mean[0, 0]
    np.testing.assert_allclose(needed, [-0.55, -0.5, 0.5])


def test_mean_error_map_of_no_records_is_all_nan() -> None:
    error_map = mean_error_map([], cells_per_side=2)
    assert error_map.count.shape == (2, 2) and error_map.count.sum() == 0
    assert np.isnan(error_map.mean).all()


def test_mean_error_map_rejects_unknown_quantity() -> None:
    with pytest.raises(ValueError, match="The 'use' parameter must be 'error' or"):
        mean_error_map([], use="result")  # type: ignore[arg-type]


# -- the learner --------------------------------------------------------------------------


def test_lookup_averages_the_correction_needed_per_cell_exactly() -> None:
    values = [(0.1, -0.2, 0.3), (0.4, 0.0, -0.3), (0.25, 0.05, 0.6)]
    records = [_record(_centre(1, 3), v, aim=(0.0, 0.0, 0.0)) for v in values]
    learner = LookupTableLearner().fit(records)
    np.testing.assert_allclose(learner.cell_mean_[1, 3], np.mean(values, axis=0), atol=1e-15)
    assert learner.cell_count_[1, 3] == 3 and learner.cell_count_.sum() == 3
    aim = learner.propose_aim(TARGET, HitState(2, _centre(1, 3), (0.0, 0.0, -1.0)))
    np.testing.assert_allclose(aim, np.subtract(TARGET, np.mean(values, axis=0)))


def test_lookup_online_updates_match_the_batch_fit() -> None:
    rng = np.random.default_rng(3)
    records = [
        _record(tuple(xy), tuple(v), aim=tuple(a))
        for xy, v, a in zip(
            rng.uniform(-0.3, 0.3, (60, 2)),
            rng.normal(0.0, 0.1, (60, 3)),
            rng.normal(0.0, 0.1, (60, 3)),
            strict=True,
        )
    ]
    batch = LookupTableLearner().fit(records)
    online = LookupTableLearner()
    for record in records:
        online.update(record)
    np.testing.assert_array_equal(online.cell_count_, batch.cell_count_)
    np.testing.assert_allclose(online.cell_mean_, batch.cell_mean_, rtol=0, atol=1e-14)


def test_lookup_empty_cell_borrows_from_nearest_cells_averaging_ties() -> None:
    a, b = np.array([0.3, 0.0, 0.0]), np.array([0.0, 0.6, 0.0])
    records = [_record(_centre(0, 0), tuple(TARGET + a))] * 3
    records += [_record(_centre(0, 2), tuple(TARGET + b))]
    learner = LookupTableLearner().fit(records)
    # (0, 1) is one cell from both: the two means count once each, whatever their counts.
    np.testing.assert_allclose(learner.correction_at(_centre(0, 1)), (a + b) / 2)
    np.testing.assert_allclose(learner.correction_at(_centre(0, 3)), b)
    np.testing.assert_allclose(learner.correction_at(_centre(1, 0)), a)
    # (3, 3): squared distances 18 to (0, 0) and 10 to (0, 2).
    np.testing.assert_allclose(learner.correction_at(_centre(3, 3)), b)
    assert learner.cell_count_[0, 1] == 0  # borrowing does not fill the table


def test_lookup_clamps_contact_points_outside_the_paddle_to_the_edge_cells() -> None:
    records = [
        _record(_centre(3, 3), (0.1, 0.1, 1.1)),
        _record(_centre(0, 3), (-0.2, 0.0, 1.0)),
    ]
    learner = LookupTableLearner().fit(records)
    np.testing.assert_allclose(learner.correction_at((5.0, 5.0)), [0.1, 0.1, 0.1])
    np.testing.assert_allclose(learner.correction_at((-0.4, 0.3)), [-0.2, 0.0, 0.0])
    learner.update(_record((9.0, -9.0), (0.0, 0.0, 1.0)))
    assert learner.cell_count_[3, 0] == 1


def test_lookup_raises_not_fitted_before_any_record() -> None:
    learner = LookupTableLearner()
    assert not learner.is_fitted
    message = (
        r"LookupTableLearner is not fitted yet: call fit\(records\) with at least one hit first\."
    )
    with pytest.raises(NotFittedError, match=message):
        learner.propose_aim(TARGET, HitState(1, (0.0, 0.0), (0.0, 0.0, -1.5)))
    learner.fit([_record((0.0, 0.0), TARGET)]).reset()
    with pytest.raises(NotFittedError):
        learner.correction_at((0.0, 0.0))


def test_lookup_grid_follows_its_parameters() -> None:
    learner = LookupTableLearner(half_width_m=0.2, cells_per_side=2)
    learner.update(_record((0.1, -0.1), (0.0, 0.0, 1.5)))
    assert learner.cell_mean_.shape == (2, 2, 3)
    assert learner.cell_count_[1, 0] == 1


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"half_width_m": 0.0}, r"The 'half_width_m' parameter must be a finite float > 0\. Got 0"),
        ({"half_width_m": float("nan")}, r"'half_width_m' parameter .* Got nan instead"),
        ({"cells_per_side": 2.0},
         r"'cells_per_side' parameter must be an int in \[1, 64\]\. Got 2\.0"),
    ],
)
def test_lookup_validates_its_parameters(params: dict[str, float], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        LookupTableLearner(**params)  # type: ignore[arg-type]


@pytest.mark.parametrize("cells", [0, 65, 100_000])
def test_cells_per_side_outside_its_range_is_refused(cells: int) -> None:
    """A table of 100000 cells a side would allocate ~224 GB before the first hit."""
    with pytest.raises(ValueError, match=r"'cells_per_side' parameter must be an int in \[1, 64\]"):
        LookupTableLearner(cells_per_side=cells)
    assert LookupTableLearner(cells_per_side=64).cells_per_side == 64
