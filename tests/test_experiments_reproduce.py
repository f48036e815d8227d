"""Smoke test of ``juggler reproduce`` with a tiny budget: every output, the results shape."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import SHORT_STAGES

from juggler.cli import main


def test_reproduce_small_budget_writes_every_output(tmp_path: Path,
                                                    short_learning_stages) -> None:
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["reproduce", "--world", "lab1989", "--seed", "1",
                                       "--drops", "10", "--runs", "3", "--max-hits", "8",
                                       "--out", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("report.md", "results.json", "hits.csv", "first_hit_errors.png",
                 "second_hit_errors.png", "error_maps.png", "hits_per_run.png"):
        assert (out / name).is_file(), name
    results = json.loads((out / "results.json").read_text())
    assert set(results["juggling"]) == {"none", "constant", "state_based"}
    for condition in results["juggling"].values():
        assert len(condition["hits"]) == 3
        assert all(0 <= h <= 8 for h in condition["hits"])
    assert len(results["bounce_variability"]["landing_std_m"]) == 2
    # The stages were given up where short_learning_stages says (in full: 3 and 16 here).
    assert len(results["first_hit"]["iterations"]) <= SHORT_STAGES["first_hit_max_iterations"]
    assert (len(results["second_hit"]["iterations"])
            <= SHORT_STAGES["second_hit_max_iterations"])
    for stage in ("first_hit", "second_hit"):  # each stage's ρ(I - J G), from its trials:
        # a few iterations, each one aim, do not determine J in every direction
        assert len(results[stage]["iterations"]) <= 4 and results[stage]["rho"] is None
    first = results["first_hit"]["iterations"][0]
    assert first["aim"] == [0.0, 0.0, 1.0]
    assert first["error"] == [r - t for r, t in zip(first["result"], [0.0, 0.0, 1.0],
                                                    strict=True)]
    assert results["state_model"]["terms"] == ["1", "x", "y", "xy", "x2", "y2"]
    assert set(results["state_model"]["r2"]) == {"x", "y", "z"}
    assert "state_model_unfitted" not in results
    rows = (out / "hits.csv").read_text().splitlines()
    assert rows[0].startswith("condition,run,hit")
    assert len(rows) > 1 + 3
    # The first hit's learned aim tried on the second hit, 10 trials averaged with their
    # standard error, for the non-transfer check; its trials are in hits.csv.
    transfer = results["transfer"]
    learned = results["first_hit"]["learned_aim"]
    assert transfer["trials"] == 10 and transfer["aim"] == pytest.approx(learned, abs=1e-12)
    assert transfer["error"] == pytest.approx(
        [r - t for r, t in zip(transfer["result"], [0.0, 0.0, 1.0], strict=True)])
    assert len(transfer["error_se"]) == 3 and min(transfer["error_se"]) > 0.0
    assert sum(row.startswith("transfer,") for row in rows) >= 10 * 2  # hits 1 and 2
    (check,) = [c for c in results["checks"] if c["name"].endswith("transfer to the second hit")]
    assert "(10 trials averaged)" in check["measured"] and "and t SE" in check["measured"]
    # The versions the numbers depend on are recorded beside them, and in the report.
    import mujoco

    import juggler
    assert results["software"] == juggler.software_versions()
    assert results["software"]["mujoco"] == mujoco.__version__
    assert f"| {mujoco.__version__} |" in (out / "report.md").read_text()


def test_reproduce_too_few_practice_hits_skips_the_state_based_condition(
        tmp_path: Path, short_learning_stages) -> None:
    """Two runs of at most 4 hits give fewer constant-correction hits than the polynomial's
    6 coefficients: the state-based condition is reported as not run, nothing crashes."""
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["reproduce", "--world", "lab1989", "--seed", "1",
                                       "--drops", "10", "--runs", "2", "--max-hits", "4",
                                       "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "state-based model was not fitted" in result.output
    results = json.loads((out / "results.json").read_text())
    assert results["state_model"] is None
    assert "fewer practice hits than the state-based polynomial's 6 coefficients" in results[
        "state_model_unfitted"]  # the JSON says why, as the table does
    assert set(results["juggling"]) == {"none", "constant"}
    assert "The state-based model was not fitted in this run." in (
        out / "report.md").read_text()
    state_checks = [c for c in results["checks"] if "state-based" in c["name"]]
    assert state_checks and not any(c["passed"] for c in state_checks)


def test_reproduce_rejects_impossible_options() -> None:
    result = CliRunner().invoke(main, ["reproduce", "--world", "lab3000"])
    assert result.exit_code == 2
    assert "unknown world" in result.output


def test_reproduce_other_seeds_tabulated(tmp_path: Path, short_learning_stages) -> None:
    """--other-seeds runs the protocol again per seed; the report tabulates each seed's means
    and checks beside this run's."""
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["reproduce", "--seed", "1", "--drops", "10", "--runs",
                                       "2", "--max-hits", "4", "--other-seeds", "2",
                                       "--out", str(out)])
    assert result.exit_code == 0, result.output
    results = json.loads((out / "results.json").read_text())
    [other] = results["other_seeds"]
    assert other["seed"] == 2 and other["checks"] == 9
    assert 0.0 <= other["none_mean"] <= 4.0 and 0.0 <= other["constant_mean"] <= 4.0
    assert len(other["first_hit_error"]) == 3 and other["first_hit_iterations"] >= 1
    assert len(other["failed_checks"]) == 9 - other["checks_passed"]
    for condition in ("none", "constant"):  # the statistics the report's table gives
        stats = other["juggling"][condition]
        assert stats["mean"] == other[f"{condition}_mean"] and len(stats["hits"]) == 2
        assert {"ci95", "median", "capped_runs"} <= set(stats)
    assert "| 2 | " in (out / "report.md").read_text()
    # The closing line gives seed 1's protocol time (the report's) and the whole command's.
    text = " ".join(result.output.split())  # rich wraps lines to the terminal's width
    assert re.search(r"\(\d+ s for seed 1's protocol, \d+ s in all\)", text), text


def test_reproduce_rejects_bad_other_seeds() -> None:
    for bad in ("1,x", "1,1", "0", "-3"):
        result = CliRunner().invoke(main, ["reproduce", "--seed", "0", "--other-seeds", bad])
        assert result.exit_code == 2, (bad, result.output)
        assert "--other-seeds" in result.output, result.output
        assert "Traceback" not in result.output


def test_reproduce_beyond_adds_the_learners_table_and_curves(tmp_path: Path, monkeypatch,
                                                             short_learning_stages) -> None:
    """--beyond practises each learner once, evaluates it after each budget beside the noise
    floor on the same runs, and the report and results.json carry the table and the curve.
    Budgets shrunk to 6 and 12 hits (the real ones are 25-210) to keep the test short."""
    from juggler.experiments import beyond

    monkeypatch.setattr(beyond, "LEARNERS", ("polynomial", "rls", "gp"))
    monkeypatch.setattr(beyond, "BUDGETS", (6, 12))
    monkeypatch.setattr(beyond, "HALF_BUDGET", 6)
    monkeypatch.setattr(beyond, "PAPER_BUDGET", 12)
    import importlib.util

    real_find_spec = importlib.util.find_spec  # scikit-learn hidden: gp cannot be built
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "sklearn" else real_find_spec(name, *a))
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["reproduce", "--seed", "1", "--drops", "10", "--runs",
                                       "2", "--max-hits", "4", "--beyond", "--beyond-runs",
                                       "2", "--beyond-max-hits", "6", "--out", str(out)])
    assert result.exit_code == 0, result.output
    extra = json.loads((out / "results.json").read_text())["beyond"]
    assert extra["budgets"] == [6, 12] and extra["runs"] == 2 and extra["max_hits"] == 6
    points = {(p["learner"], p["practice_hits"]): p for p in extra["curves"]}
    assert set(points) == {(n, b) for n in ("polynomial", "rls") for b in (6, 12)}
    assert all(len(p["hits"]) == 2 and all(0 <= h <= 6 for h in p["hits"])
               for p in points.values())
    assert len(extra["noise_floor"]["hits"]) == 2
    assert "gp" in extra["skipped"] and "juggler[gp]" in extra["skipped"]["gp"]
    report = (out / "report.md").read_text()
    section = report[report.index("## Beyond the paper"):]
    assert "| polynomial | " in section and "| rls | " in section
    assert "noise floor" in section and "Left out: gp" in section
    assert "![mean hits against practice hits" in section
    assert (out / "beyond" / "learning_curve.png").is_file()
    assert "Half the practice: rls" in section
    half = next(line for line in section.splitlines() if "Half the practice" in line)
    # Each mean with its interval, or why it has none (this tiny run's are all equal runs),
    # and the ratio's (2 runs: too few for its bootstrap), and that the pick favours it.
    assert half.count("95 % CI") + half.count("(no CI: ") == 3, half
    assert "× (no CI: fewer than 10 runs); picked as the best of" in half, half
    assert half.count(" capped at ") == 2, half


def test_reproduce_state_fit_hits_all_fits_the_rim_hits_too(tmp_path: Path,
                                                            short_learning_stages) -> None:
    """--state-fit-hits all: the same practice (the stages before the fit are the same
    seed's), fitted to every measured hit, so exactly the face fit's excluded rim hits more;
    the results and the report say which."""
    args = ["reproduce", "--world", "lab1989", "--seed", "1", "--drops", "10", "--runs", "4",
            "--max-hits", "8", "--jobs", "1"]
    fits = {}
    for choice in ("face", "all"):
        out = tmp_path / choice
        result = CliRunner().invoke(main, [*args, "--state-fit-hits", choice, "--out", str(out)])
        assert result.exit_code == 0, result.output
        fits[choice] = json.loads((out / "results.json").read_text())
        report = (out / "report.md").read_text()
        assert fits[choice]["state_model"]["fitted_hits"] == choice
        if choice == "all":
            assert "every measured hit, those predicted over the paddle's rim too" in report
    face, every = fits["face"]["state_model"], fits["all"]["state_model"]
    assert fits["face"]["juggling"]["constant"] == fits["all"]["juggling"]["constant"]
    assert every["rim_hits_excluded"] == 0 and face["rim_hits_excluded"] >= 1
    assert every["n_samples"] == face["n_samples"] + face["rim_hits_excluded"]
    assert every["coefficients"] != face["coefficients"]
