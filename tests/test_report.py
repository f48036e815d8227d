"""The report writer of ``juggler reproduce``: files, tables, figures, partial results."""

from __future__ import annotations

import csv
import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from juggler.experiments import paper
from juggler.experiments.protocol import (
    BounceVariability,
    Check,
    ErrorMaps,
    LearningIteration,
    LearningStage,
    ProtocolHit,
    ProtocolResults,
    SeedSummary,
    StateModel,
)
from juggler.experiments.report import FILES, write_report
from juggler.experiments.results import HitResult, run_length_stats
from juggler.learning import ErrorMap, HitState
from juggler.task import TARGET

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
EDGES_M = (-0.25, -0.125, 0.0, 0.125, 0.25)


def _iteration(aim, result, trials, target=TARGET) -> LearningIteration:
    return LearningIteration(aim=aim, result=result, trials=trials,
                             error=tuple(float(r - t) for r, t in zip(result, target,
                                                                      strict=True)))


def _error_map(rng: np.random.Generator, scale: float) -> ErrorMap:
    """A 4 x 4 map with one empty cell, (3, 0)."""
    mean = np.round(rng.normal(0.0, scale, (4, 4, 3)), 4)
    mean[..., 1] *= 2
    count = rng.integers(1, 20, (4, 4))
    mean[3, 0] = np.nan
    count[3, 0] = 0
    return ErrorMap(mean=mean, count=count, edges_m=np.array(EDGES_M))


def _hit(hit: int, target=TARGET) -> HitResult:
    result = (0.01 * hit, -0.02, target[2] + 0.005 * hit)
    return HitResult(hit=hit, time_s=0.55 * hit, executed=True, success=hit < 3,
                     state=HitState(hit_index=hit, contact_xy_m=(0.01, -0.02),
                                    incoming_velocity_mps=(0.1, 0.0, -5.4)),
                     target=target, aim=target, result=result, true_result=result,
                     true_contact_xy_m=(0.012, -0.018))


def make_results(target=TARGET) -> ProtocolResults:
    rng = np.random.default_rng(1989)
    juggling = {
        "none": run_length_stats([1, 2, 4, 2, 1, 3], max_hits=70, seed=1),
        "constant": run_length_stats([3, 8, 23, 5, 9, 4], max_hits=70, seed=2),
        "state_based": run_length_stats([7, 21, 70, 15, 12, 30], max_hits=70, seed=3),
    }
    return ProtocolResults(
        world="lab1989", world_version=1, world_hash="abc123", seed=7,
        juggler_version="0.1.0", target=target,
        bounce_variability=BounceVariability(drops=200, landing_std_m=(0.0712, 0.0658),
                                             apex_std_m=0.0113, height_m=1.5),
        first_hit=LearningStage(
            iterations=(
                _iteration((0.0, 0.0, 1.0), (-0.241, 0.437, 1.198), 5, target),
                _iteration((0.241, -0.437, 0.802), (0.132, -0.218, 1.104), 5, target),
                _iteration((0.109, -0.219, 0.698), (-0.018, -0.061, 1.004), 5, target),
            ),
            learned_aim=(0.127, -0.158, 0.694), converged=True, rho=0.62),
        second_hit=LearningStage(
            iterations=(
                _iteration((0.127, -0.158, 0.694), (-0.081, 0.052, 1.163), 1, target),
                _iteration((0.208, -0.21, 0.531), (0.044, -0.03, 0.95), 1, target),
                _iteration((0.164, -0.18, 0.581), (0.011, 0.02, 1.006), 3, target),
            ),
            learned_aim=(0.061, -0.118, 0.836), converged=False),
        state_model=StateModel(
            terms=("1", "x", "y", "xy", "x2", "y2"),
            coefficients={"x": (-0.0812, 0.041, -0.391, -0.701, 1.2, -0.55),
                          "y": (0.1011, 0.2, -0.98, -1.7, 0.05, 7.1),
                          "z": (0.2104, -0.5, 0.2, -1.6, -2.2, -2.9)},
            r2={"x": 0.2712, "y": 0.5534, "z": 0.8121}, n_samples=52, rim_hits_excluded=3),
        juggling=juggling,
        error_maps=ErrorMaps(before=_error_map(rng, 0.1), after=_error_map(rng, 0.02),
                             edges_m=EDGES_M),
        elapsed_s=754.3,
        checks=(
            Check(name="first hit learned", target="error < 1σ in ≤ 6 iterations",
                  measured="3 iterations", passed=True),
            Check(name="state-based beats constant", target="mean ratio ≥ 1.5",
                  measured="2.98", passed=True),
            Check(name="second hit converges", target="error < 1σ | 9 iterations",
                  measured="not within 1σ", passed=False),
        ),
        other_seeds=(
            SeedSummary(seed=8, first_hit_error=(-0.21, 0.25, 0.12), first_hit_iterations=4,
                        juggling={"none": run_length_stats([1, 2, 3], max_hits=70, seed=8),
                                  "constant": run_length_stats([7, 8], max_hits=70, seed=8)},
                        state_r2=None, checks_passed=6, checks=7,
                        failed_checks=("constant at least 2x none",)),
        ),
        hits=tuple(ProtocolHit(condition="constant", run=r, hit=_hit(h, target))
                   for r in range(3) for h in range(1, 5)),
    )


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    results = make_results()
    paths = write_report(results, out)
    return results, paths, (out / "report.md").read_text(encoding="utf-8")


@pytest.fixture
def figures_stubbed(monkeypatch) -> None:
    """Every figure of the report written as the PNG signature alone, for tests of its text,
    JSON and files: matplotlib takes most of a report's ~10 s. The figures themselves are
    drawn by ``written`` (and ``test_conditions_not_run_and_maps_missing_still_write``)."""
    import juggler.experiments.report.files as files

    def signature_only(_what, path, **_options) -> Path:
        Path(path).write_bytes(PNG_SIGNATURE)
        return Path(path)

    for name in ("plot_learning_errors", "plot_hits_per_run", "plot_error_maps"):
        monkeypatch.setattr(files, name, signature_only)


def _section(text: str, start: str, end: str | None = None) -> str:
    i = text.index(start)
    j = text.index(end, i) if end else len(text)
    return text[i:j]


def test_report_writes_every_file_and_valid_pngs(written):
    _, paths, _ = written
    assert set(paths) == set(FILES)
    for name, path in paths.items():
        assert path.name == FILES[name]
        assert path.is_file() and path.stat().st_size > 0
        if path.suffix == ".png":
            data = path.read_bytes()
            assert data.startswith(PNG_SIGNATURE)
            assert len(data) > 10_000


def test_report_header_and_figure_links(written):
    _, _, text = written
    head = text[: text.index("## Checks")]
    assert "`lab1989`" in head and "| 7 |" in head and "0.1.0" in head
    assert "12 min 34 s" in head
    for name in ("first_hit_errors", "second_hit_errors", "error_maps", "hits_per_run"):
        assert f"]({FILES[name]})" in text


def test_report_checks_marked(written):
    _, _, text = written
    checks = _section(text, "## Checks", "## 1.")
    assert "| ✓ | first hit learned | error < 1σ in ≤ 6 iterations | 3 iterations |" in checks
    assert "| ✗ | second hit converges | error < 1σ \\| 9 iterations |" in checks
    assert "**2 of 3 checks passed.**" in checks


def test_report_checks_say_they_judge_point_values(written):
    _, _, text = written
    assert "A check is judged on the point values" in _section(text, "## Checks", "## 1.")


def test_report_sizes_the_first_error_against_the_papers(written):
    """This run's first error (-0.241, 0.437, 0.198) beside the paper's (-0.26, 0.46, 0.21)."""
    _, _, text = written
    ours = np.linalg.norm([-0.241, 0.437, 0.198])
    theirs = np.linalg.norm(paper.FIRST_HIT_ROWS[0].error)
    assert (f"This run's first error is {ours / theirs:.2f} times the paper's in size "
            f"({ours:.2f} m against {theirs:.2f} m).") in _section(text, "## 2.", "## 3.")
    # The paper's words read the axes as the tables do: -x left, +y forward.
    assert "−x, +y, +z, to the left, forward and too high" in text
    assert "reads its axes two ways" not in text


def test_report_explains_a_state_based_mean_far_above_the_papers() -> None:
    """Within twice the paper's 21 hits: nothing to explain; far above: why, and that the
    checks do not fail on it."""
    from juggler.experiments.report.markdown import _overshoot

    assert _overshoot(run_length_stats([20, 30, 25], max_hits=100, seed=0)) == []
    assert _overshoot(None) == []
    text = " ".join(_overshoot(run_length_stats([100, 60, 100, 64], max_hits=100, seed=0)))
    assert text.startswith(" The state-based mean here, 81.00 hits, is 3.9 times the paper's "
                           "21 (a lower bound: capped runs).")
    assert "`--state-fit-hits all`" in text and "do not fail on an overshoot" in text


def test_report_lists_its_departures_from_the_paper(written):
    from juggler.experiments.report.markdown import DEPARTURES

    _, _, text = written
    section = _section(text, "## Departures from the paper", "## What limits performance")
    assert len(DEPARTURES) >= 5
    for item in DEPARTURES:
        assert f"- {item}" in section
    assert "ground truth" in section and "--state-fit-hits all" in section


def test_report_bounce_table(written):
    _, _, text = written
    bounce = _section(text, "## 1.", "## 2.")
    assert "| σx, next landing x (m) | 0.071 | 0.07 | 1.02 |" in bounce
    assert "| σy, next landing y (m) | 0.066 | 0.07 |" in bounce
    assert "| σz, bounce apex z (m) | 0.011 | 0.01 |" in bounce
    assert "dropped from 1.50 m" in bounce and "200 drops" in bounce


def test_report_first_hit_tables(written):
    _, _, text = written
    first = _section(text, "## 2.", "## 3.")
    assert "target (0.00, 0.00, 1.00): land at the paddle centre" in first
    # This run's rows.
    assert ("| 1 | 5 | (0.000, 0.000, 1.000) | (-0.241, 0.437, 1.198) | "
            "(-0.241, 0.437, 0.198) | no (x, y, z) |") in first
    assert "| 3 | 5 | (0.109, -0.219, 0.698) | (-0.018, -0.061, 1.004) |" in first
    # The paper's Figure 2 rows.
    for i, row in enumerate(paper.FIRST_HIT_ROWS, start=1):
        aim = "(" + ", ".join(f"{v:.2f}" for v in row.aim) + ")"
        err = "(" + ", ".join(f"{v:.2f}" for v in row.error) + ")"
        assert f"| {i} | {aim} |" in first and err in first
    assert "| learned aim (m) | (0.127, -0.158, 0.694) | (0.13, -0.16, 0.67) |" in first
    assert "| iterations | 3 | 4 |" in first
    assert "| ρ(I − J G) of its update, J from its trials | 0.62 (converges) | – |" in first


def test_report_second_hit_table(written):
    _, _, text = written
    second = _section(text, "## 3.", "## 4.")
    assert "| start aim (m) | (0.127, -0.158, 0.694) | (0.13, -0.16, 0.67) |" in second
    assert "| final aim (m) | (0.061, -0.118, 0.836) | (0.06, -0.12, 0.84) |" in second
    assert "| iterations | 3 | 9 |" in second  # "over nine learning iterations"
    assert "| 3 | 3 | (0.164, -0.180, 0.581) |" in second
    assert "| converged (every error component < 1σ) | no | yes |" in second
    assert ("| ρ(I − J G) of its update, J from its trials | – (its trials do not determine J: "
            "their aims varied in too few directions, or no trial met the face) | – |" in second)


def test_report_errors_are_against_the_runs_own_target(tmp_path, figures_stubbed):
    """A run with a target other than the paper's: the report states that target, and every
    error shown is result − that target (the old report measured against the paper's)."""
    target = (0.1, -0.1, 0.9)
    results = make_results(target=target)
    text = write_report(results, tmp_path)["report"].read_text(encoding="utf-8")
    first = _section(text, "## 2.", "## 3.")
    assert "target (0.10, -0.10, 0.90); the paper's (0.00, 0.00, 1.00)" in first
    # result (-0.241, 0.437, 1.198) - target (0.1, -0.1, 0.9)
    assert "| error before learning (m) | (-0.341, 0.537, 0.298) |" in first
    assert "| 3 | 5 | (0.109, -0.219, 0.698) | (-0.018, -0.061, 1.004) | " \
           "(-0.118, 0.039, 0.104) | no (x, z) |" in first
    second = _section(text, "## 3.", "## 4.")
    assert "| error at the start aim (m), its first trial | (-0.181, 0.152, 0.263) |" in second
    with (tmp_path / FILES["hits"]).open(newline="", encoding="utf-8") as f:
        for row in csv.DictReader(f):
            assert float(row["error_z_m"]) == pytest.approx(float(row["result_z_m"]) - 0.9)


def test_report_juggling_table_shows_ci_median_and_capped_runs(written):
    results, _, text = written
    jug = _section(text, "## 4.", "## 5.")
    state = results.juggling["state_based"]
    lo, hi = state.ci95
    assert state.capped_runs == 1 and state.median == 18.0
    assert (f"| state-based polynomial | 6 | 25.83 (95 % CI {lo:.2f}-{hi:.2f}), median 18, "
            "1 of 6 capped at 70 | 7 | 70 | – | 21 | 7 | 70 |") in jug
    assert "| no learning | 6 | 2.17 (95 % CI " in jug and ", median 2, 0 of 6 capped at 70 " \
        "| 1 | 4 | – | ~2 | – | 4 |" in jug
    # The ratios as the checks give them: with why there is no interval (6 runs: too few for
    # a bootstrap's), and a lower bound where the numerator has capped runs.
    assert ("constant correction / no learning (paper 4.0×): 4.00x (no CI: fewer than 10 "
            "runs)") in jug, jug
    assert re.search(r"state-based polynomial / no learning \(paper 10\.5×\): [\d.]+x \(no CI: "
                     r"fewer than 10 runs\); 1 of 6 state-based runs capped: a lower bound", jug)
    # The checks' own text, from the same seed: the same interval in both places.
    from juggler.experiments.protocol import ratio_text

    assert ratio_text(results.juggling, "state_based", "none", seed=results.seed) in jug


def test_report_other_seeds_table(written):
    results, _, text = written
    jug = _section(text, "## 4.", "## 5.")
    other = results.other_seeds[0].juggling["none"]
    assert ("| 7 (this run) | (-0.24, 0.44, 0.20) | 3 | 2.17 (95 % CI ") in jug
    assert "| 0.27, 0.55, 0.81 | 2 of 3 (failed: second hit converges) |" in jug
    assert (f"| 8 | (-0.21, 0.25, 0.12) | 4 | 2.00 (95 % CI {other.ci95[0]:.2f}-"
            f"{other.ci95[1]:.2f}), median 2, 0 of 3 capped at 70 |") in jug
    assert "| not run | – | 6 of 7 (failed: constant at least 2x none) |" in jug
    # All seeds' runs pooled (here the seeds juggled different numbers of runs, so not the
    # mean of their means), each with its interval and capped runs, as every other cell.
    # Beside the runs' interval, the one over seeds (each seed's runs share its learning).
    from juggler.experiments.results import session_mean_interval

    row = next(line for line in jug.splitlines() if line.startswith("| **all seeds' runs** "))
    cells = [c.strip() for c in row.split("|")[4:7]]
    seeds = [results.summary(), *results.other_seeds]
    for cell, condition in zip(cells, ("none", "constant", "state_based"), strict=True):
        sessions = [s.juggling[condition].hits for s in seeds if condition in s.juggling]
        hits = [h for session in sessions for h in session]
        runs = len(hits)
        assert cell.startswith(f"{sum(hits) / runs:.2f} (95 % CI "), cell
        assert f" of {runs} capped at " in cell, cell
        over = session_mean_interval(sessions, max_hits=70)
        assert cell.endswith("; over seeds no CI: one seed" if over is None
                             else f"; over seeds {over[0]:.2f}-{over[1]:.2f}"), cell


def test_report_state_model_table(written):
    _, _, text = written
    model = _section(text, "## 5.", "## 6.")
    assert ("| Δaim_x | paper | -0.089 | 0.037 | -0.426 | -0.772 | 1.385 | -0.603 | 0.24 |"
            in model)
    assert "| Δaim_y | paper | 0.092 | 0.188 | -1.020 | -1.812 | 0.037 | 7.517 | 0.60 |" in model
    assert ("| Δaim_x | this run | -0.081 | 0.041 | -0.391 | -0.701 | 1.200 | -0.550 | 0.27 |"
            in model)
    assert ("Fitted to 52 hits (the paper: 160): each constant-correction run's hits from its "
            "second on, its first hit having an aim of its own (section 2 above); 3 hits predicted "
            "over the paddle's rim were "
            "left out" in model)


def test_report_one_rim_hit_in_the_singular(tmp_path, figures_stubbed):
    results = make_results()
    one = dataclasses.replace(results, state_model=dataclasses.replace(
        results.state_model, rim_hits_excluded=1))
    write_report(one, tmp_path)
    text = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "; 1 hit predicted over the paddle's rim was left out" in text


def test_report_error_map_summary(written):
    results, _, text = written
    maps = _section(text, "## 6.")
    before = results.error_maps.before
    x, count = before.mean[..., 0], before.count
    ok = np.isfinite(x)
    expected = np.average(np.abs(x[ok]), weights=count[ok])
    # The range over the cells of at least 5 hits: a cell of one hit is as noisy as a bounce.
    enough = ok & (count >= 5)
    assert 0 < enough.sum() < ok.sum()  # the fixture has cells of both kinds
    spread = x[enough].max() - x[enough].min()
    assert f"| x | {expected:.3f} | {spread:.3f} |" in maps
    assert "over the cells of at least 5 hits" in maps
    assert f"| hits mapped | {int(count.sum())} |" in maps


def test_results_json_is_to_dict(written):
    results, paths, _ = written
    assert json.loads(paths["results"].read_text(encoding="utf-8")) == json.loads(
        json.dumps(results.to_dict()))


def test_results_json_writes_nan_as_null(tmp_path, figures_stubbed):
    results = make_results()
    bounce = dataclasses.replace(results.bounce_variability, apex_std_m=float("nan"))
    paths = write_report(dataclasses.replace(results, bounce_variability=bounce), tmp_path)
    loaded = json.loads(paths["results"].read_text(encoding="utf-8"))
    assert loaded["bounce_variability"]["apex_std_m"] is None
    assert loaded["error_maps"]["before"]["x"][3][0] is None  # the empty cell


def test_hits_csv_header_and_rows(written):
    results, paths, _ = written
    with paths["hits"].open(newline="", encoding="utf-8") as f:
        table = list(csv.reader(f))
    first = results.hits[0].row()
    assert table[0] == list(first)
    assert table[0][:3] == ["condition", "run", "hit"]
    assert len(table) == 1 + len(results.hits)
    assert table[1] == [str(v) for v in first.values()]
    # The first hit of make_results, column by column from what the fixture built.
    row = dict(zip(table[0], table[1], strict=True))
    assert (row["condition"], row["run"], row["hit"], row["success"]) == (
        "constant", "0", "1", "True")
    assert [float(row[f"state_{c}"]) for c in ("x_m", "y_m", "vz_mps")] == [0.01, -0.02, -5.4]
    assert [float(row[f"aim_{c}_m"]) for c in "xyz"] == list(TARGET)
    for axis, value in zip("xyz", (0.01, -0.02, TARGET[2] + 0.005), strict=True):
        assert float(row[f"result_{axis}_m"]) == pytest.approx(value)
        assert float(row[f"error_{axis}_m"]) == pytest.approx(value - TARGET["xyz".index(axis)])
    assert (float(row["true_contact_x_m"]), float(row["true_contact_y_m"])) == (0.012, -0.018)


def test_conditions_not_run_and_maps_missing_still_write(tmp_path):
    results = make_results()
    before = results.error_maps.before
    empty_y = before.mean.copy()
    empty_y[..., 1] = np.nan  # a whole component with no finite cell
    results = dataclasses.replace(
        results, state_model=None, other_seeds=(), hits=(),
        juggling={c: s for c, s in results.juggling.items() if c != "state_based"},
        error_maps=ErrorMaps(before=before._replace(mean=empty_y), after=None,
                             edges_m=EDGES_M))
    paths = write_report(results, tmp_path)
    text = paths["report"].read_text(encoding="utf-8")
    assert "| state-based polynomial | not run | – | – | – |" in text
    assert "state-based polynomial / constant correction (paper 2.6×): –" in text
    assert "The state-based model was not fitted in this run." in text
    assert "| Δaim_z | paper |" in text and "| Δaim_z | this run |" not in text
    assert "| y | – | – | – | – |" in text
    assert "### The same protocol with other seeds" not in text
    assert paths["error_maps"].read_bytes().startswith(PNG_SIGNATURE)
    assert paths["hits"].read_text(encoding="utf-8") == ""


def test_no_error_maps_means_no_figure(tmp_path):
    results = dataclasses.replace(make_results(),
                                  error_maps=ErrorMaps(before=None, after=None,
                                                       edges_m=EDGES_M))
    paths = write_report(results, tmp_path)
    assert "error_maps" not in paths and not (tmp_path / FILES["error_maps"]).exists()
    text = paths["report"].read_text(encoding="utf-8")
    assert "The error maps were not measured in this run." in text
    assert FILES["error_maps"] not in text


def test_report_interrupted_while_writing_leaves_the_folder_as_it_was(tmp_path, monkeypatch,
                                                                      figures_stubbed):
    """A reproduce interrupted while it wrote (its last second or two) left a folder that
    mixed two runs: the new results.json and hits.csv beside the old report.md. The files
    are now written in a hidden folder and renamed onto their names together."""
    import juggler.experiments.report.files as files

    results = make_results()
    first = write_report(results, tmp_path)
    before = {path.name: path.read_bytes() for path in first.values()}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    render_markdown = files.render_markdown
    monkeypatch.setattr(files, "render_markdown", interrupted)  # the last file written
    with pytest.raises(KeyboardInterrupt):
        write_report(dataclasses.replace(results, seed=results.seed + 1), tmp_path)
    assert {p.name for p in tmp_path.iterdir()} == set(before)  # no hidden folder left
    assert {name: (tmp_path / name).read_bytes() for name in before} == before
    monkeypatch.setattr(files, "render_markdown", render_markdown)
    again = write_report(dataclasses.replace(results, seed=results.seed + 1), tmp_path)
    assert {p.name for p in tmp_path.iterdir()} == set(before)
    assert again["results"] == tmp_path / "results.json"
    assert json.loads(again["results"].read_text())["seed"] == results.seed + 1


def test_report_removes_the_hidden_folders_of_killed_writers(tmp_path, figures_stubbed):
    """A SIGKILL while writing left OUT/.writing-*; no later run removed it."""
    import os

    dead = tmp_path / ".writing-999999999-abc"  # no such process
    dead.mkdir()
    (dead / "results.json").write_text("{")
    mine = tmp_path / f".writing-{os.getpid()}-xyz"  # a live writer's
    mine.mkdir()
    write_report(make_results(), tmp_path)
    assert not dead.exists() and mine.exists()
