"""The robot without learning in lab1989: the paper's picture of a lab its models get wrong.

The paper (Aboaf, Drucker & Atkeson 1989) reports that before learning the robot kept the ball
up for only a few hits, and that the first hit's error with aim = target was about
(-0.26, +0.46, +0.21) m in (x, y, apex z). These tests check that shape: the signs on every
seed, and the magnitudes and hit counts against lab1989's calibration targets: the paper's
figures (docs/DESIGN.md section 4) within a factor of two for the first-hit error, and a band
around the paper's run lengths without learning (mean ~2, max 4) wide enough for the
run-to-run spread of 20 runs, all judged over seeds 0-4 (the median of the five maxima misses
its target and is marked so).

Measured (robot's own measurement, NoLearner, aim = target = (0, 0, 1 m); world version 2,
the adaptive step):
- first hit, mean of 5 drops (spawned from seed 0): (-0.246, +0.241, +0.118) m, i.e. 0.95x,
  0.52x, 0.56x the paper's; seed 1: (-0.161, +0.286, +0.118); seed 2: (-0.224, +0.204,
  +0.114); over seeds 0-7 (40 drops) (-0.216, +0.246, +0.119) = 0.83x, 0.53x, 0.57x;
- 20 runs, max 100 hits: seed 0 hits 0 0 1 1 3 1 1 0 2 4 4 1 1 1 2 1 0 6 0 1 (mean 1.50,
  max 6: both at the old one-seed bounds, as with the fixed step); seeds 1-4: mean 2.40 / 1.60 /
  2.35 / 1.10, max 13 / 10 / 12 / 6 (fixed step: 1.80 / 1.30 / 2.60 / 1.10, max 12 / 6 /
  17 / 6; the paper's one sample: mean 2, max 4);
- where the ball is hit (release moved, 5 drops, seed 0): y error 0.337 from y = -0.08 and
  0.127 from y = +0.08 (slope -1.3: the warped paddle over-compensates), x error -0.243 from
  x = -0.08 and -0.222 from x = +0.08; z error 0.118 at the centre, -0.035 from (0.12, 0.12);
- incoming speed (drop height 1.0 / 1.5 / 2.0 m): y error 0.172 / 0.241 / 0.299.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from juggler.experiments.juggle import juggle
from juggler.experiments.runner import run_episode
from juggler.learning import NoLearner
from juggler.world.lab import Lab
from juggler.world.params import load_world

WORLD = "lab1989"  # the conftest `lab` fixture builds this world
PAPER_FIRST_HIT_ERROR_M = np.array([-0.26, 0.46, 0.21])


def _first_hit_errors(lab: Lab, seed: int, drops: int = 5) -> np.ndarray:
    """The robot's measured error of the first hit (aim = target) for each spawned drop."""
    errors = []
    for child in np.random.SeedSequence(seed).spawn(drops):
        result = run_episode(lab, NoLearner(), seed=child, max_hits=1)
        row = result.rows[0]
        assert row.hit == 1 and row.executed, row
        assert row.error is not None, "the robot did not see its first hit's flight"
        assert row.aim == row.target == (0.0, 0.0, 1.0)  # aim = target
        errors.append(row.error)
    return np.array(errors)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lab1989_first_hit_error_has_paper_signs(lab: Lab, seed: int) -> None:
    """Mean first-hit error over 5 drops: x < 0, y > 0, z > 0 as in the paper (measured
    seed 0: (-0.246, +0.241, +0.118) m), and each mean at least 5 cm off (a real error)."""
    mean = _first_hit_errors(lab, seed).mean(axis=0)
    assert mean[0] < -0.05 and mean[1] > 0.05 and mean[2] > 0.05, mean


CALIBRATION_SEEDS = range(5)
"""Calibration targets are judged over seeds 0-4, not on one seed's luck (issue 10 restates
them so: seed 0 alone sat exactly on the old bounds, mean 1.50 and max 6)."""


@pytest.fixture(scope="module")
def twenty_runs_per_seed() -> list[list[int]]:
    # Runs without learning are short (a few hits each): 5 x 20 runs take ~8 CPU-seconds.
    return [[r.hits for r in juggle(load_world("lab1989"), NoLearner, runs=20, max_hits=100,
                                    seed=seed)] for seed in CALIBRATION_SEEDS]


def test_lab1989_20_runs_mean_hits_like_paper(twenty_runs_per_seed: list[list[int]]) -> None:
    """Calibration target: 20 runs without learning on each of seeds 0-4 average 1.3-3.5
    hits, the average of the five means (measured 1.50 / 2.40 / 1.60 / 2.35 / 1.10, average
    1.79; the paper: 2)."""
    means = [np.mean(runs) for runs in twenty_runs_per_seed]
    assert 1.3 <= np.mean(means) <= 3.5, means


def test_lab1989_20_runs_some_runs_hit(twenty_runs_per_seed: list[list[int]]) -> None:
    """On every seed some of the 20 runs hit more than once: the robot juggles a little
    before it learns (the paper's longest run: 4)."""
    assert all(max(runs) >= 2 for runs in twenty_runs_per_seed), twenty_runs_per_seed


@pytest.mark.xfail(strict=True, reason="a known miss, kept visible (issue 10): the median of "
                   "the five maxima is 10 (seeds 0-4: 6, 13, 10, 12, 6), target <= 8; the world "
                   "is not retuned to pass")
def test_lab1989_20_runs_max_hits_like_paper(twenty_runs_per_seed: list[list[int]]) -> None:
    """Calibration target: the median over seeds 0-4 of the longest of 20 runs is at most 8
    hits (the paper: 4). Missed, measured 10: strict, so a change that meets it shows."""
    assert np.median([max(runs) for runs in twenty_runs_per_seed]) <= 8


def _first_hit_error_from(release_xy_m: tuple[float, float], height_m: float = 1.5,
                          seed: int = 0, drops: int = 5) -> np.ndarray:
    base = load_world("lab1989")
    params = dataclasses.replace(base, release=dataclasses.replace(
        base.release, position_m=release_xy_m, height_m=height_m))
    return _first_hit_errors(Lab(params), seed, drops).mean(axis=0)


def test_lab1989_error_depends_on_where_the_ball_is_hit() -> None:
    """As the paper found: hit forward of centre, the ball goes too far back, and behind
    centre too far forward (y error slope -1.3 measured, < -0.8 asserted); x barely depends
    on x (slope +0.13 measured); off-centre hits rise less (z 0.15 m lower from (0.12, 0.12),
    > 0.08 asserted)."""
    d = 0.08
    y_slope = (_first_hit_error_from((0.0, d))[1] - _first_hit_error_from((0.0, -d))[1]) / (2 * d)
    assert y_slope < -0.8, y_slope
    x_slope = (_first_hit_error_from((d, 0.0))[0] - _first_hit_error_from((-d, 0.0))[0]) / (2 * d)
    assert abs(x_slope) < 0.4, x_slope
    z_drop = _first_hit_error_from((0.0, 0.0))[2] - _first_hit_error_from((0.12, 0.12))[2]
    assert z_drop > 0.08, z_drop


def test_lab1989_error_depends_on_incoming_speed() -> None:
    """A faster incoming ball (dropped from 2.0 m instead of 1.0 m) is sent further off in y
    (measured 0.299 vs 0.172 m): the bisector restitution model and the restitution estimate
    err more the more the speed must change."""
    slow = _first_hit_error_from((0.0, 0.0), height_m=1.0)
    fast = _first_hit_error_from((0.0, 0.0), height_m=2.0)
    assert fast[1] - slow[1] > 0.05, (slow, fast)


def test_lab1989_first_hit_error_within_factor_two_of_paper(lab: Lab) -> None:
    """Calibration target: the first-hit error, 5 drops on each of seeds 0-4, is within a
    factor of two of the paper's (-0.26, +0.46, +0.21) m in every component (measured
    (-0.206, +0.239, +0.118): 0.79x, 0.52x, 0.56x; seed 0 alone 0.95x, 0.52x, 0.56x). y sits
    close to the bound: this is lab1989's calibration result held as a regression check,
    and a world version whose y error shrank further would fail it (the report gives the
    error's size against the paper's)."""
    mean = np.concatenate([_first_hit_errors(lab, seed) for seed in CALIBRATION_SEEDS]).mean(axis=0)
    ratio = mean / PAPER_FIRST_HIT_ERROR_M
    assert np.all(ratio >= 0.5) and np.all(ratio <= 2.0), (mean, ratio)
