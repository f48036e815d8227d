"""The workshop world: lab1989 plus imperfections outside any one learner's basis.

Calibration targets (the header of ``worlds/workshop.toml`` states them with the measured
figures):

- with no learning it fails about as lab1989 does: 20 runs average within lab1989's band of
  1.3-3.5 hits over seeds (fast, checked here on seed 0);
- the paper's state-based polynomial, practised for 160 hits, reaches at most ~40 % of the
  noise floor (slow: ``-m slow``); workshop adds no random term, so its noise floor is
  lab1989's (checked here).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from juggler.cli import main
from juggler.experiments.juggle import juggle
from juggler.learning import NoLearner
from juggler.world.params import load_world
from juggler.world.twins import noise_only_twin

NEW_IMPERFECTIONS = {
    "paddle.bumps", "paddle.restitution_speed_slope_s_per_m", "cameras.radial_distortion",
    "arm.encoder_counts_per_rev", "arm.zero_offset_warmup_rad",
}
NOISE_FLOOR_HITS = 310
"""lab1989's (and so workshop's) noise floor, mean hits (docs/DESIGN.md section 8: 30 runs)."""


def _flat(params) -> dict[str, object]:
    return {f"{s}.{k}": v for s, table in params.to_dict().items() if isinstance(table, dict)
            for k, v in table.items()}


def test_workshop_is_lab1989_plus_the_new_imperfections() -> None:
    """Every lab1989 value is kept; what differs is exactly the new imperfections (and the
    name and version: workshop is version 1 of its own)."""
    lab, shop = load_world("lab1989"), load_world("workshop")
    assert (shop.name, shop.version) == ("workshop", 1)
    lab_values, shop_values = _flat(lab), _flat(shop)
    changed = {k for k in lab_values if lab_values[k] != shop_values[k]}
    assert changed == NEW_IMPERFECTIONS
    ideal = _flat(load_world("ideal"))
    assert all(shop_values[k] != ideal[k] for k in NEW_IMPERFECTIONS)


def test_workshop_noise_floor_is_lab1989s() -> None:
    """The new imperfections are systematic (no learner could tell them from the world, but
    they repeat): the noise-only twin, and so the floor, is lab1989's."""
    twin_shop = noise_only_twin(load_world("workshop"))
    twin_lab = noise_only_twin(load_world("lab1989"))
    assert twin_shop.parameter_hash() == twin_lab.parameter_hash()


def test_workshop_dents_are_gentle() -> None:
    """The dents' flanks slope by at most 0.02 (1.1 degrees): each deflects a hit about as
    much as two standard deviations of lab1989's per-impact tilt noise (0.009 rad), no more."""
    for x, y, a, w in load_world("workshop").paddle.bumps:
        assert abs(a) / w * math.exp(-0.5) <= 0.02, (x, y, a, w)


def test_workshop_20_runs_without_learning_fail_like_lab1989() -> None:
    """Calibration target: 20 runs without learning (seed 0) average within lab1989's band
    1.3-3.5 hits (measured 2.30, max 13; lab1989 on seed 0: 1.50, max 6; seeds 0-5 average
    1.56 against lab1989's 1.87)."""
    hits = [r.hits for r in juggle(load_world("workshop"), NoLearner, runs=20, max_hits=100,
                                   seed=0)]
    assert 1.3 <= np.mean(hits) <= 3.5, hits


@pytest.mark.slow
def test_workshop_polynomial_reaches_at_most_40_percent_of_the_floor(tmp_path: Path) -> None:
    """Calibration target: the paper's polynomial after 160 practice hits (seed 0) juggles at
    most 40 % of the noise floor, mean over 20 runs capped at 1000 (measured: 67.2, 22 %;
    seeds 0-5 average 43.1, 14 %; lab1989 seeds 0-3 207.9, 67 %)."""
    store = str(tmp_path / "workshop.db")
    runner = CliRunner()
    practised = runner.invoke(main, ["practice", "--world", "workshop", "--learner",
                                     "polynomial", "--hits", "160", "--seed", "0",
                                     "--store", store, "--json"])
    assert practised.exit_code == 0, practised.output
    evaluated = runner.invoke(main, ["evaluate", "--store", store, "--runs", "20",
                                     "--max-hits", "1000", "--seed", "0", "--jobs", "1",
                                     "--json"])
    assert evaluated.exit_code == 0, evaluated.output
    mean = json.loads(evaluated.stdout)["mean_hits"]
    assert mean <= 0.4 * NOISE_FLOOR_HITS, mean
