"""A session of runs: the joint zero offsets' warm-up drift, and the encoders' quantization.

Run r of a session (the last element of its seed's spawn key) has the zero offsets
offset + warmup (1 - exp(-r / warmup_runs)); the angles the robot reads are whole encoder
counts, q = (2 pi / N) round((q_true - offset) / (2 pi / N)).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from juggler.world.lab import Lab
from juggler.world.params import WorldFileError, apply_overrides, load_world

WARMUP_RAD = (0.0, 0.004, -0.006)
WARMUP_RUNS = 8.0


def _lab(**arm: object) -> Lab:
    p = load_world("lab1989")
    return Lab(dataclasses.replace(p, arm=dataclasses.replace(p.arm, **arm)))


@pytest.mark.parametrize("run", [0, 1, 8, 40])
def test_session_zero_offsets_drift_at_their_rate(run: int) -> None:
    """After ``run`` runs the zero offsets are the cold ones plus the warm-up's share, and the
    arm parked at encoder zero really stands at that offset."""
    lab = _lab(zero_offset_warmup_rad=WARMUP_RAD, zero_offset_warmup_runs=WARMUP_RUNS)
    lab.reset(np.random.SeedSequence(5, spawn_key=(run,)), arm_positions_rad=(0.0, 0.0, 0.0))
    cold = np.asarray(lab.params.arm.joint_zero_offset_rad)
    expected = cold + (1 - math.exp(-run / WARMUP_RUNS)) * np.asarray(WARMUP_RAD)
    assert lab.session_run == run
    np.testing.assert_allclose(lab.zero_offset_rad, expected, atol=1e-15)
    np.testing.assert_allclose(lab.physics.joint_positions_rad(), expected, atol=1e-12)
    np.testing.assert_allclose(lab.read_encoders().positions_rad, 0.0, atol=1e-12)


def test_session_clock_is_the_spawn_key_not_the_resets() -> None:
    """The clock is the seed's: resetting twice to run 3 gives run 3's offsets both times, and
    an int seed (no spawn key) is run 0, the cold offsets."""
    lab = _lab(zero_offset_warmup_rad=WARMUP_RAD, zero_offset_warmup_runs=WARMUP_RUNS)
    seed = np.random.SeedSequence(5, spawn_key=(3,))
    lab.reset(seed)
    first = lab.zero_offset_rad.copy()
    lab.reset(7)
    np.testing.assert_array_equal(lab.zero_offset_rad, lab.params.arm.joint_zero_offset_rad)
    lab.reset(seed)
    np.testing.assert_array_equal(lab.zero_offset_rad, first)


@pytest.mark.parametrize("counts", [1024, 16384])
def test_session_encoder_readings_are_whole_counts(counts: int) -> None:
    """Every angle read, at rest and during a swing, is a multiple of 2 pi / counts and within
    half a count of the true angle less the offset."""
    lab = _lab(encoder_counts_per_rev=counts)
    step = 2 * math.pi / counts
    lab.reset(0, arm_positions_rad=(0.0, 0.0123456, -0.0345678))
    lab.data.qvel[lab.physics.arm_dof] = (0.0, 0.7, -1.3)  # let it move
    for _ in range(20):
        lab.run_ticks(7, cameras=False)
        read = lab.read_encoders().positions_rad
        true = lab.physics.joint_positions_rad() - lab.zero_offset_rad
        counts_read = read / step
        np.testing.assert_allclose(counts_read, np.round(counts_read), atol=1e-9)
        assert np.abs(read - true).max() <= 0.5 * step + 1e-12


def test_session_encoder_counts_below_the_minimum_are_refused() -> None:
    with pytest.raises(WorldFileError, match=r"encoder_counts_per_rev = 100: expected 0"):
        apply_overrides(load_world("ideal"), {"arm": {"encoder_counts_per_rev": 100}}, "w.toml")
