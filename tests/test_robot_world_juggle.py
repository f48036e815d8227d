"""The juggling loop in the ideal world: every model in the chain, closed through the lab.

With no learning (aim = target = (0, 0, 1 m)) the ideal world is the lab the robot's models
describe, so the robot juggles indefinitely. Measured (seed 0, 15 hits; adaptive step; ideal's
version 3): all 15 succeed; the robot's landing errors (its own vision) have RMS 0.0105 m
(x 0, y -7 to -20 mm: the paddle turns under the ball during the 5.7 ms contact); its apex
error is -10 to +11 mm (mean +2.7 mm; version 2's restitution setting, the robot's 0.72, gave
+26 to +41 mm); its measurements agree with ground truth within 1.6 mm in x, y and 0.4 mm in z.
"""

from __future__ import annotations

import numpy as np
import pytest

from juggler.experiments.juggle import juggle, summarize
from juggler.experiments.results import HitResult, RunResult
from juggler.experiments.runner import run_episode
from juggler.learning import NoLearner
from juggler.world.lab import Lab
from juggler.world.params import load_world

MAX_HITS = 15


@pytest.fixture(scope="module")
def run(lab: Lab) -> RunResult:
    return run_episode(lab, NoLearner(), seed=np.random.SeedSequence(0), max_hits=MAX_HITS)


def _successful(run: RunResult) -> list[HitResult]:
    return [row for row in run.rows if row.success]


def test_juggle_ideal_all_15_hits_succeed(run: RunResult, lab: Lab) -> None:
    """15 hits, each executed and followed by a landing on the paddle (ground truth: 16
    contacts, the ball never lost); the robot planned one more and stopped there."""
    assert run.hits == MAX_HITS
    rows = _successful(run)
    assert [row.hit for row in rows] == list(range(1, MAX_HITS + 1))
    assert all(row.executed for row in rows)
    assert len(lab.truth.impacts) == MAX_HITS + 1
    assert not lab.truth.ball_lost
    for impact in lab.truth.impacts:
        assert lab.truth.on_paddle(impact.position_m, margin_m=-0.1)  # well inside the paddle


def test_juggle_ideal_landing_error_rms_below_2cm(run: RunResult) -> None:
    """The robot's own measured landing errors (x, y): RMS < 0.02 m (measured 0.0102 m), and
    the summary's figure is the same number."""
    errors = np.array([row.error[:2] for row in _successful(run)])
    assert errors.shape == (MAX_HITS, 2)
    rms = float(np.sqrt(np.mean(errors**2)))
    assert rms < 0.02
    assert summarize("ideal", 0, [run])["landing_error_rms_m"] == pytest.approx(rms, rel=1e-12)


def test_juggle_ideal_apex_error_is_small(run: RunResult) -> None:
    """Apex heights within 5 cm of the 1 m target on every hit (measured -10 to +11 mm)."""
    z_errors = np.array([row.error[2] for row in _successful(run)])
    assert np.abs(z_errors).max() < 0.05


@pytest.mark.parametrize(("restitution", "apex_mm"), [(None, (-3.0, 3.0)), (0.72, (25.0, 40.0))])
def test_juggle_ideal_unlearned_hits_rise_to_their_aims(restitution: float | None,
                                                         apex_mm: tuple[float, float]) -> None:
    """Ideal's calibration (version 3, ``ideal.toml``): over 100 unlearned hits the true
    results' mean error is within 3 mm of the target's apex and 1 mm of its x (measured +0.3
    and 0.0 mm); y lands 10-20 mm short (measured -15.7 mm), the paddle turning under the ball
    during its contact. With version 2's setting, the robot's 0.72, the apex was 33.1 mm high.
    Ideal has no random term, so one seed's hits are every seed's."""
    world = load_world("ideal")
    if restitution is not None:
        world = world.with_value("paddle.restitution", restitution)
    run = run_episode(Lab(world), NoLearner(), seed=np.random.SeedSequence(0), max_hits=100)
    assert run.hits == 100
    errors = np.array([np.subtract(row.true_result, row.target) for row in run.rows
                       if row.success]) * 1000.0
    x, y, apex = errors.mean(axis=0)
    assert abs(x) < 1.0 and -20.0 < y < -10.0
    assert apex_mm[0] < apex < apex_mm[1]


def test_juggle_ideal_robot_measurements_agree_with_truth(run: RunResult) -> None:
    """The robot's measured result of each hit (vision + forward ballistics of the next
    flight) equals ground truth (next touch x, y; apex of the flight) within 1 cm in x, y and
    2 cm in z (measured 1.6 mm and 0.4 mm)."""
    for row in _successful(run):
        assert row.result is not None, row.hit
        for axis, tolerance in enumerate((0.01, 0.01, 0.02)):
            measured, true = row.result[axis], row.true_result[axis]
            assert true is not None, (row.hit, axis)
            assert abs(measured - true) < tolerance, (row.hit, axis, measured, true)


def test_juggle_ideal_hits_are_regular(run: RunResult, lab: Lab) -> None:
    """A steady juggle: successive contacts 0.90-0.93 s apart (a 1 m apex) and the planned
    contact time within 1 ms of the true touch."""
    times = np.array([impact.time_s for impact in lab.truth.impacts])
    gaps = np.diff(times)[1:]  # after the first hit
    assert gaps.min() > 0.88 and gaps.max() < 0.95, gaps
    for row, impact in zip(_successful(run), lab.truth.impacts, strict=False):
        assert abs(row.time_s - impact.time_s) < 0.001


@pytest.mark.slow
def test_juggle_ideal_10_runs_reach_200_hits() -> None:
    """The ideal world's acceptance target (a noise-free world must juggle indefinitely, so
    every run reaches the cap): 10 runs of up to 200 hits all reach 200, landing
    error RMS < 0.02 m (robot's measurement). Measured: all 200, RMS 0.0108 m; 25 s of CPU
    with the adaptive step (86 s with the fixed step; the ideal world has no noise: the runs
    are alike)."""
    results = juggle(load_world("ideal"), NoLearner, runs=10, max_hits=200, seed=0)
    assert [r.hits for r in results] == [200] * 10
    summary = summarize("ideal", 0, results)
    assert summary["landing_error_rms_m"] < 0.02
