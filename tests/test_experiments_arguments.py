"""The Python API checks its arguments as the command line does, before any work.

An audit found that the experiments' functions took ``seed=None`` (fresh entropy: other
numbers on every call), ``online_learning="no"`` (learning on), fractional counts (stored as
``hits_goal 2.5``), a world's name (an AttributeError deep in the lab), a malformed aim in
``Episode.hit`` (counted as a robot refusal that ended the run) and duplicate sweep labels
(found after practice, blaming the output folder); and that ``practice`` made its store
before it checked the seed, leaving one that could be neither resumed nor made again.
"""

from __future__ import annotations

import numpy as np
import pytest

from juggler.experiments.budget import error_budget
from juggler.experiments.compare import compare
from juggler.experiments.curve import learning_curves
from juggler.experiments.drop import drop_test
from juggler.experiments.juggle import juggle
from juggler.experiments.practice import practice
from juggler.experiments.protocol import Protocol
from juggler.experiments.runner import Episode, run_episode
from juggler.experiments.soak import soak
from juggler.learning import NoLearner, make_learner
from juggler.seeding import spawned
from juggler.world.lab import Lab
from juggler.world.params import apply_settings, load_world

FRESH_ENTROPY = r"None would draw fresh entropy"


@pytest.fixture(scope="module")
def lab1989():
    return load_world("lab1989")


def test_a_seed_of_none_is_refused_everywhere(lab1989, tmp_path) -> None:
    with pytest.raises(ValueError, match=FRESH_ENTROPY):
        juggle(lab1989, NoLearner, runs=1, max_hits=2, seed=None)
    with pytest.raises(ValueError, match=FRESH_ENTROPY):
        drop_test(lab1989, drops=1, seed=None)
    with pytest.raises(ValueError, match=FRESH_ENTROPY):
        Protocol(lab1989, seed=None)
    with pytest.raises(ValueError, match=FRESH_ENTROPY):
        Episode(Lab(lab1989), seed=None, max_hits=2)
    with pytest.raises(ValueError, match=FRESH_ENTROPY):
        spawned(None, 2)
    for bad in (-1, 1.5, "0", True):
        with pytest.raises(ValueError, match=r"The 'seed' parameter must be an int >= 0"):
            juggle(lab1989, NoLearner, runs=1, max_hits=2, seed=bad)
    # numpy's integers are ints: the same runs as the Python int
    assert ([r.hits for r in juggle(lab1989, NoLearner, runs=2, max_hits=3, seed=np.int64(4))]
            == [r.hits for r in juggle(lab1989, NoLearner, runs=2, max_hits=3, seed=4)])


def test_practice_checks_before_it_makes_its_store(lab1989, tmp_path) -> None:
    """A store made for seed -1 could then neither be resumed (another seed) nor made again
    (it existed)."""
    for number, bad in enumerate((-1, None, "0", np.random.SeedSequence(0))):
        path = tmp_path / f"s{number}.db"
        with pytest.raises(ValueError, match="'seed' parameter"):
            practice(lab1989, make_learner("constant"), hits=2, seed=bad, store_path=path)
        assert not path.exists()
    for kwargs, name in (({"hits": 2.5}, "hits"), ({"hits": 2, "max_runs": 0}, "max_runs"),
                         ({"hits": 2, "resume": "no"}, "resume")):
        with pytest.raises(ValueError, match=f"The '{name}' parameter must be"):
            practice(lab1989, make_learner("constant"), seed=0,
                     store_path=tmp_path / "c.db", **kwargs)
    with pytest.raises(TypeError, match="not the class NoLearner: give NoLearner"):
        practice(lab1989, NoLearner, hits=2, seed=0, store_path=tmp_path / "c.db")
    assert not (tmp_path / "c.db").exists()


def test_counts_flags_and_learners_are_checked(lab1989) -> None:
    with pytest.raises(ValueError, match=r"The 'max_hits' parameter must be an int >= 1. "
                                         r"Got 2.5 instead."):
        juggle(lab1989, NoLearner, runs=1, max_hits=2.5)
    with pytest.raises(ValueError, match="The 'runs' parameter must be an int >= 1"):
        juggle(lab1989, NoLearner, runs=True, max_hits=2)
    with pytest.raises(ValueError, match="The 'online_learning' parameter must be true or "
                                         "false. Got 'no' instead."):
        juggle(lab1989, NoLearner, runs=1, max_hits=2, online_learning="no")
    with pytest.raises(TypeError, match="must make a fresh learner when called"):
        juggle(lab1989, NoLearner(), runs=1, max_hits=2)
    with pytest.raises(ValueError, match="The 'max_hits' parameter"):
        Episode(Lab(lab1989), seed=0, max_hits="5")
    with pytest.raises(TypeError, match=r"The 'learner' argument must be a learner \(an "
                                        "object with propose_aim and update"):
        run_episode(Lab(lab1989), "constant", seed=0, max_hits=2)
    with pytest.raises(ValueError, match="The 'runs' parameter"):
        error_budget(lab1989, drops=2, runs=0, max_hits=2)
    with pytest.raises(ValueError, match="The 'drops' parameter"):
        drop_test(lab1989, drops=2.5)
    with pytest.raises(ValueError, match="The 'max_hits_per_run' parameter"):
        soak(lab1989, make_learner("none"), hits=2, max_hits_per_run=0)


def test_a_world_may_be_given_by_name_and_nothing_else(lab1989) -> None:
    by_name = juggle("lab1989", NoLearner, runs=2, max_hits=3, seed=1)
    by_params = juggle(lab1989, NoLearner, runs=2, max_hits=3, seed=1)
    assert [r.hits for r in by_name] == [r.hits for r in by_params]
    assert [r.rows for r in by_name] == [r.rows for r in by_params]
    for bad in (3, None):
        with pytest.raises(TypeError, match="The world must be a WorldParams, a built-in "
                                            "world's name or a world file's path"):
            juggle(bad, NoLearner, runs=1, max_hits=2)
    with pytest.raises(TypeError, match=r"not one string: give \['paddle.restitution=0.75'\]"):
        apply_settings(lab1989, "paddle.restitution=0.75")


def test_a_malformed_aim_is_the_callers_error_and_the_hit_stays_due(lab1989) -> None:
    episode = Episode(Lab(lab1989), seed=0, max_hits=3)
    assert episode.next_hit() is not None
    for bad in ("abc", [np.nan, 0.0, 1.0], [0.0, 1.0]):
        with pytest.raises(ValueError, match="The 'aim' argument must be 3 finite numbers"):
            episode.hit(bad)
    plan = episode.hit([0.0, 0.0, 1.0])  # still due: the refusals ended nothing
    assert plan.plannable and not episode.over


def test_sweeps_refuse_bad_arguments_before_any_practice(lab1989, tmp_path) -> None:
    out = tmp_path / "sweep"
    common = dict(practice_hits=2, runs=1, max_hits=2, out_dir=out, floor=False)
    two_cs = [("c", make_learner("constant")), ("c", make_learner("rls"))]
    with pytest.raises(Exception, match=r"--learners: the learner label 'c' given twice"):
        compare(two_cs, [lab1989], seeds=[0], **common)
    with pytest.raises(Exception, match=r"--worlds: the world 'lab1989' given twice"):
        compare([("c", make_learner("constant"))], [lab1989, "lab1989"], seeds=[0], **common)
    with pytest.raises(ValueError, match="The 'seeds' argument must hold at least one seed"):
        compare([("c", make_learner("constant"))], [lab1989], seeds=[], **common)
    with pytest.raises(ValueError, match="The 'worlds' argument must hold at least one"):
        compare([("c", make_learner("constant"))], [], seeds=[0], **common)
    with pytest.raises(ValueError, match="The 'learners' argument must hold at least one"):
        compare([], [lab1989], seeds=[0], **common)
    with pytest.raises(TypeError, match=r"The learner labelled 'c' must be a learner"):
        compare([("c", "constant")], [lab1989], seeds=[0], **common)
    with pytest.raises(TypeError, match=r"must hold \(label, learner\) pairs"):
        compare([make_learner("constant")], [lab1989], seeds=[0], **common)
    with pytest.raises(ValueError, match="practice_hits: learner 'p' needs at least 6 "
                                         "practice hits to fit, got 2"):
        compare([("p", make_learner("polynomial"))], [lab1989], seeds=[0], **common)
    with pytest.raises(ValueError, match="each seed once"):
        compare([("c", make_learner("constant"))], [lab1989], seeds=[0, 0], **common)
    with pytest.raises(ValueError, match="The 'budgets' argument must hold at least one"):
        learning_curves([("c", make_learner("constant"))], lab1989, seeds=[0], budgets=[],
                        runs=1, max_hits=2, out_dir=out)
    assert not out.exists()  # refused before any folder was made
