"""Faults counted: MuJoCo's warnings, the ball through the paddle, saturated motors, refused
hits by cause; and `juggler soak`."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner

from juggler.cli import main
from juggler.experiments.results import Faults
from juggler.experiments.runner import Episode, run_episode
from juggler.learning import NoLearner
from juggler.world.lab import Lab
from juggler.world.params import load_world


def test_faults_none_in_a_clean_ideal_run(ideal_lab: Lab) -> None:
    result = run_episode(ideal_lab, NoLearner(), seed=0, max_hits=5)
    assert result.hits == 5 and result.faults == Faults()


def test_faults_a_ball_put_through_the_paddle_counts_as_tunnelling(ideal_lab: Lab) -> None:
    """Between two frames the ball is moved from above the paddle to under it (as a contact
    missed by too coarse a step would): the referee counts one tunnelling."""
    lab = ideal_lab
    episode = Episode(lab, seed=0, max_hits=3)
    seen = episode.next_hit()
    assert seen is not None
    b = lab.physics.ball_qpos
    lab.data.qpos[b + 2] = -0.2  # 20 cm under the paddle's face, over its centre
    lab.data.qvel[lab.physics.ball_dof + 2] = -1.0
    while episode.next_hit() is not None:
        pass
    assert episode.result().faults.tunnelling == 1


def test_faults_a_weak_motor_saturates_during_the_swing() -> None:
    """Joint 3's motor limited to 40 N m (the swing needs ~100): saturated ticks are counted;
    with the lab's 250 N m there are none."""
    base = load_world("ideal")
    weak = dataclasses.replace(base, arm=dataclasses.replace(
        base.arm, torque_limit_nm=(300.0, 60.0, 40.0)))
    strong = run_episode(Lab(base), NoLearner(), seed=0, max_hits=2)
    saturated = run_episode(Lab(weak), NoLearner(), seed=0, max_hits=2)
    assert strong.faults.torque_saturation == 0
    assert saturated.faults.torque_saturation > 10


def test_faults_refused_hits_are_counted_by_cause(ideal_lab: Lab) -> None:
    """An aim 20 m away (joint 2 past its limit) and one below the paddle are refused, not
    raised, and each is counted under its cause with the measured numbers masked. A NaN aim
    is no aim the robot refuses but the caller's bug: Episode.hit raises (the hit still due).
    """
    episode = Episode(ideal_lab, seed=0, max_hits=3)
    assert episode.next_hit() is not None
    plan = episode.hit((20.0, 0.0, 1.0))
    assert not plan.executed
    low_aims = 0
    while episode.next_hit() is not None:
        with pytest.raises(ValueError, match="The 'aim' argument must be 3 finite numbers"):
            episode.hit((np.nan, 0.0, 1.0))
        assert not episode.hit((0.0, 0.0, 0.0)).executed
        low_aims += 1
    assert low_aims == 1  # the ball falls after the refused first hit: one more comes down
    faults = episode.result().faults
    assert faults.refused_hits == 1 + low_aims
    causes = dict(faults.refused_causes)
    [joint] = [c for c in causes if c.startswith("joint 2: position reaches # rad")]
    [low] = [c for c in causes if c.startswith("the aimed apex height must be above the "
                                               "contact height")]
    assert causes == {joint: 1, low: low_aims}, causes


def test_faults_add_up_and_go_to_json() -> None:
    a = Faults.of(nan=1, refused=["too late to swing (-0.093 s left)"])
    b = Faults.of(tunnelling=2, refused=["too late to swing (-0.012 s left)"])
    total = (a + b).to_dict()
    assert total["nan"] == 1 and total["tunnelling"] == 2 and total["refused_hits"] == 2
    assert total["refused_causes"] == {"too late to swing (# s left)": 2}


def test_faults_a_ball_the_robot_never_sees_enough_of_is_a_run_with_no_hit_planned() -> None:
    """Cameras at 2 frames a second give the robot too few frames of the drop to plan a
    first hit: 0 hits, and the run counts as unplanned (a clean run's count is 0, above);
    the command line says why."""
    args = ["juggle", "--world", "ideal", "--set", "cameras.frame_rate_hz=2", "--runs", "1",
            "--max-hits", "3", "--jobs", "1"]
    summary = json.loads(CliRunner().invoke(main, [*args, "--json"]).stdout)
    assert summary["runs"][0]["hits"] == 0
    assert summary["faults"]["unplanned_runs"] == 1
    text = CliRunner().invoke(main, args)
    assert text.exit_code == 0, text.output
    assert "runs with no hit planned 1" in text.output
    assert "never saw enough of the dropped ball" in text.output
    assert (Faults(unplanned_runs=1) + Faults(unplanned_runs=2)).to_dict()["unplanned_runs"] == 3


def test_soak_cli_counts_and_is_the_same_for_any_jobs() -> None:
    args = ["soak", "--world", "lab1989", "--hits", "40", "--seed", "1", "--json"]
    one = CliRunner().invoke(main, [*args, "--jobs", "1"])
    assert one.exit_code == 0, one.output
    summary = json.loads(one.stdout)
    assert summary["hits"] >= 40 and summary["runs"] > 1
    assert set(summary["faults"]) >= {"nan", "instability", "tunnelling", "torque_saturation",
                                      "refused_hits"}
    assert summary["faults"]["nan"] == summary["faults"]["instability"] == 0
    lengths = summary["run_lengths"]  # the runs' hits, with their CI and capped count
    assert sum(lengths["hits"]) == summary["hits"] and len(lengths["hits"]) == summary["runs"]
    assert lengths["ci95"] is not None
    # The default cap of 1000 lowered to --hits; no run of lab1989 without learning
    # reaches it (the longest is 13).
    assert lengths["max_hits_per_run"] == 40 and max(lengths["hits"]) < 40
    assert lengths["capped_runs"] == 0
    two = CliRunner().invoke(main, [*args, "--jobs", "2"])
    assert json.loads(two.stdout) == summary
    assert summary["reached_goal"] and summary["max_runs"] == 400  # 10 runs a hit


def test_soak_stops_at_max_runs_where_the_robot_never_hits() -> None:
    """A camera at 1 Hz never sees a flight well enough to plan a hit: the soak stops after
    --max-runs runs and says that it did not reach its goal (it used to relaunch forever)."""
    args = ["soak", "--world", "ideal", "--set", "cameras.frame_rate_hz=1", "--hits", "3",
            "--max-runs", "4", "--jobs", "1"]
    as_json = CliRunner().invoke(main, [*args, "--json"])
    summary = json.loads(as_json.stdout)
    assert summary["hits"] == 0 and summary["runs"] == summary["max_runs"] == 4
    assert summary["reached_goal"] is False
    # Exit status 1 after its output: a script can tell a goal not reached from one reached.
    assert as_json.exit_code == 1
    text = CliRunner().invoke(main, args)
    assert text.exit_code == 1, text.output
    assert "goal not reached: stopped after 4 runs (--max-runs) with 0 of 3 hits" in text.stdout


def test_a_contact_that_gains_energy_counts_as_an_instability(monkeypatch) -> None:
    """A stiff contact at a coarse step (1e7 1/s^2 at 2 ms: half a step per contact) throws
    the ball hundreds of metres up with no MuJoCo warning; the ball's height above the energy
    ceiling is counted (it read as a run with no fault). Such a world is refused now
    (params.MIN_CONTACT_STEPS); the count stays, for what the check cannot foresee."""
    import juggler.world.params as world_params

    monkeypatch.setattr(world_params, "MIN_CONTACT_STEPS", 0)
    args = ["juggle", "--world", "ideal", "--runs", "1", "--max-hits", "3", "--jobs", "1",
            "--set", "simulation.control_period_s=0.002", "--set", "simulation.timestep_s=0.002",
            "--set", "paddle.contact_stiffness=1e7", "--json"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["faults"]["instability"] == 1


def test_soak_refuses_a_learner_that_needs_fitting() -> None:
    """A soak freezes its learner: polynomial (or rls) without --store never proposed an aim,
    and the soak was no learning's to the bit, recorded under the learner's name."""
    result = CliRunner().invoke(main, ["soak", "--learner", "polynomial", "--hits", "3"])
    assert result.exit_code == 2
    assert result.output.strip() == (
        "juggler: error: learner 'polynomial' is not fitted: a soak juggles with learning "
        "frozen, so it would aim at the target on every hit, as no learning does; soak a "
        "practice session's learner with --store FILE")


def test_soak_max_hits_is_the_cap_of_a_run_and_the_table_names_the_learner() -> None:
    args = ["soak", "--world", "ideal", "--hits", "12", "--max-hits", "5", "--jobs", "1"]
    summary = json.loads(CliRunner().invoke(main, [*args, "--json"]).stdout)
    lengths = summary["run_lengths"]
    assert lengths["max_hits_per_run"] == 5 and lengths["hits"] == [5, 5, 5]
    assert summary["hits"] == 15  # the last run counted whole, past --hits
    text = " ".join(CliRunner().invoke(main, args).stdout.split())
    assert text.startswith("soak: ideal v3, learner none, 15 hits in 3 runs")
    assert "capped at 5," in text and "lowered" not in text
    lowered = CliRunner().invoke(main, ["soak", "--world", "ideal", "--hits", "3",
                                        "--max-hits", "5", "--jobs", "1"]).stdout
    assert "capped at 3 (--max-hits lowered to --hits)" in " ".join(lowered.split())


def test_floor_table_gives_the_faults_its_json_has() -> None:
    """floor's table (and juggle's) left out the faults and refused hits its JSON counted."""
    import io

    from rich.console import Console

    from juggler.cli import _print_unseen_and_faults

    faults = Faults.of(refused=["too late to swing (0.012 s left)"]).to_dict()
    for counted, said in ((faults, True), (Faults().to_dict(), False)):
        buffer = io.StringIO()
        _print_unseen_and_faults(Console(file=buffer, width=200),
                                 {"unseen": {"measured_hits": 0}, "faults": counted})
        text = buffer.getvalue()
        assert ("refused hits 1" in text and "1  too late to swing (# s left)" in text) == said
        assert (text == "") == (not said)  # a clean run's table stays as it was
