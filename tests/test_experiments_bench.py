"""``juggler bench``'s long runs: the figures it reports and how they relate (tiny budgets)."""

from __future__ import annotations

import pytest

from juggler.experiments.bench import bench_long_runs
from juggler.world.params import load_world


def test_bench_long_runs_reports_hits_per_cpu_second_and_the_ratio() -> None:
    """A tiny long-run bench on the ideal world: the learner practises, then juggles to the
    cap; the ratio is bare fixed-step time over closed-loop time, hits over each time the
    two rates, and the adaptive step steps only a small share of ticks finely."""
    r = bench_long_runs(load_world("ideal"), runs=1, max_hits=4, practice_hits=6)
    assert r["practice_hits"] >= 6 and r["hits"] == 4 and r["capped_runs"] == 1
    assert r["hits_per_s"] == pytest.approx(r["hits"] / r["closed_loop_cpu_s"])
    assert r["bare_fixed_step_hits_per_s"] == pytest.approx(r["hits"] / r["bare_fixed_step_cpu_s"])
    assert r["ratio"] == pytest.approx(r["hits_per_s"] / r["bare_fixed_step_hits_per_s"])
    assert r["simulated_s"] > 4 * 0.8  # four hit cycles and the drop
    assert 0.0 < r["fine_tick_fraction"] < 0.1
    assert r["step_mode"] == "adaptive"
    # MuJoCo's step timer: a wall clock, so against the loop's CPU time its share is not
    # bounded by 1 on a loaded machine; it is reported as that quotient, and per hit
    assert 0.0 < r["physics_s"]
    assert r["physics_share"] == pytest.approx(r["physics_s"] / r["closed_loop_cpu_s"])
    assert r["ms_per_hit"] == pytest.approx(1000 * r["closed_loop_cpu_s"] / r["hits"])
    assert r["physics_ms_per_hit"] == pytest.approx(1000 * r["physics_s"] / r["hits"])
    # the bound with no Python at all: the physics alone, against the same bare figure
    assert r["physics_only_hits_per_s"] == pytest.approx(r["hits"] / r["physics_s"])
    assert r["physics_only_ratio"] == pytest.approx(r["bare_fixed_step_cpu_s"] / r["physics_s"])
    # and the bound with no physics: the Python around it alone (none if the step timer's
    # wall clock took the whole CPU time, as only a heavily loaded machine can make it)
    if r["closed_loop_cpu_s"] > r["physics_s"]:
        assert r["python_only_hits_per_s"] == pytest.approx(
            r["hits"] / (r["closed_loop_cpu_s"] - r["physics_s"]))
    else:
        assert r["python_only_hits_per_s"] is None


def test_bench_profile_ranks_the_long_runs_functions_by_own_time() -> None:
    """The profile of a tiny long run: the top functions by own time, in order, their shares
    of the profiled whole (all functions' own times add up to it), MuJoCo's step among them."""
    from juggler.experiments.bench import bench_profile

    r = bench_profile(load_world("ideal"), top=8, runs=1, max_hits=4, practice_hits=6)
    assert r["hits"] == 4 and len(r["top"]) == 8
    own = [row["own_s"] for row in r["top"]]
    assert own == sorted(own, reverse=True)
    assert 0.0 < sum(row["own_share"] for row in r["top"]) <= 1.0 + 1e-9
    assert all(row["cumulative_s"] >= row["own_s"] and row["calls"] >= 1 for row in r["top"])
    assert any("mj_step" in row["function"] for row in r["top"])
    assert any(row["function"].startswith("juggler/") for row in r["top"])
