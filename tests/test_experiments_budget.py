"""The error budget: each imperfection measured alone on the noise-only twin, or removed."""

from __future__ import annotations

import dataclasses
import json

import pytest
from click.testing import CliRunner

from juggler.cli import main
from juggler.experiments.budget import error_budget, imperfections
from juggler.experiments.parallel import Executor
from juggler.world.params import load_world


def _ideal_with(**paddle) -> object:
    ideal = load_world("ideal")
    return dataclasses.replace(ideal, name="ideal+", paddle=dataclasses.replace(ideal.paddle,
                                                                               **paddle))


def test_budget_imperfections_are_the_departures_from_ideal() -> None:
    assert imperfections(load_world("ideal")) == ()
    world = _ideal_with(restitution=0.8, restitution_std=0.003)
    assert imperfections(world) == ("paddle.restitution",)  # the std is a random term
    lab = imperfections(load_world("lab1989"))
    assert "paddle.surface_curvature_per_m" in lab and "arm.joint_zero_offset_rad" in lab
    assert not any(k.startswith("simulation.") for k in lab)


def test_budget_a_livelier_ball_alone_explains_the_gap_and_raises_the_apex() -> None:
    """ideal + a livelier ball (e 0.72 -> 0.85) than the robot's estimate: alone on the
    (noise-free) twin it is the whole world, so it explains the whole gap; the first hit rises
    too high (z error > 0.1 m; an analytic check: apex ~ (e_true/e_est)^2 x 1 m - 1 m)."""
    world = _ideal_with(restitution=0.85)
    budget = error_budget(world, mode="alone", drops=2, runs=2, max_hits=4, seed=0,
                          executor=Executor(1))
    [only] = budget.conditions
    assert only.key == "paddle.restitution"
    assert only.runs.hits == budget.world_condition.runs.hits
    if budget.floor.runs.mean != budget.world_condition.runs.mean:
        assert only.share_of_gap == pytest.approx(1.0)
    expected_z = (0.85 / 0.72) ** 2 - 1.0
    assert only.first_hit_error_m[2] == pytest.approx(expected_z, abs=0.15)
    assert budget.world_condition.first_hit_error_m[2] > 0.1


def test_budget_cli_writes_table_chart_and_json(tmp_path) -> None:
    result = CliRunner().invoke(main, [
        "budget", "--world", "ideal", "--set", "paddle.restitution=0.8", "--drops", "2",
        "--runs", "2", "--max-hits", "3", "--mode", "removed", "--jobs", "1", "--out",
        str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["mode"] == "removed"
    assert summary["world_version"] == load_world("ideal").version
    assert [c["key"] for c in summary["imperfections"]] == ["paddle.restitution"]
    for name in ("budget.json", "budget.md", "budget.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_budget_same_numbers_for_any_jobs() -> None:
    """Every condition juggles the same seeds: in one process (the seed objects shared by
    the conditions) as on workers (each task a copy of them). Before the seeds were spawned
    without changing them (juggler.seeding), one process gave each later condition other
    draws."""
    world = load_world("lab1989")
    one, two = (error_budget(world, mode="removed", drops=2, runs=2, max_hits=6, seed=1,
                             executor=Executor(jobs)).to_dict() for jobs in (1, 2))
    assert one == two
