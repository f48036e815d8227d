"""Learners learn from the robot's own measurements, never from ground truth.

``HitResult`` holds the robot's measured result beside the referee's true one; a runner that
passed the wrong one to ``update`` would go unnoticed by the controller's isolation tests
(``test_robot_world_isolation.py``), which run no learner. Here a learner that keeps every
record it is given is run online (the episode runner), in a practice session (the store) and
through the protocol's records, and each record is checked against the robot's measurement
and against the truth, which differs from it in lab1989 (its cameras are miscalibrated)."""

from __future__ import annotations

import numpy as np

from juggler.experiments.practice import practice
from juggler.experiments.protocol import _records
from juggler.experiments.runner import run_episode
from juggler.experiments.store import ExperienceStore
from juggler.learning import ConstantCorrectionLearner
from juggler.world.lab import Lab
from juggler.world.params import load_world


class Keeping(ConstantCorrectionLearner):
    """The constant correction, keeping each record it learns from."""

    def reset(self):
        self.kept_ = []
        return super().reset()

    def update(self, record):
        self.kept_.append(record)
        return super().update(record)


def _measured_rows(runs):
    return [row for run in runs for row in run.rows if row.record() is not None]


def test_online_learning_is_given_the_measured_results() -> None:
    learner, lab = Keeping(), Lab(load_world("lab1989"))
    runs = [run_episode(lab, learner, seed=seed, max_hits=8, online_learning=True)
            for seed in range(3, 8)]  # short runs: five of them
    rows = _measured_rows(runs)
    assert len(learner.kept_) == len(rows) >= 3
    compared = 0
    for record, row in zip(learner.kept_, rows, strict=True):
        assert record.result == row.result and record.aim == row.aim
        assert record.state == row.state and record.target == row.target
        if None not in row.true_result:  # (a ball that missed the paddle has no true result)
            assert not np.allclose(record.result, row.true_result, atol=1e-3)  # truth differs
            compared += 1
    assert compared >= 3
    # The protocol's learning stages and fits read the same records.
    assert [r.result for r in _records(runs, from_hit=1)] == [row.result for row in rows]


def test_practice_learns_from_and_stores_the_measured_results(tmp_path) -> None:
    learner = Keeping()
    summary = practice(load_world("lab1989"), learner, hits=6, seed=2,
                       store_path=tmp_path / "s.db")
    with ExperienceStore.open(summary.store) as store:
        learned = store.learned_records()
        truths = [(h.values["true_result_x_m"], h.values["true_result_y_m"],
                   h.values["true_result_z_m"]) for h in store.hits()
                  if h.values["learned"]]
    assert learned == learner.kept_ and len(learned) == 6
    known = [(record, truth) for record, truth in zip(learned, truths, strict=True)
             if None not in truth]
    assert len(known) >= 3
    for record, truth in known:
        assert not np.allclose(record.result, truth, atol=1e-3)
