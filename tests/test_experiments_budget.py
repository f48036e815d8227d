"""The error budget: each imperfection measured alone on the noise-only twin, or removed."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from juggler.cli import main
from juggler.experiments.budget import error_budget, imperfections
from juggler.experiments.parallel import Executor, juggling_run
from juggler.geometry import BALL_DIAMETER_M, GRAVITY_MPS2, RESTITUTION
from juggler.learning import NoLearner
from juggler.task import TARGET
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


def test_budget_one_failing_imperfection_alone_explains_the_whole_gap() -> None:
    """ideal + lab1989's joint zero offsets: the only imperfection, so alone on the
    (noise-free) twin it is the whole world and explains the whole gap, share exactly 1. The
    offsets make the robot fail (the first hit), while the twin (ideal) juggles to the cap, so
    the gap is really there."""
    world = load_world("ideal").with_value("arm.joint_zero_offset_rad",
                                           load_world("lab1989").arm.joint_zero_offset_rad,
                                           name="ideal+")
    calls = []
    budget = error_budget(world, mode="alone", drops=1, runs=2, max_hits=6, seed=0,
                          executor=Executor(1), progress=lambda n, total: calls.append((n, total)))
    # the total from the first call (a log's first line had no count), then up to it:
    # three worlds (the world, the twin, one imperfection) of 1 first hit and 2 runs each
    assert calls[0] == (0, 9) and calls[-1] == (9, 9)
    [only] = budget.conditions
    assert only.key == "arm.joint_zero_offset_rad"
    assert budget.floor.runs.hits == (6, 6)
    assert max(budget.world_condition.runs.hits) < 6  # the world fails: a real gap
    assert budget.floor.runs.mean - budget.world_condition.runs.mean > 1.0
    assert only.runs.hits == budget.world_condition.runs.hits
    assert only.share_of_gap == 1.0  # (floor - alone) / (floor - world), alone == world


def test_budget_a_livelier_ball_raises_the_first_apex_as_the_impact_law_says() -> None:
    """ideal + a livelier ball (e 0.72 -> 0.85) than the robot's estimate: the first hit rises
    too high. Analytic check: the paddle's normal speed is planned with e, s = (v_out + e v_in)
    / (1 + e) (v_in < 0), and the ball leaves at (1 + e_w) s - e_w v_in. The robot copes with
    it: every run reaches the cap, so there is no gap to share (None)."""
    world = _ideal_with(restitution=0.85)
    budget = error_budget(world, mode="alone", drops=2, runs=2, max_hits=4, seed=0,
                          executor=Executor(1))
    [only] = budget.conditions
    assert only.key == "paddle.restitution"
    assert budget.world_condition.runs.hits == budget.floor.runs.hits == (4, 4)
    assert only.share_of_gap is None
    # The incoming velocity of ideal's (noise-free) first drop, as the robot estimated it.
    first = juggling_run(world, NoLearner(), np.random.SeedSequence(0), 1).rows[0]
    v_in = first.state.incoming_velocity_mps[2]
    e, e_w, r, g = RESTITUTION, 0.85, 0.5 * BALL_DIAMETER_M, GRAVITY_MPS2
    v_out = math.sqrt(2.0 * g * (TARGET[2] - r))  # centre from the contact, z = r, to the apex
    s = (v_out + e * v_in) / (1.0 + e)
    expected_z = ((1.0 + e_w) * s - e_w * v_in) ** 2 / (2.0 * g) + r - TARGET[2]  # 0.354 m
    # 0.03 m: the law leaves out the arm's recoil under the ball, the contact found on the
    # raised paddle and MuJoCo's soft contact; together they put ideal's own first hit (e_w =
    # e, where the law gives exactly the target) 0.026 m high. The cruder (e_w / e)^2 - 1 m
    # (0.394 m) is outside it.
    assert only.first_hit_error_m[2] == pytest.approx(expected_z, abs=0.03)
    assert budget.world_condition.first_hit_error_m == only.first_hit_error_m


def test_budget_cli_writes_table_chart_and_json(tmp_path) -> None:
    result = CliRunner().invoke(main, [
        "budget", "--world", "ideal", "--set", "paddle.restitution=0.8", "--drops", "2",
        "--runs", "2", "--max-hits", "3", "--mode", "removed", "--jobs", "1", "--out",
        str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["mode"] == "removed"
    import juggler
    assert summary["software"] == juggler.software_versions()
    assert summary["world_version"] == load_world("ideal").version
    assert [c["key"] for c in summary["imperfections"]] == ["paddle.restitution"]
    # The twin that ran, by its hash: it is made by code, not named by the world's version.
    from juggler.world.params import apply_settings
    from juggler.world.twins import noise_only_twin

    world = apply_settings(load_world("ideal"), ["paddle.restitution=0.8"])
    assert summary["twin_hash"] == noise_only_twin(world).parameter_hash()
    for name in ("budget.json", "budget.md", "budget.png"):
        assert (tmp_path / name).stat().st_size > 0
    # Its log's lines count from the first (it was "error budget: runs, 0:00:00 elapsed"):
    # three worlds (the world, its twin, the world less its restitution) of 2 first hits
    # and 2 runs each
    assert result.stderr.splitlines()[0].startswith("error budget: 0/12 runs (0 %)")


def test_budget_same_numbers_for_any_jobs() -> None:
    """Every condition juggles the same seeds: in one process (the seed objects shared by
    the conditions) as on workers (each task a copy of them). Before the seeds were spawned
    without changing them (juggler.seeding), one process gave each later condition other
    draws."""
    world = load_world("lab1989")
    one, two = (error_budget(world, mode="removed", drops=2, runs=2, max_hits=6, seed=1,
                             executor=Executor(jobs)).to_dict() for jobs in (1, 2))
    assert one == two


def test_budget_measures_the_ball_s_drag_and_spin_with_the_air_as_one_imperfection() -> None:
    """The drag and Magnus coefficients act only in air, and the air only through them: alone
    on the airless twin each would change nothing (as every lab1989 budget said before). One
    condition carries the four, and it costs: the drag-free models misjudge the slowed ball,
    and the first hit falls 0.17 m short of the twin's (measured, 2 drops)."""
    lab = load_world("lab1989")
    world = load_world("ideal")
    for key in ("ball.drag_coefficient", "ball.magnus_coefficient", "air.density_kgpm3",
                "air.viscosity_pas"):
        world = world.with_value(key, lab.value(key), name="ideal+air")
    budget = error_budget(world, mode="alone", drops=2, runs=1, max_hits=2, seed=0,
                          executor=Executor(1))
    [air] = budget.conditions
    assert air.key == ("ball.drag_coefficient + ball.magnus_coefficient + air.density_kgpm3 + "
                       "air.viscosity_pas")
    drop = budget.floor.first_hit_error_m[2] - air.first_hit_error_m[2]
    assert drop > 0.05, drop  # 0 when each coefficient was put on the airless twin alone


def test_budget_footnote_is_the_mode_s_and_names_the_measured_error() -> None:
    """--mode removed showed the footnote written for alone, and nothing said what its
    negative shares mean; the first-hit error was not said to be the robot's measurement."""
    from juggler.experiments.budget import markdown_table

    world = load_world("ideal").with_value("arm.joint_zero_offset_rad",
                                           load_world("lab1989").arm.joint_zero_offset_rad,
                                           name="ideal+")
    for mode in ("alone", "removed"):
        text = markdown_table(error_budget(world, mode=mode, drops=1, runs=2, max_hits=3,
                                           seed=0, executor=Executor(1)))
        assert "first-hit error x, y, z (m), as the robot measured it" in text
        assert "an imperfection of the cameras alone changes it" in text
        assert ("a negative share: without it the runs were shorter" in text) == (
            mode == "removed")
        assert ("alone, an imperfection may cost more than the whole world" in text) == (
            mode == "alone")


def test_budget_on_the_terminal_is_a_table_and_says_why_there_are_no_shares(tmp_path) -> None:
    """The terminal had budget.md's markdown, wrapped mid-cell; and a budget without a gap
    (every run at a low cap) drew an empty chart and left the share column blank unsaid."""
    result = CliRunner().invoke(main, [
        "budget", "--world", "ideal", "--set", "paddle.restitution=0.85", "--drops", "2",
        "--runs", "2", "--max-hits", "4", "--jobs", "1", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "|---|" not in result.stdout and "┃ condition" in result.stdout
    said = " ".join(result.stdout.split())  # rich wraps the footnote to the terminal
    assert ("No shares: the world's runs were as long as its noise floor's (4.0 and 4.0 hits "
            "a run, 2 and 2 of 2 at the cap of 4), so there is no gap to share; a higher "
            "--max-hits may open one.") in said
    assert "No shares:" in (tmp_path / "budget.md").read_text()
    assert said.endswith("budget.json, budget.md, budget.png")


def test_share_interval_is_paired_over_runs_and_holds_the_share() -> None:
    """A share's interval resamples run k of every condition together. With the world 40
    hits and the part 1 hit below the floor run for run, every paired resample has the share
    1/40 exactly: no width (resampled apart, the runs' own spread would give it some). A
    share over a gap that is not told from 0 gets none: its ratio's interval is unbounded
    (a finite one, from the resamples, read (-213, 2015) here)."""
    from juggler.experiments.budget import share_interval

    rng = np.random.default_rng(0)
    floor = rng.integers(60, 200, 30)
    low, high = share_interval(floor, floor - 40, floor - 1, mode="alone", seed=1)
    assert low == pytest.approx(1 / 40) and high == pytest.approx(1 / 40)
    # removed: (part - world) / gap, the part 10 above the world: 10/40
    low, high = share_interval(floor, floor - 40, floor - 30, mode="removed", seed=1)
    assert low == pytest.approx(0.25) and high == pytest.approx(0.25)
    noisy_world = floor - rng.integers(-3, 6, 30)  # a gap of ~1 hit in ~130: noise
    assert share_interval(floor, noisy_world, floor // 2, mode="alone", seed=1) is None
    alike = rng.geometric(1 / 20, 30)  # the world drawn as the floor is: no gap at all
    assert share_interval(rng.geometric(1 / 20, 30), alike, alike // 2, mode="alone",
                          seed=1) is None
    wide = share_interval(floor, floor - rng.integers(5, 15, 30), floor - 5, mode="alone",
                          seed=1)  # a small gap, but told from 0: an interval, with width
    assert wide is not None and wide[0] < wide[1]
    assert share_interval(floor[:1], floor[:1] - 40, floor[:1], mode="alone", seed=1) is None


def test_budget_warns_when_most_of_the_floors_runs_are_capped() -> None:
    """At budget's default cap of 100 most of lab1989's floor runs reach it: the gap it shares
    is then mostly the cap's, which the table gave confident intervals for, unsaid."""
    from juggler.experiments.budget import Budget, Condition, censored_floor_text, footnote
    from juggler.experiments.results import run_length_stats

    def condition(hits: list[int]) -> Condition:
        return Condition(label="x", key=None, first_hit_error_m=None, first_hit_ci95_m=None,
                         first_hits_measured=0, share_of_gap=None,
                         runs=run_length_stats(hits, max_hits=50, seed=0))

    def budget(floor_hits: list[int]) -> Budget:
        return Budget(world="w", world_version=1, world_hash="h", mode="alone", seed=0,
                      world_condition=condition([3, 4, 5]), floor=condition(floor_hits),
                      conditions=())

    capped = budget([50, 50, 50, 12])
    assert censored_floor_text(capped) == (
        "Most of the noise floor's runs (3 of 4) reached the cap of 50: the gap the shares "
        "divide is mostly the cap's; a higher --max-hits (the floor command's default is "
        "2000) leaves fewer capped.")
    assert censored_floor_text(capped) in footnote(capped)
    assert censored_floor_text(budget([50, 50, 12, 13])) is None  # half: not most


def test_budget_warns_when_the_world_outlasts_its_floor() -> None:
    """A world better than its twin divides its shares by a negative gap: an imperfection that
    costs hits got a negative share and ranked last, unsaid (docs/DESIGN.md, section 8: the
    twin is wrong, look)."""
    from juggler.experiments.budget import Budget, Condition, better_than_floor_text, footnote
    from juggler.experiments.results import run_length_stats

    def condition(hits: list[int]) -> Condition:
        return Condition(label="x", key=None, first_hit_error_m=None, first_hit_ci95_m=None,
                         first_hits_measured=0, share_of_gap=None,
                         runs=run_length_stats(hits, max_hits=50, seed=0))

    better = Budget(world="w", world_version=1, world_hash="h", mode="alone", seed=0,
                    world_condition=condition([20, 30, 40]), floor=condition([3, 4, 5]),
                    conditions=())
    text = better_than_floor_text(better)
    assert text is not None and text.startswith("The world's runs were longer than its noise "
                                                 "floor's (30.0 against 4.0 hits a run)")
    assert text in footnote(better)
    worse = dataclasses.replace(better, world_condition=better.floor,
                                floor=better.world_condition)
    assert better_than_floor_text(worse) is None
