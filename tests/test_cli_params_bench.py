"""``juggler params``, ``juggler bench`` and ``juggler drop --height`` on the command line:
what they print, how their figures relate, and bad input as one line with exit status 2."""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import re

import pytest
from click.testing import CliRunner, Result
from conftest import assert_one_line_error

from juggler.cli import main
from juggler.experiments import bench
from juggler.experiments.results import run_length_stats
from juggler.world.params import WorldParams, apply_settings, describe_parameters, load_world


def _invoke(*args: str) -> Result:
    return CliRunner().invoke(main, list(args))


def _ok_json(*args: str):
    result = _invoke(*args, "--json")
    assert result.exit_code == 0, (result.output, result.exception)
    return json.loads(result.stdout)


# --- juggler params ------------------------------------------------------------------------

def _world_keys() -> list[str]:
    """Every parameter of a world, from the parameters themselves (not from the listing)."""
    return [f"{section}.{key}" for section, values in WorldParams().to_dict().items()
            if isinstance(values, dict) for key in values]


def test_params_json_lists_every_world_parameter_with_meaning_and_unit() -> None:
    rows = _ok_json("params")
    assert [row["key"] for row in rows] == _world_keys()
    for row in rows:
        assert isinstance(row["unit"], str) and row["unit"], row
        assert isinstance(row["doc"], str) and row["doc"].strip(), row
    # the same listing as the library's, row for row (JSON turns tuples into lists)
    assert rows == json.loads(json.dumps(describe_parameters()))


def test_params_json_defaults_are_the_ideal_world_but_its_restitution_setting() -> None:
    """Ideal's version 3 sets paddle.restitution (ideal.toml); the table's title says so."""
    ideal = load_world("ideal").to_dict()
    departed = []
    for row in _ok_json("params"):
        section, key = row["key"].split(".")
        if row["default"] != json.loads(json.dumps(ideal[section][key])):
            departed.append(row["key"])
        assert "ideal" not in row and "lab1989" not in row  # no world asked for: no column
    assert departed == ["paddle.restitution"]  # the table's title says so (below)


# (key, lab1989's value as written in src/juggler/world/worlds/lab1989.toml)
LAB1989_VALUES = [("paddle.restitution", 0.80), ("ball.mass_kg", 0.07),
                  ("arm.link_length_m", 0.77), ("cameras.projection", "perspective"),
                  ("cameras.latency_s", 0.017)]


def test_params_json_with_a_world_adds_its_values() -> None:
    rows = {row["key"]: row for row in _ok_json("params", "--world", "lab1989")}
    lab = load_world("lab1989").to_dict()
    for key, row in rows.items():
        section, name = key.split(".")
        assert row["world"] == "lab1989"
        assert row["value"] == json.loads(json.dumps(lab[section][name])), key
    for key, value in LAB1989_VALUES:
        assert rows[key]["value"] == value
        assert rows[key]["default"] != value  # the ideal world's differs


def test_params_set_changes_the_shown_world_value() -> None:
    """The column is the changed world's, named with its settings (``apply_settings``)."""
    label = "lab1989 (paddle.restitution=0.75)"
    assert apply_settings(load_world("lab1989"), ("paddle.restitution=0.75",)).name == label
    rows = {row["key"]: row for row in _ok_json("params", "--world", "lab1989",
                                                "--set", "paddle.restitution=0.75")}
    assert rows["paddle.restitution"]["value"] == 0.75
    assert rows["ball.mass_kg"]["value"] == 0.07  # the others unchanged
    assert {row["world"] for row in rows.values()} == {label}
    # --set without --world changes the default world (lab1989), and shows it
    rows = {row["key"]: row for row in _ok_json("params", "--set", "ball.mass_kg=0.05")}
    label = "lab1989 (ball.mass_kg=0.05)"
    assert rows["ball.mass_kg"]["value"] == 0.05
    assert rows["paddle.restitution"]["value"] == 0.80
    assert rows["ball.mass_kg"]["world"] == label


def test_params_table_lists_every_key() -> None:
    result = _invoke("params")
    assert result.exit_code == 0, result.output
    title = " ".join(result.stdout.split())
    assert "World parameters (defaults = the ideal world but paddle.restitution = 0.704)" in title
    for key in _world_keys():
        assert key in result.stdout, key
    assert "lab1989" not in result.stdout


def test_params_table_with_a_world_has_its_column() -> None:
    result = _invoke("params", "--world", "lab1989")
    assert result.exit_code == 0, result.output
    line = next(ln for ln in result.stdout.splitlines()
                if ln.lstrip("│ ").startswith("paddle.restitution "))
    cells = [c.strip() for c in line.split("│") if c.strip()]
    unit = next(r["unit"] for r in describe_parameters() if r["key"] == "paddle.restitution")
    # key, unit, ideal default, lab1989 (0.80 in lab1989.toml)
    assert cells[:4] == ["paddle.restitution", unit, "0.72", "0.8"]
    header = next(ln for ln in result.stdout.splitlines() if " key " in ln)
    assert "lab1989" in header


@pytest.mark.parametrize("name", ["default", "key", "value", "unit"])
def test_params_a_world_named_like_a_column_keeps_the_columns(tmp_path, name) -> None:
    """The world's values went under its name: a world named "default" overwrote the
    defaults, one named "key" crashed the table."""
    world = tmp_path / f"{name}.toml"
    world.write_text("base = 'lab1989'\n[cameras]\nlatency_s = 0.03\n")
    rows = {row["key"]: row for row in _ok_json("params", "--world", str(world))}
    latency = rows["cameras.latency_s"]
    assert (latency["world"], latency["value"], latency["default"]) == (name, 0.03, 0.0)
    result = _invoke("params", "--world", str(world))
    assert result.exit_code == 0, result.output
    title = " ".join(result.stdout.split())
    assert "the ideal world but paddle.restitution = 0.704)" in title


@pytest.mark.parametrize("json_flag", [[], ["--json"]])
def test_params_unknown_world_is_one_line_exit_2(json_flag: list[str]) -> None:
    assert_one_line_error(_invoke("params", "--world", "lab2000", *json_flag),
                    "unknown world", "'lab2000'")


def test_params_bad_setting_is_one_line_exit_2() -> None:
    assert_one_line_error(_invoke("params", "--set", "paddle.restitution=7", "--json"),
                    "paddle.restitution", "restitution")


# --- juggler bench -------------------------------------------------------------------------

@pytest.fixture()
def tiny_bench(monkeypatch: pytest.MonkeyPatch) -> None:
    """``juggler bench`` has no option for its sizes (2 long runs of 200 hits after 160
    practised, per repeat): make its three benchmarks tiny, the code the same."""
    monkeypatch.setattr(bench, "bench_closed_loop",
                        functools.partial(bench.bench_closed_loop, runs=1, max_hits=2))
    monkeypatch.setattr(bench, "bench_world", functools.partial(bench.bench_world, segments=1))
    monkeypatch.setattr(bench, "bench_long_runs", functools.partial(
        bench.bench_long_runs, runs=2, max_hits=3, practice_hits=4))


def _positive_finite(d: dict, *keys: str) -> None:
    for key in keys:
        value = d[key]
        assert isinstance(value, (int, float)) and math.isfinite(value) and value > 0, (key,
                                                                                      value)


def _check_median(d: dict, repeats: int) -> None:
    assert d["repeats"] == repeats
    low, high = d["ratio_min_max"]
    assert low <= d["ratio"] <= high


def test_bench_json_reports_the_documented_figures_consistently(tiny_bench) -> None:
    r = _ok_json("bench", "--world", "ideal", "--repeats", "2")
    assert set(r) == {"hits_per_s", "bare_physics_hits_per_s", "ratio", "closed_loop",
                      "world", "long_runs", "software", "cpus", "targets"}
    import juggler
    from juggler.experiments.parallel import cpu_count
    assert r["software"] == juggler.software_versions() and r["cpus"] == cpu_count()

    long_runs = r["long_runs"]
    _positive_finite(long_runs, "hits", "hits_per_s", "bare_fixed_step_hits_per_s", "ratio",
                     "closed_loop_cpu_s", "bare_fixed_step_cpu_s", "physics_s",
                     "physics_share", "ms_per_hit", "physics_ms_per_hit",
                     "physics_only_hits_per_s", "physics_only_ratio", "simulated_s",
                     "practice_hits", "practice_runs")
    assert long_runs["world"] == "ideal" and long_runs["learner"] == "polynomial"
    ideal = load_world("ideal")  # which world was timed, to its version and values
    assert (long_runs["world_version"], long_runs["world_hash"]) == (ideal.version,
                                                                    ideal.parameter_hash())
    assert long_runs["runs"] == 2 and long_runs["max_hits"] == 3
    assert long_runs["practice_hits"] >= 4
    assert long_runs["hits"] == sum(long_runs["hits_per_run"])
    assert len(long_runs["hits_per_run"]) == 2
    assert long_runs["capped_runs"] == sum(h >= 3 for h in long_runs["hits_per_run"])
    # Its run lengths with their interval, as every other command gives them.
    expected = run_length_stats(long_runs["hits_per_run"], max_hits=3, seed=0)
    assert (long_runs["mean_hits"], long_runs["median_hits"]) == (expected.mean,
                                                                  expected.median)
    assert long_runs["ci95"] == (None if expected.ci95 is None else list(expected.ci95))
    assert long_runs["ratio"] == pytest.approx(
        long_runs["bare_fixed_step_cpu_s"] / long_runs["closed_loop_cpu_s"])
    assert long_runs["hits_per_s"] == pytest.approx(
        long_runs["hits"] / long_runs["closed_loop_cpu_s"])
    assert long_runs["bare_fixed_step_hits_per_s"] == pytest.approx(
        long_runs["hits"] / long_runs["bare_fixed_step_cpu_s"])
    assert long_runs["physics_only_hits_per_s"] == pytest.approx(
        long_runs["hits"] / long_runs["physics_s"])
    assert long_runs["physics_only_ratio"] == pytest.approx(
        long_runs["bare_fixed_step_cpu_s"] / long_runs["physics_s"])
    assert 0.0 < long_runs["fine_tick_fraction"] < 0.1  # fine only near the paddle
    _check_median(long_runs, 2)
    # The speed targets, each against the long runs' own figure.
    goals = r["targets"]
    assert goals["world"] == "lab1989"
    assert {k: goals[k]["target"] for k in bench.TARGETS} == {"hits_per_s": 100.0,
                                                               "ratio": 4.0}
    for key in bench.TARGETS:
        assert goals[key]["measured"] == long_runs[key]
        assert goals[key]["met"] == (long_runs[key] >= goals[key]["target"])

    loop = r["closed_loop"]
    _positive_finite(loop, "hits", "closed_loop_s", "bare_mj_step_s", "hits_per_s",
                     "bare_physics_hits_per_s", "ratio", "physics_steps")
    assert loop["runs"] == 1
    assert loop["ratio"] == pytest.approx(loop["bare_mj_step_s"] / loop["closed_loop_s"])
    assert loop["hits_per_s"] == pytest.approx(loop["hits"] / loop["closed_loop_s"])
    assert loop["bare_physics_hits_per_s"] == pytest.approx(loop["hits"] / loop["bare_mj_step_s"])
    _check_median(loop, 2)
    # the headline figures are the short closed loop's
    for key in ("hits_per_s", "bare_physics_hits_per_s", "ratio"):
        assert r[key] == loop[key]

    world = r["world"]
    _positive_finite(world, "world_s", "bare_mj_step_s", "ratio", "world_realtime_factor",
                     "frames", "physics_steps", "simulated_s")
    params = load_world("ideal")
    steps_per_tick = round(params.simulation.control_period_s / params.simulation.timestep_s)
    assert world["physics_steps"] == bench.FLIGHT_TICKS * steps_per_tick  # one segment
    assert world["simulated_s"] == pytest.approx(
        bench.FLIGHT_TICKS * params.simulation.control_period_s)
    assert world["ratio"] == pytest.approx(world["bare_mj_step_s"] / world["world_s"])
    assert world["world_realtime_factor"] == pytest.approx(world["simulated_s"] / world["world_s"])
    _check_median(world, 2)


def test_bench_table_names_the_runs_it_timed(tiny_bench) -> None:
    result = _invoke("bench", "--world", "ideal", "--repeats", "1")
    assert result.exit_code == 0, result.output
    text = " ".join(result.stdout.split())
    assert "juggler bench (ideal)" in text  # one repeat: no median ("the median of 1")
    assert re.search(r"closed loop: \d+ hits in 1 run", text)
    # The long runs' cap and how many reached it (they all do, learning online on ideal).
    assert re.search(r"long runs: \d+ hits in 2 runs", text)
    # with the mean's interval (2 runs at the cap of 3: every run the same length)
    assert re.search(r"\(polynomial; mean [\d.]+ \((95 % CI [\d.]+-[\d.]+|no CI: [a-z ]+)\); "
                     r"\d of 2 at the cap of", text), text
    assert "hits per CPU-second" in text
    assert re.search(r"targets \(set for lab1989, docs/speed.md\): hits per CPU-second at "
                     r"least 100: (met|missed) \([\d.]+\); ratio at least 4: (met|missed)", text)


def test_bench_targets_are_met_at_the_target_and_missed_below_it() -> None:
    goals = bench.targets({"hits_per_s": 100.0, "ratio": 3.99})
    assert goals["hits_per_s"] == {"target": 100.0, "measured": 100.0, "met": True}
    assert goals["ratio"] == {"target": 4.0, "measured": 3.99, "met": False}


def test_bench_median_keeps_the_repeat_with_the_median_ratio() -> None:
    ratios = iter([3.0, 1.0, 2.0])
    r = bench.bench_median(lambda tag: {"ratio": next(ratios), "tag": tag}, 3, tag="x")
    assert r == {"ratio": 2.0, "tag": "x", "repeats": 3, "ratio_min_max": [1.0, 3.0]}


def test_bench_progress_counts_every_measurement_from_the_first_line(monkeypatch) -> None:
    def fake(**_):
        return {"ratio": 1.0, "hits_per_s": 1.0, "bare_physics_hits_per_s": 1.0}

    for name in ("bench_closed_loop", "bench_world", "bench_long_runs"):
        monkeypatch.setattr(bench, name, fake)
    monkeypatch.setattr(bench, "bench_profile", lambda params, top: {"top": top})
    seen: list[tuple[int, int]] = []
    report = bench.bench_report(load_world("lab1989"), repeats=2, profile=5,
                                progress=lambda n, total: seen.append((n, total)))
    assert seen == [(n, 7) for n in range(8)]
    assert report["profile"] == {"top": 5}
    seen.clear()
    bench.bench_report(load_world("lab1989"), repeats=1,
                       progress=lambda n, total: seen.append((n, total)))
    assert seen == [(0, 3), (1, 3), (2, 3), (3, 3)]


def test_bench_unknown_world_is_one_line_exit_2() -> None:
    assert_one_line_error(_invoke("bench", "--world", "lab2000", "--json"), "unknown world")


# --- juggler drop --height -----------------------------------------------------------------

def _drop(world: str, height: str, drops: int = 2) -> dict:
    return _ok_json("drop", "--world", world, "--height", height, "--drops", str(drops),
                    "--jobs", "1")


@pytest.mark.parametrize("world", ["ideal", "lab1989"])
def test_a_higher_drop_bounces_higher(world: str) -> None:
    low, mid, high = (_drop(world, h) for h in ("0.5", "1.5", "2.5"))
    assert [s["height_m"] for s in (low, mid, high)] == [0.5, 1.5, 2.5]
    assert low["apex_mean_m"] < mid["apex_mean_m"] < high["apex_mean_m"]
    for s in (low, mid, high):
        assert s["lost_drops"] == 0
        assert s["apex_mean_m"] < s["height_m"]  # a bounce loses energy
        assert 0.0 < s["restitution_mean"] < 1.0


def test_without_air_the_bounce_apex_follows_the_restitution() -> None:
    """The ideal world has no drag: the centre falls ``h - r`` to contact and rises
    ``e^2 (h - r)`` after it, so ``apex - r = e^2 (h - r)`` at any height."""
    r = load_world("ideal").ball_radius_m
    for height in (0.3, 1.0, 2.5):
        s = _drop("ideal", str(height), drops=2)
        e = s["restitution_mean"]
        assert s["apex_mean_m"] - r == pytest.approx(e * e * (height - r), rel=0.01)


def test_with_air_the_bounce_falls_short_of_the_restitution_more_from_higher() -> None:
    """lab1989 has drag: the apex is below the airless one, the more the faster the fall."""
    r = load_world("lab1989").ball_radius_m
    shortfall = []
    for height in (0.5, 2.5):
        s = _drop("lab1989", str(height), drops=2)
        e = s["restitution_mean"]
        shortfall.append((s["apex_mean_m"] - r) / (e * e * (height - r)))
    assert shortfall[1] < shortfall[0] < 1.0


def test_drop_table_says_the_papers_height_beside_another() -> None:
    """drop --height 0.5 set the paper's spread of drops from 1.5 m beside its own, unsaid."""
    for height, header in (("0.5", "paper (from 1.5 m)"), ("1.5", "paper ┃")):
        result = _invoke("drop", "--world", "ideal", "--height", height, "--drops", "2",
                         "--jobs", "1")
        assert result.exit_code == 0, result.output
        assert header in result.stdout, result.stdout
        assert ("from 1.5 m)" in result.stdout) == (height != "1.5")


def test_drop_without_height_uses_the_worlds() -> None:
    s = _ok_json("drop", "--world", "ideal", "--drops", "2", "--jobs", "1")
    assert s["height_m"] == load_world("ideal").release.height_m


@pytest.mark.parametrize(("height", "fragment"), [
    ("-1", "'--height'"), ("0", "'--height'"), ("-0.0", "'--height'"),
    ("0.01", "'--height'"),          # below the ball radius
    ("3.5", "'--height'"), ("inf", "'--height'"), ("abc", "'--height'"),
    ("nan", "nan"),                  # passes click's range (NaN compares false), not the world's
])
def test_impossible_drop_height_is_one_line_exit_2(height: str, fragment: str) -> None:
    assert_one_line_error(_invoke("drop", "--world", "ideal", "--drops", "2", "--jobs", "1",
                            f"--height={height}"), fragment)


def test_drop_height_below_the_worlds_minimum_is_one_line_exit_2() -> None:
    """The world takes release heights from 0.2 m: 0.15 is refused, by the option itself."""
    result = _invoke("drop", "--world", "ideal", "--drops", "2", "--jobs", "1", "--height=0.15")
    assert result.exit_code == 2 and "0.15" in result.output and "0.2" in result.output


def test_drop_height_option_range_is_the_worlds() -> None:
    """``drop --help`` promises the heights the world takes (it said 0.1-3.0 against the
    world's 0.2-3.0)."""
    option = next(p for p in main.commands["drop"].params if p.name == "height")
    row = next(r for r in describe_parameters() if r["key"] == "release.height_m")
    assert (option.type.min, option.type.max) == (row["low"], row["high"])


def test_drop_needs_two_drops_that_come_down_for_a_spread() -> None:
    """A sample standard deviation of one drop is undefined: --drops takes at least 2, and
    fewer than 2 drops on the paddle (here none: released over its corner, with a fast
    jitter) is refused in the table and in --json alike (--json printed nulls, status 0).
    A release point beside the paddle is refused by the world."""
    assert_one_line_error(_invoke("drop", "--world", "ideal", "--drops", "1"), "'--drops'")
    corner = ["drop", "--world", "ideal", "--drops", "4", "--jobs", "1", "--set",
              "release.position_m=[0.049,0.049]", "--set", "paddle.size_m=0.1", "--set",
              "release.velocity_std_mps=0.5"]
    for extra in ([], ["--json"]):
        result = _invoke(*corner, *extra)
        assert result.exit_code == 2 and result.stdout == "", result.output
        assert result.stderr.strip().splitlines()[-1] == (
            "juggler: error: drop test: 4 of 4 drops bounced off the paddle in ideal "
            "(paddle.size_m=0.1, release.position_m=[0.049,0.049], "
            "release.velocity_std_mps=0.5): fewer than 2 came down, no bounce variability to "
            "report")
    assert_one_line_error(_invoke("drop", "--set", "release.position_m=[0.2,0.2]", "--set",
                                  "paddle.size_m=0.1"),
                          "expected a point over the paddle, |x| and |y| below "
                          "paddle.size_m / 2 = 0.05 m")
    from juggler.experiments.drop import drop_test

    one = drop_test(load_world("ideal"), drops=2, seed=0)
    one = dataclasses.replace(one, apex_m=one.apex_m[:1], landing_m=one.landing_m[:1],
                              restitution=one.restitution[:1])
    assert one.summary()["apex_std_m"] is None and one.summary()["landing_std_m"] is None
