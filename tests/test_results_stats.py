"""Run-length statistics (``results.run_length_stats``, ``mean_confidence_interval``): the
interval holds the mean, is reproducible from its seed's own stream, is absent for one run,
counts capped runs, and falls back from BCa to the percentile bootstrap when BCa fails."""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.stats

from juggler.experiments import results
from juggler.experiments.results import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_STREAM,
    RunLengthStats,
    mean_confidence_interval,
    run_length_stats,
)

REAL_BOOTSTRAP = scipy.stats.bootstrap  # before any test replaces it

VARIED = [  # T_INTERVAL_BELOW (10) runs or more: the bootstrap's interval
    [0] * 9 + [1],
    [1, 3] * 5,
    [0, 0, 0, 1] * 3,
    [1, 1, 1, 1, 5] * 2,
    [1, 2, 4, 2, 1, 3] * 2,
    [3, 8, 23, 5, 9, 4] * 2,
    [7, 21, 70, 15, 12, 30] * 2,
    [2] * 9 + [3],
    list(range(40)),
    [1] * 19 + [100],
]
FEW = [[0, 1], [1, 3], [0, 0, 0, 1], [1, 1, 1, 1, 5], [3, 8, 23, 5, 9, 4],
       [7, 21, 70, 15, 12, 30, 2, 9, 11]]
"""Fewer than T_INTERVAL_BELOW runs: Student's t."""


def _scipy_interval(values, seed: int, method: str) -> tuple[float, float]:
    """scipy's bootstrap with the generator the docs name: the child ``BOOTSTRAP_STREAM`` of
    ``SeedSequence(seed)``."""
    stream = np.random.SeedSequence(seed, spawn_key=(BOOTSTRAP_STREAM,))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ci = REAL_BOOTSTRAP((np.asarray(values, dtype=float),), np.mean,
                                   confidence_level=0.95, n_resamples=BOOTSTRAP_RESAMPLES,
                                   method=method, rng=np.random.default_rng(stream)
                                   ).confidence_interval
    return float(ci.low), float(ci.high)


@pytest.mark.parametrize("hits", VARIED, ids=[str(v)[:30] for v in VARIED])
def test_interval_holds_the_mean(hits: list[int]) -> None:
    stats = run_length_stats(hits, max_hits=1000, seed=3)
    low, high = stats.ci95
    assert low <= stats.mean <= high
    assert stats.min <= low and high <= stats.max  # a bootstrap mean never leaves the data
    assert low < high  # the data vary, so does the mean of a resample


@pytest.mark.parametrize("hits", FEW, ids=[str(v)[:30] for v in FEW])
def test_few_runs_get_students_t_interval_cut_to_what_a_run_can_be(hits: list[int]) -> None:
    """A bootstrap of a few runs is about their range and covers the mean far less often than
    95 % (benchmarks/ci_coverage.py): below T_INTERVAL_BELOW runs the interval is Student's t,
    scipy's, and run lengths cut it at 0 hits and at the cap."""
    assert len(hits) < results.T_INTERVAL_BELOW
    data = np.asarray(hits, dtype=float)
    expected = scipy.stats.t.interval(0.95, data.size - 1, loc=data.mean(),
                                      scale=scipy.stats.sem(data))
    assert mean_confidence_interval(hits, seed=3) == pytest.approx(expected, rel=1e-12)
    assert mean_confidence_interval(hits, seed=4) == mean_confidence_interval(hits, seed=3)
    stats = run_length_stats(hits, max_hits=max(hits), seed=3)
    assert stats.ci95 == pytest.approx((max(expected[0], 0.0), min(expected[1], max(hits))))
    assert stats.ci95[0] >= 0.0 and stats.ci95[1] <= max(hits)
    assert stats.ci95[0] <= stats.mean <= stats.ci95[1]


def test_interval_holds_the_mean_on_random_run_lengths() -> None:
    rng = np.random.default_rng(12)
    for k in range(15):
        hits = rng.geometric(p=rng.uniform(0.05, 0.6), size=int(rng.integers(2, 30)))
        if np.all(hits == hits[0]):
            continue
        low, high = mean_confidence_interval(hits, seed=k)
        assert low <= hits.mean() <= high, (hits, low, high)


@pytest.mark.parametrize("hits", [[1, 1, 1, 1, 5, 1, 1, 1, 2, 9], [3, 8, 23, 5, 9, 4] * 2])
def test_interval_is_the_bca_bootstrap_of_the_documented_stream(hits: list[int]) -> None:
    """BCa and percentile intervals differ on these skewed samples: the function's is BCa."""
    assert _scipy_interval(hits, 5, "BCa") != _scipy_interval(hits, 5, "percentile")
    assert mean_confidence_interval(hits, seed=5) == _scipy_interval(hits, 5, "BCa")


def test_interval_is_reproducible_for_a_seed_and_changes_with_another() -> None:
    hits = [30, 80, 230, 51, 97, 43, 112, 21, 64, 143]  # many resampled means: seeds differ
    first = mean_confidence_interval(hits, seed=7)
    assert mean_confidence_interval(hits, seed=7) == first
    assert run_length_stats(hits, max_hits=1000, seed=7).ci95 == first
    assert mean_confidence_interval(hits, seed=8) != first


def test_seed_sequence_and_its_int_seed_give_the_same_interval_children_differ() -> None:
    hits = [30, 80, 230, 51, 97, 43, 112, 21, 64, 143]  # many resampled means: seeds differ
    parent = np.random.SeedSequence(7)
    assert mean_confidence_interval(hits, seed=parent) == mean_confidence_interval(hits, seed=7)
    child_0, child_1 = parent.spawn(2)
    a, b = (mean_confidence_interval(hits, seed=c) for c in (child_0, child_1))
    assert a != b
    assert mean_confidence_interval(hits, seed=np.random.SeedSequence(
        7, spawn_key=(0,))) == a  # a child is named by its seed and spawn key, nothing else


def test_a_single_run_has_no_interval_and_its_text_gives_none() -> None:
    assert mean_confidence_interval([5], seed=0) is None
    assert mean_confidence_interval([], seed=0) is None
    stats = run_length_stats([5], max_hits=100, seed=0)
    assert stats.ci95 is None and stats.runs == 1
    assert stats.mean == stats.median == 5.0 and stats.min == stats.max == 5
    assert stats.to_dict()["ci95"] is None
    text = stats.describe()
    assert "95 % CI" not in text
    assert text.startswith("mean 5.00 (no CI: one run), median 5, min 5, max 5")


def test_describe_gives_the_interval_when_there_is_one() -> None:
    stats = run_length_stats([3, 8, 23, 5], max_hits=100, seed=1)
    low, high = stats.ci95
    assert stats.describe().startswith(f"mean 9.75 (95 % CI {low:.2f}-{high:.2f}), median 6.5")


def test_no_runs_is_an_error() -> None:
    with pytest.raises(ValueError, match="at least one run"):
        run_length_stats([], max_hits=10, seed=0)


@pytest.mark.parametrize(("hits", "max_hits", "capped"), [
    ([1, 2, 3], 10, 0), ([3, 10, 10, 4], 10, 2), ([10, 10], 10, 2),
    ([12, 9], 10, 1),  # above the cap counts as capped too
    ([0, 0, 1], 1, 1)])
def test_capped_runs_counts_runs_at_the_cap(hits: list[int], max_hits: int, capped: int) -> None:
    stats = run_length_stats(hits, max_hits=max_hits, seed=0)
    assert stats.capped_runs == capped
    assert stats.to_dict()["capped_runs"] == capped
    assert stats.to_dict()["max_hits_per_run"] == max_hits
    text = stats.describe()
    if capped:
        assert (f"{capped} of {len(hits)} runs reached the cap of {max_hits}, so the mean is a "
                "lower bound") in text
    else:
        assert "cap" not in text and "lower bound" not in text


@pytest.mark.parametrize(("hits", "median"), [
    ([5, 1, 3], 3.0), ([1, 2, 3, 10], 2.5), ([7], 7.0), ([4, 4, 1, 100, 2], 4.0),
    ([1, 1000], 500.5)])
def test_median_mean_min_max(hits: list[int], median: float) -> None:
    stats = run_length_stats(hits, max_hits=10_000, seed=0)
    assert stats.median == median
    assert stats.mean == pytest.approx(sum(hits) / len(hits))
    assert (stats.min, stats.max) == (min(hits), max(hits))
    assert stats.hits == tuple(hits)  # in the runs' order
    d = stats.to_dict()
    assert (d["hits"], d["median"], d["min"], d["max"]) == (hits, median, min(hits), max(hits))


@pytest.mark.parametrize("value", [0, 4, 100])
def test_all_equal_runs_give_the_value_as_interval(value: int,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """Nothing to resample: the interval is the value itself, without a bootstrap."""
    fake = _FakeBootstrap(fail=set())
    monkeypatch.setattr(scipy.stats, "bootstrap", fake)
    assert mean_confidence_interval([value] * 6, seed=0) == (float(value), float(value))
    assert run_length_stats([value, value], max_hits=1000, seed=0).ci95 == (value, value)
    assert fake.methods == []


class _FakeBootstrap:
    """``scipy.stats.bootstrap`` recording the methods asked for; the methods in ``fail``
    return a NaN interval, the others the real one."""

    def __init__(self, fail: set[str]) -> None:
        self.fail, self.methods, self.warned = fail, [], []

    def __call__(self, *args, method: str, **kwargs):
        self.methods.append(method)
        result = REAL_BOOTSTRAP(*args, method=method, **kwargs)
        if method in self.fail:
            self.warned.append(method)
            warnings.warn("the BCa interval may not be accurate", RuntimeWarning, stacklevel=2)
            return SimpleNamespace(confidence_interval=SimpleNamespace(low=np.nan, high=np.nan))
        return result


def test_bca_that_works_is_used_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    fake = _FakeBootstrap(fail=set())
    monkeypatch.setattr(scipy.stats, "bootstrap", fake)
    hits = [1, 1, 1, 1, 5] * 2
    assert mean_confidence_interval(hits, seed=2) == _scipy_interval(hits, 2, "BCa")
    assert fake.methods == ["BCa"]


def test_failed_bca_falls_back_to_the_percentile_interval_of_the_same_stream(
        monkeypatch: pytest.MonkeyPatch) -> None:
    fake = _FakeBootstrap(fail={"BCa"})
    monkeypatch.setattr(scipy.stats, "bootstrap", fake)
    hits = [1, 1, 1, 1, 5] * 2
    assert mean_confidence_interval(hits, seed=2) == _scipy_interval(hits, 2, "percentile")
    assert fake.methods == ["BCa", "percentile"]


def test_no_interval_when_both_bootstrap_methods_fail(monkeypatch: pytest.MonkeyPatch) -> None:
    fake = _FakeBootstrap(fail={"BCa", "percentile"})
    monkeypatch.setattr(scipy.stats, "bootstrap", fake)
    assert mean_confidence_interval([1, 1, 1, 1, 5] * 2, seed=2) is None
    assert fake.methods == ["BCa", "percentile"]
    stats = run_length_stats([1, 1, 1, 1, 5] * 2, max_hits=10, seed=2)
    assert stats.ci95 is None and "(no CI: the bootstrap failed)" in stats.describe()


def test_bca_failure_warnings_do_not_escape(monkeypatch: pytest.MonkeyPatch) -> None:
    """BCa's degenerate-sample warning is the function's business: it falls back."""
    fake = _FakeBootstrap(fail={"BCa"})
    monkeypatch.setattr(scipy.stats, "bootstrap", fake)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        low, high = mean_confidence_interval([0, 0, 1] * 4, seed=0)
    assert fake.warned == ["BCa"]  # the fake did warn, inside the function
    assert low <= 1 / 3 <= high


def test_stats_are_frozen() -> None:
    stats = run_length_stats([1, 2], max_hits=5, seed=0)
    assert isinstance(stats, RunLengthStats)
    with pytest.raises(AttributeError):
        stats.mean = 3.0  # type: ignore[misc]


def test_bootstrap_resamples_are_scipys_default() -> None:
    import inspect

    default = inspect.signature(scipy.stats.bootstrap).parameters["n_resamples"].default
    assert results.BOOTSTRAP_RESAMPLES == default


def test_no_mean_is_printed_bare_by_the_commands(tmp_path, short_learning_stages) -> None:
    """One run has no interval, and every command says so beside the mean (compare, curve,
    reproduce, soak and practice printed it bare)."""
    from click.testing import CliRunner

    from juggler.cli import main

    def out(*args: str) -> str:
        # Wide, so that a table keeps each cell on one line.
        result = CliRunner().invoke(main, list(args), env={"COLUMNS": "400"})
        assert result.exit_code == 0, result.output
        return " ".join(result.stdout.split())

    one = ["--runs", "1", "--max-hits", "3", "--jobs", "1"]
    for text in (
        out("juggle", "--world", "ideal", *one),
        out("compare", "--learners", "constant", "--worlds", "lab1989", "--seeds", "0",
            "--practice-hits", "5", "--no-floor", *one, "--out", str(tmp_path / "c")),
        out("curve", "--learners", "constant", "--world", "lab1989", "--seeds", "0",
            "--budgets", "5", *one, "--out", str(tmp_path / "k")),
        out("reproduce", "--world", "ideal", "--drops", "2", *one, "--out",
            str(tmp_path / "r")),
        out("soak", "--world", "ideal", "--hits", "3", "--jobs", "1"),
    ):
        assert "(no CI: one run)" in text, text


def test_session_interval_takes_the_session_as_the_unit() -> None:
    """Runs of one practice session share its learner: sessions far apart make the interval
    over sessions wider than the runs' own (which treats every run as independent); it is
    the t interval of the session means (equal sizes), cut at 0."""
    from juggler.experiments.results import pooled_run_length_stats, session_mean_interval

    apart = [[100 + k for k in range(10)], [300 + k for k in range(10)],
             [500 + k for k in range(10)], [200 + k for k in range(10)]]
    stats = pooled_run_length_stats(apart, max_hits=10_000, seed=0)
    assert stats.sessions == 4 and stats.runs == 40
    means = np.array([104.5, 304.5, 504.5, 204.5])
    half = scipy.stats.t.ppf(0.975, 3) * means.std(ddof=1) / 2
    assert stats.ci95_sessions == pytest.approx((means.mean() - half, means.mean() + half))
    assert (stats.ci95_sessions[1] - stats.ci95_sessions[0]
            > 2 * (stats.ci95[1] - stats.ci95[0]))
    assert stats.between_sessions_ci95 == stats.ci95_sessions
    assert stats.error_bar() == pytest.approx((half, half))
    assert stats.to_dict()["ci95_sessions"] == list(stats.ci95_sessions)
    # Unequal sizes: the pooled mean weighs each session by its runs.
    low, high = session_mean_interval([[1, 1, 1, 1], [6]])
    # m = (4 + 6) / 5 = 2; weights n_s / mean(n) = 1.6 and 0.4, so se^2 = (1.6^2 (1 - 2)^2 +
    # 0.4^2 (6 - 2)^2) / (2 1) = 2.56: m +- t_1 1.6, cut at 0 below (unweighted: se 2.92).
    from scipy.stats import t

    assert low == 0.0 and high == pytest.approx(2.0 + t.ppf(0.975, 1) * 1.6, rel=1e-12)
    assert session_mean_interval([[1, 1, 1, 1], [6]], max_hits=6)[1] == 6.0  # and at the cap
    # One session: no interval over sessions, and the runs' interval is the one to use.
    one = pooled_run_length_stats(apart[:1], max_hits=10_000, seed=0)
    assert one.ci95_sessions is None and one.between_sessions_ci95 == one.ci95
    assert results.session_interval_text(one) == "no CI: one seed"
    capped = pooled_run_length_stats([[10, 10], [10, 10]], max_hits=10, seed=0)
    assert capped.ci95_sessions == (10.0, 10.0)  # every session at the cap: no width
    assert results.session_interval_text(capped) == "no CI: every seed the same mean"
    assert session_mean_interval([[3, 4], [3, 4]]) == (3.5, 3.5)
    # Outputs of a single set of runs keep their keys.
    assert "ci95_sessions" not in run_length_stats([1, 2, 3], max_hits=10, seed=0).to_dict()


def test_interval_text_of_equal_runs_is_not_an_interval_of_no_width() -> None:
    """Every run at the cap gave "95 % CI 50.00-50.00", which reads as certainty."""
    capped = results.run_length_stats([50, 50, 50, 50], max_hits=50, seed=0)
    assert capped.ci95 == (50.0, 50.0)  # the JSON keeps the bootstrap's own interval
    assert results.interval_text(capped.ci95, capped.runs, prefix="95 % CI ") == (
        " (no CI: every run the same length)")
    varied = results.run_length_stats([3, 50, 50, 50], max_hits=50, seed=0)
    assert results.interval_text(varied.ci95, varied.runs).startswith(" (")
    assert "no CI" not in results.interval_text(varied.ci95, varied.runs)


def test_paired_ratio_interval_resamples_the_runs_together() -> None:
    """A learner that keeps the ball up exactly twice as long as the noise floor run for run
    has the ratio 2 in every paired resample: no width; resampled apart, the runs' own
    spread would give it one. Unequal lengths or no hits below: none."""
    from juggler.experiments.report.markdown import _floor_share
    from juggler.experiments.results import paired_ratio_interval, ratio_confidence_interval

    floor = np.random.default_rng(2).integers(5, 300, 20)
    assert paired_ratio_interval(2 * floor, floor, seed=0) == pytest.approx((2.0, 2.0))
    low, high = ratio_confidence_interval(2 * floor, floor, seed=0)
    assert low < 1.8 and high > 2.2
    assert paired_ratio_interval(floor[:5], floor, seed=0) is None
    assert paired_ratio_interval(floor, 0 * floor, seed=0) is None
    noisy = floor + np.random.default_rng(3).integers(-5, 50, 20)
    text = _floor_share("gp", run_length_stats(noisy, max_hits=1000, seed=0),
                        run_length_stats(floor, max_hits=1000, seed=0), seed=0)
    low, high = paired_ratio_interval(noisy, floor, seed=0)
    share = 100 * noisy.mean() / floor.mean()
    assert text == f"gp {share:.0f} % (95 % CI {100 * low:.0f}-{100 * high:.0f})"
    assert low < noisy.mean() / floor.mean() < high


def test_figures_mark_a_mean_without_an_interval(tmp_path, monkeypatch) -> None:
    """A bar or point with no interval was drawn with no error bar, as if it had no spread:
    compare's and curve's figures now say "no CI" beside it (and still count capped runs)."""
    from juggler.experiments import compare, curve, plotting
    from juggler.experiments.results import pooled_run_length_stats

    drawn = []
    real = plotting.new_figure

    def keeping(**kwargs):
        fig = real(**kwargs)
        drawn.append(fig)
        return fig

    monkeypatch.setattr(compare, "new_figure", keeping)
    monkeypatch.setattr(curve, "new_figure", keeping)
    one_run = pooled_run_length_stats([[7]], max_hits=10, seed=0)
    capped = pooled_run_length_stats([[10, 3], [10, 10]], max_hits=10, seed=0)
    comparison = compare.Comparison(entries=(), pooled={("a", "w"): one_run, ("b", "w"): capped},
                                    settings={"seeds": [0, 1], "max_hits": 10})
    compare._plot_means(comparison, tmp_path / "means.png")
    curves = curve.LearningCurves(entries=(), points={("a", 5): one_run, ("a", 10): capped},
                                  settings={"learners": ["a"], "budgets": [5, 10],
                                            "seeds": [0, 1], "world": "w", "max_hits": 10})
    curve._plot(curves, tmp_path / "curve.png")
    bars, points = ([t.get_text() for t in fig.axes[0].texts] for fig in drawn)
    assert bars == ["no CI", "3/4\ncapped"]
    assert points == ["no CI", "3/4"]


@pytest.mark.parametrize("label", ["gp",
                                   "/home/someone/experiments/my_learner.py:RunningCorrection"])
def test_compare_means_figure_has_room_for_a_long_learner_label(tmp_path, monkeypatch,
                                                                label) -> None:
    """A user's learner labelled by its path squeezed the axes to nothing (matplotlib's
    "constrained_layout not applied" warning) and cut the legend off the figure."""
    import warnings

    from juggler.experiments import compare, plotting
    from juggler.experiments.results import pooled_run_length_stats

    drawn = []
    real = plotting.new_figure

    def keeping(**kwargs):
        drawn.append(real(**kwargs))
        return drawn[-1]

    monkeypatch.setattr(compare, "new_figure", keeping)
    stats = pooled_run_length_stats([[7, 3], [5, 9]], max_hits=10, seed=0)
    comparison = compare.Comparison(entries=(), pooled={(label, "lab1989"): stats},
                                    settings={"seeds": [0, 1], "max_hits": 10})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the layout's warning fails the test
        compare._plot_means(comparison, tmp_path / "means.png")
    (fig,) = drawn
    renderer = fig.canvas.get_renderer()
    figure_box = fig.bbox
    legend_box = fig.axes[0].get_legend().get_window_extent(renderer)
    assert figure_box.x0 <= legend_box.x0 and legend_box.x1 <= figure_box.x1
    axes_box = fig.axes[0].get_window_extent(renderer)
    assert axes_box.width >= fig.dpi  # the axes not squeezed: at least an inch wide
