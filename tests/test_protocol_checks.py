"""``protocol.checks``: the paper's observations as seven pass/fail checks, each rule tried on
both sides of its threshold with made-up learning stages and run-length statistics."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from juggler.experiments.protocol import (
    LearningIteration,
    LearningStage,
    StateModel,
    checks,
    ratio_text,
)
from juggler.experiments.results import (
    RunLengthStats,
    ratio_confidence_interval,
    run_length_stats,
    vec,
)
from juggler.task import TARGET

SIGMA = np.array([0.07, 0.07, 0.01])

NAMES = (
    "first-hit error has the paper's signs",
    "first hit converges",
    "learned first-hit aim opposes the initial error",
    "first-hit aim does not transfer to the second hit",
    "ordering of mean hits",
    "constant at least 2x none",
    "state-based at least 2x constant",
    "state-based mean hits",
    "a ball hit further forward is sent further back",
)


def _stage(*, iterations: int = 3, converged: bool = True,
           first_error: tuple[float, float, float] = (-0.2, 0.3, 0.05),
           learned_offset: tuple[float, float, float] = (0.1, -0.15, -0.02)) -> LearningStage:
    """A stage of ``iterations`` iterations whose first error is ``first_error`` and whose
    learned aim is ``TARGET + learned_offset``."""
    aim = tuple(float(v) for v in TARGET)
    its = [LearningIteration(aim=aim, result=tuple(float(t + e) for t, e in
                                                   zip(TARGET, first_error, strict=True)),
                             error=first_error, trials=5)]
    its += [LearningIteration(aim=aim, result=aim, error=(0.0, 0.0, 0.0), trials=5)
            for _ in range(iterations - 1)]
    learned = tuple(float(t + o) for t, o in zip(TARGET, learned_offset, strict=True))
    return LearningStage(iterations=tuple(its), learned_aim=learned, converged=converged)


def _stats(hits: list[int], max_hits: int = 100) -> RunLengthStats:
    return run_length_stats(hits, max_hits=max_hits, seed=0)


GOOD_JUGGLING = {"none": _stats([1, 2, 3]), "constant": _stats([5, 6, 7]),
                 "state_based": _stats([20, 30, 40])}


def _state_model(y_slope: float = -1.1) -> StateModel:
    """A fitted polynomial whose Δaim_y has the coefficient ``y_slope`` of y."""
    terms = ("1", "x", "y", "xy", "x2", "y2")
    coefficients = {"x": (0.0,) * 6, "y": (0.1, 0.0, y_slope, 0.0, 0.0, 0.0),
                    "z": (0.0,) * 6}
    return StateModel(terms=terms, coefficients=coefficients,
                      r2={"x": 0.1, "y": 0.7, "z": 0.9}, n_samples=120, rim_hits_excluded=0)


def _checks(*, first: LearningStage | None = None, second: LearningStage | None = None,
            juggling: dict[str, RunLengthStats] | None = None,
            sigma: np.ndarray = SIGMA, state_model: StateModel | None = None) -> dict:
    out = checks(first=first or _stage(),
                 second=second or _stage(first_error=(0.2, 0.0, 0.0)),
                 juggling=GOOD_JUGGLING if juggling is None else juggling, sigma=sigma,
                 state_model=state_model or _state_model())
    assert tuple(c.name for c in out) == NAMES
    return {c.name: c for c in out}


def test_a_run_like_the_papers_passes_all_seven_checks() -> None:
    result = _checks()
    assert all(c.passed for c in result.values()), [c for c in result.values() if not c.passed]


@pytest.mark.parametrize(("iterations", "converged", "passed"), [
    (1, True, True), (6, True, True), (7, True, False), (8, True, False),
    (3, False, False), (6, False, False)])
def test_first_hit_converges_within_six_iterations_and_only_if_converged(
        iterations: int, converged: bool, passed: bool) -> None:
    check = _checks(first=_stage(iterations=iterations, converged=converged))[NAMES[1]]
    assert check.passed is passed
    assert check.target == "<= 6 iterations"
    state = "converged" if converged else "not converged"
    assert check.measured == f"{iterations} iterations ({state})"


@pytest.mark.parametrize(("error", "offset", "passed"), [
    ((0.2, -0.3, 0.05), (-0.1, 0.15, -0.02), True),     # every component opposed
    ((-0.2, 0.3, -0.05), (0.1, -0.15, 0.02), True),
    ((0.2, -0.3, 0.05), (0.1, 0.15, -0.02), False),     # x moved with the error
    ((0.2, -0.3, 0.05), (-0.1, 0.15, 0.02), False),     # z moved with the error
    ((0.2, -0.3, 0.05), (-0.1, -0.15, -0.02), False),   # y moved with the error
])
def test_learned_aim_must_oppose_the_initial_error_in_every_component(
        error: tuple, offset: tuple, passed: bool) -> None:
    check = _checks(first=_stage(first_error=error, learned_offset=offset))[NAMES[2]]
    assert check.passed is passed
    assert check.measured == f"error {vec(error)} m, aim - target {vec(offset)} m"


@pytest.mark.parametrize(("second_error", "passed"), [
    ((0.0, 0.0, 0.0), False),
    ((0.05, -0.05, 0.005), False),    # every component within sigma
    ((0.07, 0.07, 0.01), False),      # exactly sigma is not more than sigma
    ((0.0, 0.0, 0.02), True),         # z alone above its sigma
    ((-0.08, 0.0, 0.0), True),        # |error| counts, not its sign
    ((0.0, 0.5, 0.0), True),
])
def test_first_hit_aim_does_not_transfer_when_the_second_hit_error_exceeds_sigma(
        second_error: tuple, passed: bool) -> None:
    check = _checks(second=_stage(first_error=second_error))[NAMES[3]]
    assert check.passed is passed
    assert check.measured.endswith(f"against σ {vec(SIGMA)} m")


def test_the_non_transfer_check_judges_the_averaged_trials_where_there_are_some() -> None:
    """A single first trial of the second hit exceeds σ on some axis by chance alone most
    times; the transfer trials' average is what the check judges, saying how many."""
    from juggler.experiments.protocol import LearningIteration

    second = _stage(first_error=(0.2, 0.0, 0.0))  # its first, single, trial: way off
    near = LearningIteration(aim=TARGET, result=TARGET, error=(0.01, -0.02, 0.005), trials=5)
    out = {c.name: c for c in checks(first=_stage(), second=second, juggling=GOOD_JUGGLING,
                                     sigma=SIGMA, transfer=near)}
    check = out[NAMES[3]]
    assert not check.passed  # the average is within σ: the aim transferred
    assert check.measured == ("(0.010, -0.020, 0.005) m (5 trials averaged) against σ "
                              f"{vec(SIGMA)} m")
    assert check.target == "its error on the second hit > σ on some axis"
    far = dataclasses.replace(near, error=(0.01, -0.02, 0.03))
    assert {c.name: c for c in checks(first=_stage(), second=second, juggling=GOOD_JUGGLING,
                                      sigma=SIGMA, transfer=far)}[NAMES[3]].passed


@pytest.mark.parametrize(("se_z", "passed"), [(0.005, True), (0.02, False)])
def test_the_non_transfer_check_needs_the_error_to_stand_out_of_its_trials_noise(
        se_z: float, passed: bool) -> None:
    """Against σ alone the check could not fail: the second hit's trials scatter far more
    than the drop's σ_z, so the second hit's own learned aim passed it 12 times of 12. A z
    error of 0.03 m (3 σ_z) over 10 trials counts only where it is more than t_9 SE."""
    from juggler.experiments.protocol import LearningIteration

    tried = LearningIteration(aim=TARGET, result=TARGET, error=(0.01, -0.02, 0.03), trials=10,
                              error_se=(0.03, 0.03, se_z))
    check = {c.name: c for c in checks(first=_stage(), second=_stage(), juggling=GOOD_JUGGLING,
                                       sigma=SIGMA, transfer=tried)}[NAMES[3]]
    assert check.passed is passed
    assert check.target == "its error on the second hit > σ and > t SE of its trials on some axis"
    t9 = 2.2621571627409915
    assert check.measured.endswith(f"and t SE {vec(tuple(t9 * x for x in tried.error_se))} m")


@pytest.mark.parametrize(("error", "passed"), [
    ((-0.2, 0.3, 0.05), True), ((-0.01, 0.01, 0.001), True),  # the paper's signs: -, +, +
    ((0.2, 0.3, 0.05), False), ((-0.2, -0.3, 0.05), False), ((-0.2, 0.3, -0.05), False),
    ((0.0, 0.3, 0.05), False)])  # no sign at all is not the paper's
def test_the_first_hit_error_has_the_papers_signs(error: tuple, passed: bool) -> None:
    check = _checks(first=_stage(first_error=error, learned_offset=tuple(-e for e in error)))
    assert check[NAMES[0]].passed is passed
    assert check[NAMES[0]].target == "−++ (the paper: (-0.26, 0.46, 0.21) m)"


@pytest.mark.parametrize(("slope", "passed"), [(-1.15, True), (-0.01, True), (0.0, False),
                                               (0.4, False)])
def test_the_y_error_falls_where_the_ball_is_hit_further_forward(slope: float,
                                                                  passed: bool) -> None:
    """The paper's section 4: a ball hit forward of the centre was sent too far back
    (Δaim_y's coefficient of y, -1.02); no fitted polynomial, no pass."""
    check = _checks(state_model=_state_model(slope))[NAMES[8]]
    assert check.passed is passed and check.measured == f"{slope:.2f}"
    assert check.target == ("the y error's slope in y < 0 (Δaim_y's y coefficient; the "
                            "paper: -1.02)")
    unfitted = {c.name: c for c in checks(first=_stage(), second=_stage(first_error=(
        0.2, 0.0, 0.0)), juggling=GOOD_JUGGLING, sigma=SIGMA)}[NAMES[8]]
    assert not unfitted.passed and unfitted.measured == "not fitted"


def test_the_non_transfer_rule_uses_the_sigma_it_is_given() -> None:
    second = _stage(first_error=(0.05, 0.0, 0.0))
    assert not _checks(second=second, sigma=np.array([0.07, 0.07, 0.01]))[NAMES[3]].passed
    assert _checks(second=second, sigma=np.array([0.04, 0.07, 0.01]))[NAMES[3]].passed


@pytest.mark.parametrize(("none", "constant", "state", "passed"), [
    ([1, 2, 3], [5, 6, 7], [20, 30, 40], True),
    ([2, 2], [2, 2], [20, 20], False),       # none == constant
    ([1, 1], [6, 6], [6, 6], False),         # constant == state-based
    ([5, 5], [2, 2], [20, 20], False),       # constant below none
    ([1, 1], [20, 20], [6, 6], False),       # state-based below constant
])
def test_ordering_none_below_constant_below_state_based(none, constant, state,
                                                        passed: bool) -> None:
    juggling = {"none": _stats(none), "constant": _stats(constant),
                "state_based": _stats(state)}
    check = _checks(juggling=juggling)[NAMES[4]]
    assert check.passed is passed
    means = [f"{float(np.mean(v)):.2f}" for v in (none, constant, state)]
    assert check.measured.split(" < ")[0].startswith(means[0])
    assert [part.split(" ")[0] for part in check.measured.split(" < ")] == means


def test_ordering_text_gives_each_mean_its_interval_and_capped_runs() -> None:
    juggling = {"none": _stats([1, 2, 3]), "constant": _stats([5, 6, 7]),
                "state_based": _stats([20, 30, 100])}
    (nl, nh), (cl, ch), (sl, sh) = (juggling[c].ci95 for c in ("none", "constant",
                                                                "state_based"))
    assert _checks(juggling=juggling)[NAMES[4]].measured == (
        f"2.00 ({nl:.2f}-{nh:.2f}) < 6.00 ({cl:.2f}-{ch:.2f}) < "
        f"50.00 ({sl:.2f}-{sh:.2f}; 1 of 3 capped) (means, 95 % CI)")


def test_ratio_text_gives_the_ratio_its_bootstrap_interval() -> None:
    """The interval is the bootstrap's of mean / mean, the samples resampled apart, from the
    checks' own stream of the seed: the same seed gives the same text, it contains the point
    ratio, and a capped numerator makes the ratio a lower bound."""
    from juggler.experiments.protocol import RATIO_STREAM

    none, constant = [1, 2, 3, 2, 1] * 2, [5, 6, 7, 8, 9] * 2
    juggling = {"none": _stats(none), "constant": _stats(constant),
                "state_based": _stats([30, 100, 100, 60], max_hits=100)}
    one = checks(first=_stage(), second=_stage(first_error=(0.2, 0.0, 0.0)),
                 juggling=juggling, sigma=SIGMA, seed=7)
    low, high = ratio_confidence_interval(
        constant, none, seed=np.random.SeedSequence(7, spawn_key=(RATIO_STREAM,)))
    assert low < 7.0 / 1.8 < high
    assert one[5].measured == f"{7.0 / 1.8:.2f}x (95 % CI {low:.2f}-{high:.2f})"
    assert one[6].measured.endswith("; 2 of 4 state-based runs capped: a lower bound")
    again = checks(first=_stage(), second=_stage(first_error=(0.2, 0.0, 0.0)),
                   juggling=juggling, sigma=SIGMA, seed=7)
    assert [c.measured for c in again] == [c.measured for c in one]
    assert ratio_confidence_interval([1, 2], [0, 0], seed=0) is None  # no denominator
    assert ratio_confidence_interval([3] * 10, [1] * 10, seed=0) == (3.0, 3.0)
    assert ratio_confidence_interval([3, 4] * 4, [1, 2] * 4, seed=0) is None  # 8 runs: too few


@pytest.mark.parametrize(("none", "constant", "passed"), [
    ([2, 2], [4, 4], True),      # exactly 2x
    ([2, 2], [9, 9], True),
    ([2, 2], [3, 4], False),     # 1.75x
    ([0, 0], [1, 1], True),      # no hits without learning: any constant mean is >= 2x
    ([0, 0], [0, 0], False),     # no hits either way: 0 >= 2 x 0, but no improvement
])
def test_constant_at_least_twice_none(none, constant, passed: bool) -> None:
    juggling = {"none": _stats(none), "constant": _stats(constant),
                "state_based": _stats([50, 50])}
    check = _checks(juggling=juggling)[NAMES[5]]
    assert check.passed is passed
    if np.mean(none) > 0:
        assert check.measured.startswith(f"{np.mean(constant) / np.mean(none):.2f}x")


@pytest.mark.parametrize(("constant", "state", "passed"), [
    ([10, 10], [20, 20], True),   # exactly 2x
    ([10, 10], [19, 20], False),  # 1.95x
    ([8, 8], [30, 40], True),
    ([0, 0], [0, 0], False),      # no hits either way is no improvement
])
def test_state_based_at_least_twice_constant(constant, state, passed: bool) -> None:
    juggling = {"none": _stats([1, 1]), "constant": _stats(constant),
                "state_based": _stats(state)}
    check = _checks(juggling=juggling)[NAMES[6]]
    assert check.passed is passed
    if np.mean(constant) > 0:
        assert check.measured.startswith(f"{np.mean(state) / np.mean(constant):.2f}x")


@pytest.mark.parametrize(("state", "passed"), [
    ([15, 15], True), ([14, 16], True), ([14, 15], False), ([1, 2], False), ([100], True)])
def test_state_based_mean_of_at_least_15_hits(state, passed: bool) -> None:
    juggling = {"none": _stats([1, 1]), "constant": _stats([2, 2]),
                "state_based": _stats(state)}
    check = _checks(juggling=juggling)[NAMES[7]]
    assert check.passed is passed
    assert check.target == ">= 15"
    assert check.measured.startswith(f"{np.mean(state):.2f}")


def test_state_based_measured_text_gives_the_interval_and_the_capped_runs() -> None:
    stats = RunLengthStats(hits=(10, 30, 30, 30), max_hits=30, mean=25.0, median=30.0, min=10,
                           max=30, ci95=(15.0, 30.0), capped_runs=3)
    juggling = {"none": _stats([1, 1]), "constant": _stats([2, 2]), "state_based": stats}
    check = _checks(juggling=juggling)[NAMES[7]]
    assert check.passed
    assert check.measured == ("25.00 (95 % CI 15.00-30.00), 3 of 4 runs capped at 30: "
                              "a lower bound")


def test_state_based_measured_text_without_capped_runs_is_not_a_lower_bound() -> None:
    stats = run_length_stats([16, 18, 20], max_hits=100, seed=4)
    juggling = {"none": _stats([1, 1]), "constant": _stats([2, 2]), "state_based": stats}
    check = _checks(juggling=juggling)[NAMES[7]]
    low, high = stats.ci95
    assert check.measured == f"18.00 (95 % CI {low:.2f}-{high:.2f}), 0 of 3 runs capped at 100"
    assert "lower bound" not in check.measured


def test_state_based_single_run_has_no_interval_in_its_text() -> None:
    stats = _stats([100], max_hits=100)
    juggling = {"none": _stats([1, 1]), "constant": _stats([2, 2]), "state_based": stats}
    check = _checks(juggling=juggling)[NAMES[7]]
    assert check.measured == "100.00 (no CI: one run), 1 of 1 run capped at 100: a lower bound"


def test_missing_state_based_counts_as_no_hits_and_its_checks_fail() -> None:
    """Too few practice hits to fit the polynomial: no state-based condition was run."""
    juggling = {"none": _stats([1, 2, 3]), "constant": _stats([5, 6, 7])}
    result = _checks(juggling=juggling)
    for name in (NAMES[4], NAMES[6], NAMES[7]):  # the three that use the state-based mean
        assert not result[name].passed, name
    assert result[NAMES[4]].measured.endswith(" < not run (means, 95 % CI)")
    assert result[NAMES[6]].measured == "0.00x"
    assert result[NAMES[7]].measured == "0.00"  # no interval, no capped runs: nothing ran
    # the checks that do not use juggling are unaffected
    assert result[NAMES[1]].passed and result[NAMES[2]].passed and result[NAMES[3]].passed
    assert result[NAMES[5]].passed


def test_missing_state_based_with_no_constant_hits_fails_its_ratio_check() -> None:
    """No state-based condition and a constant mean of 0: 0 >= 2 x 0, but nothing learned."""
    juggling = {"none": _stats([0, 0]), "constant": _stats([0, 0])}
    result = _checks(juggling=juggling)
    for name in NAMES[4:8]:  # the juggling checks (the last reads the fitted polynomial)
        assert not result[name].passed, name


@pytest.mark.parametrize(("top", "bottom", "ending"), [
    ([100, 100, 50], [10, 20, 30], "; 2 of 3 state-based runs capped: a lower bound"),
    ([40, 50, 60], [100, 20, 30], "; 1 of 3 constant runs capped: an upper bound"),
    ([100, 100, 50], [100, 20, 30], "; 2 of 3 state-based runs capped and 1 of 3 constant runs "
                                    "capped: neither a lower nor an upper bound"),
])
def test_ratio_text_says_which_bound_the_capped_runs_make_it(top, bottom, ending) -> None:
    juggling = {"constant": _stats(bottom, max_hits=100), "state_based": _stats(top, max_hits=100)}
    assert ratio_text(juggling, "state_based", "constant", seed=3).endswith(ending)


def test_ratio_text_of_a_zero_mean_and_of_identical_runs() -> None:
    """No hits in the denominator: no ratio (it printed 65000000000.00x); every run of each
    the same length: no interval (it printed 95 % CI 5.00-5.00)."""
    zero = {"none": _stats([0, 0, 0]), "constant": _stats([3, 4, 5])}
    assert ratio_text(zero, "constant", "none", seed=1) == "no ratio: none kept no ball up (mean 0)"
    same = {"none": _stats([2] * 10), "constant": _stats([10] * 10)}
    assert ratio_text(same, "constant", "none", seed=1) == (
        "5.00x (no CI: every run of each the same length)")
    # Fewer than ten runs: a bootstrap would cover far less than it says, so none is given.
    few = {"none": _stats([1, 2, 3, 2, 1]), "constant": _stats([5, 6, 7, 8, 9])}
    assert ratio_text(few, "constant", "none", seed=1) == "3.89x (no CI: fewer than 10 runs)"
