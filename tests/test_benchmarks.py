"""The benchmark scripts in ``benchmarks/``: their machinery, on small numbers."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from juggler.experiments.parallel import Executor
from juggler.experiments.protocol import Protocol, ProtocolConfig, _children
from juggler.world.params import load_world

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def noise_limit():
    return _script("first_hit_noise_limit")


def test_first_hit_replay_is_the_protocols_stage(noise_limit) -> None:
    """Replayed on the protocol's own first-hit trial seeds, the script's two iterations are
    the protocol's first two, to the bit: what it repeats on fresh seeds is that stage."""
    protocol = Protocol(load_world("lab1989"), seed=0,
                        config=ProtocolConfig(first_hit_learner="newton", drops=40),
                        executor=Executor(jobs=1))
    protocol.bounce_variability()
    stage = protocol.first_hit()
    # The protocol's first-hit seeds are the children of the second of its root's children.
    fresh = _children(np.random.SeedSequence(0).spawn(2)[1])
    first, second = noise_limit.replay_first_two(protocol, fresh)
    assert first.tolist() == list(stage.iterations[0].error)
    assert second.tolist() == list(stage.iterations[1].error)


def test_first_hit_noise_limit_measures_pass_counts(noise_limit) -> None:
    row = noise_limit.measure(0, oracle_trials=10, repeats=1, jobs=1, drops=40)
    assert row["seed"] == 0 and row["repeats"] == 1
    # With one repeat each rms is that one iteration's |mean error|, so each count is
    # recomputable from its definition: 1 if |error| < sigma on every axis, else 0.

    def passes(rms_m) -> int:
        assert len(rms_m) == len(row["sigma_m"]) == 3
        return int(all(e < s for e, s in zip(rms_m, row["sigma_m"], strict=True)))

    assert row["at_oracle_passes"] == passes(row["at_oracle_rms_m"])
    assert row["one_step_passes"] == passes(row["one_step_rms_m"])
    # Seed 0 has one of each (the oracle aim's y misses by 1.4 sigma, the step passes), so
    # the recomputation checks a pass and a failure.
    assert (row["at_oracle_passes"], row["one_step_passes"]) == (0, 1)
    assert row["newton_iterations"] >= 2  # the unlearned first hit misses by ~0.2 m
    assert all(s > 0 for s in row["sigma_m"])


@pytest.fixture(scope="module")
def bias_cost():
    return _script("unseen_bias_cost")


def test_twin_aimed_off_by_a_bias_lands_off_by_it(bias_cost) -> None:
    """Aiming the physical twin off by a bias b moves where the ball really meets the paddle
    by about b, on the same runs: the shifted twin is where a learner's true results land."""
    at_target = bias_cost.twin_with_bias("lab1989", None, runs=2, max_hits=6, jobs=1)
    shifted = bias_cost.twin_with_bias("lab1989", (-0.04, 0.0, 0.0), runs=2, max_hits=6,
                                       jobs=1)
    x0 = at_target["unseen"]["contact_mean_xy_m"][0]
    x1 = shifted["unseen"]["contact_mean_xy_m"][0]
    assert x1 - x0 == pytest.approx(0.04, abs=0.012)
    assert abs(at_target["unseen"]["measurement_bias_m"][0]) < 0.002  # the twin sees true


def test_unseen_bias_cost_rows(bias_cost, tmp_path) -> None:
    counts = []
    out = bias_cost.measure("lab1989", ["constant"], [0], practice_hits=4, runs=2,
                            twin_runs=2, max_hits=4, jobs=1, out_dir=str(tmp_path),
                            progress=counts.append)
    # Its progress counts the session, then the twin's runs at the target and off by the bias.
    assert counts == [1, 2, 3, 4, 5] == list(range(1, bias_cost.steps(["constant"], [0], 2) + 1))
    row = out["learners"][0]
    assert row["learner"] == "constant" and row["runs"] == 2
    assert row["unseen"]["measurement_bias_m"][0] < -0.015  # lab1989's cameras, unlearnable
    assert row["twin_with_bias"]["runs"] == 2 and out["twin"]["runs"] == 2
