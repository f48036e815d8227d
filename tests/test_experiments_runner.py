"""The episode runner: hits paired with ground truth by time, hits handed over as they
settle, the referee's count of contacts."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from juggler.experiments.runner import Episode, choose_aim, contacts, run_episode
from juggler.learning import NoLearner
from juggler.world.ground_truth import GroundTruth
from juggler.world.lab import Lab

HITS = 6


def _stepped_episode(lab: Lab, seed: int = 0) -> tuple[Episode, list]:
    """A NoLearner run of up to HITS hits, stepped by hand, with take_settled() called at
    every step."""
    episode = Episode(lab, seed=np.random.SeedSequence(seed), max_hits=HITS)
    learner = NoLearner()
    settled = []
    while (seen := episode.next_hit()) is not None:
        settled.extend(episode.take_settled())
        episode.hit(choose_aim(learner, episode.target, seen.state)[0])
    settled.extend(episode.take_settled())
    return episode, settled


def test_runner_settled_hits_are_the_result_rows(lab: Lab) -> None:
    """Handing hits over as they settle gives exactly the rows of the finished run, and
    during the run a hit is handed over only once its ball has come down."""
    episode, settled = _stepped_episode(lab)
    result = episode.result()
    assert result.hits == HITS
    assert tuple(settled) == result.rows
    assert all(row.success and row.true_result[0] is not None for row in settled[:HITS])


def test_runner_stepped_episode_equals_run_episode(lab: Lab) -> None:
    episode, _ = _stepped_episode(lab, seed=3)
    assert run_episode(lab, NoLearner(), seed=np.random.SeedSequence(3),
                       max_hits=HITS) == episode.result()


def test_runner_pairs_by_time_a_doubled_contact_changes_nothing(lab: Lab, monkeypatch) -> None:
    """The world logs the second contact twice (a copy 3 ms later, as a chattering ball
    would): the rows, the successful hits and the referee's contact count are unchanged."""
    episode, _ = _stepped_episode(lab)
    before = episode.result()
    impacts = list(lab.truth.impacts)
    echo = dataclasses.replace(impacts[1], time_s=impacts[1].time_s + 0.003)
    doubled = [*impacts[:2], echo, *impacts[2:]]
    monkeypatch.setattr(GroundTruth, "impacts", property(lambda self: doubled))
    assert len(contacts(doubled)) == len(impacts)
    episode.referee._seen = episode.referee._contacts = 0  # recount from the doubled log
    episode.referee._last_contact_s = -np.inf
    assert episode.result() == before


def test_runner_contacts_groups_impacts_closer_than_the_window(lab: Lab) -> None:
    _stepped_episode(lab)
    impacts = lab.truth.impacts
    assert [len(c) for c in contacts(impacts)] == [1] * len(impacts)
    gaps = np.diff([i.time_s for i in impacts])
    assert gaps.min() > 0.25  # real contacts are a flight apart


class _AimOf:
    """A learner whose every aim is ``aim`` (for the contract checks)."""

    is_fitted = True

    def __init__(self, aim):
        self.aim = aim

    def propose_aim(self, target, state):
        return self.aim

    def update(self, record):
        return self

    def reset(self):
        return self

    def fit(self, records):
        return self


def test_runner_a_learners_malformed_aim_is_a_contract_error_naming_it() -> None:
    """Not a refused hit the run goes on from: a bug in the learner, said in one line."""
    from juggler.learning import ContractError, HitState

    state = HitState(1, (0.0, 0.0), (0.0, 0.0, -5.0))
    for aim, why in (((0.0, 0.0), "shape \\(2,\\)"), ((0.0, 0.0, float("nan")), "not finite"),
                     (None, "no array"), ("abc", "not numbers")):
        with pytest.raises(ContractError, match=f"learner _AimOf broke the contract: its aim "
                                                f".*3 finite numbers.*{why}"):
            choose_aim(_AimOf(aim), np.array([0.0, 0.0, 1.0]), state)
    aim, at_target = choose_aim(_AimOf([0.01, 0.0, 1.0]), np.array([0.0, 0.0, 1.0]), state)
    assert aim.tolist() == [0.01, 0.0, 1.0] and not at_target


def test_settled_rows_group_the_impacts_as_the_whole_log_does() -> None:
    """take_settled groups the impacts into contacts as they come (not all of them again for
    every hit): the rows it hands over, hit by hit, equal those of the whole log grouped at
    the end (the module's ``contacts``), and the finished run's."""
    from juggler.experiments.runner import Episode, _hit_result, contacts
    from juggler.learning import NoLearner
    from juggler.world.lab import Lab
    from juggler.world.params import load_world

    lab = Lab(load_world("ideal"))
    episode = Episode(lab, seed=4, max_hits=12)
    settled = []
    while (observation := episode.next_hit()) is not None:
        episode.hit(NoLearner().propose_aim(episode.target, observation.state))
        settled += episode.take_settled()
    settled += episode.take_settled()
    result = episode.result()
    assert result.hits == 12 and len(settled) == len(result.rows)
    assert tuple(settled) == result.rows
    grouped = contacts(lab.truth.impacts)
    starts = [contact[0].time_s for contact in grouped]
    whole = [_hit_result(log, grouped, starts, success=k < result.hits, aimed_at_target=False)
             for k, log in enumerate(episode.robot.hits)]
    assert settled == whole


def test_runner_a_stalled_run_ends_without_a_cap_that_binds(lab: Lab) -> None:
    """A run with a cap too large for its time-out to bind (a practice run's) ends, as at
    the time-out, once no hit has been due for ``stall_timeout_s``: here before the drop's
    ball comes down, so no hit is ever due."""
    episode = Episode(lab, seed=0, max_hits=10**9, stall_timeout_s=0.05)
    assert episode.next_hit() is None and episode.over
    assert lab.tick * lab.control_period_s < 0.1
    assert episode.result().hits == 0
    with pytest.raises(ValueError, match="stall_timeout_s must be > 0"):
        Episode(lab, seed=0, max_hits=5, stall_timeout_s=0.0)


def test_juggling_run_learns_on_a_copy_and_leaves_the_callers_learner_as_it_was() -> None:
    """Every experiment maps ``juggling_run`` over one learner object (soak, juggle): with
    ``--jobs 1`` the runs would otherwise share it, each learning on from the last, where the
    workers of ``--jobs 2`` each get a copy, and a library caller's learner would change."""
    from juggler.experiments.parallel import juggling_run
    from juggler.learning import make_learner
    from juggler.world.params import load_world

    params = load_world("lab1989")
    learner = make_learner("constant")
    seed = np.random.SeedSequence(0, spawn_key=(0,))
    first = juggling_run(params, learner, seed, 5, online_learning=True)
    assert sum(row.record() is not None for row in first.rows) >= 1  # it learned in the run
    assert learner.iterations_ == 0 and not np.any(learner.correction_)  # ... on its copy
    again = juggling_run(params, learner, seed, 5, online_learning=True)
    assert [row.aim for row in again.rows] == [row.aim for row in first.rows]


def test_a_twins_row_names_the_twin_that_ran_by_its_hash() -> None:
    """compare's floor row carried the world's name and hash only; the twin is made by code
    that can change while the world keeps its version."""
    from juggler.experiments.compare import floor_task
    from juggler.world.params import load_world
    from juggler.world.twins import noise_only_twin, physical_twin

    lab1989 = load_world("lab1989")
    noise = floor_task(lab1989, 0, 1, 2)
    physical = floor_task(lab1989, 0, 1, 2, twin="physical")
    assert noise.world == physical.world == "lab1989"
    assert noise.twin_hash == noise_only_twin(lab1989).parameter_hash()
    assert physical.twin_hash == physical_twin(lab1989).parameter_hash() != noise.twin_hash
    assert noise.to_dict()["twin_hash"] == noise.twin_hash
