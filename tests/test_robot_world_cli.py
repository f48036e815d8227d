"""``juggler juggle``: the same seed gives the same JSON, bad options one error line.

The whole juggling loop (world noise, vision, models, servos) is deterministic for a seed:
two runs of ``juggler juggle --world lab1989 --runs 3 --max-hits 5 --seed 2 --json`` print
identical JSON (measured hits 0, 0, 2), and seed 3 prints other numbers (hits 5, 5, 2).
"""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner, Result

from juggler.cli import main

JUGGLE = ["juggle", "--world", "lab1989", "--runs", "3", "--max-hits", "5", "--json"]


def _invoke(*args: str) -> Result:
    return CliRunner().invoke(main, list(args))


def _juggle_json(seed: int) -> tuple[str, dict]:
    result = _invoke(*JUGGLE, "--seed", str(seed))
    assert result.exit_code == 0, (result.output, result.exception)
    return result.stdout, json.loads(result.stdout)


@pytest.fixture(scope="module")
def seed2() -> tuple[str, dict]:
    return _juggle_json(2)


def test_cli_juggle_same_seed_identical_json(seed2: tuple[str, dict]) -> None:
    """Twice with seed 2: byte-identical output; the summary is the one asked for."""
    text, summary = seed2
    again, _ = _juggle_json(2)
    assert again == text
    assert summary["world"] == "lab1989" and summary["seed"] == 2
    assert summary["learner"] == "none" and summary["max_hits_per_run"] == 5
    assert len(summary["runs"]) == 3
    assert all(0 <= run["hits"] <= 5 for run in summary["runs"])
    assert summary["landing_error_rms_m"] > 0.01  # lab1989 is imperfect: a real number


def test_cli_juggle_other_seed_other_numbers(seed2: tuple[str, dict]) -> None:
    """Seed 3 gives other numbers: every run's mean error and the landing RMS differ."""
    _, first = seed2
    _, other = _juggle_json(3)
    assert other["seed"] == 3
    assert other["landing_error_rms_m"] != first["landing_error_rms_m"]
    for a, b in zip(first["runs"], other["runs"], strict=True):
        assert a["mean_error_m"] != b["mean_error_m"]


@pytest.mark.parametrize(("args", "fragment"), [
    (["--runs", "0"], "Invalid value for '--runs': 0 is not in the range 1<=x<=1000000."),
    (["--max-hits", "-1"],
     "Invalid value for '--max-hits': -1 is not in the range 1<=x<=1000000000."),
    (["--max-hits", "0"],
     "Invalid value for '--max-hits': 0 is not in the range 1<=x<=1000000000."),
    (["--world", "lab2000"], "unknown world 'lab2000'"),
], ids=["runs_0", "max_hits_-1", "max_hits_0", "unknown_world"])
def test_cli_juggle_impossible_option_one_line_exit_2(args: list[str], fragment: str) -> None:
    """One line on stderr, ``juggler: error: ...`` naming the problem, nothing on stdout,
    exit status 2, no traceback."""
    short = [o for pair in (["--runs", "1"], ["--max-hits", "1"]) if pair[0] not in args
             for o in pair]  # each option once: a repeated one is refused for that
    result = _invoke("juggle", *short, *args, "--json")
    assert result.exit_code == 2, (result.output, result.exception)
    assert isinstance(result.exception, SystemExit)
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("juggler: error: ")
    assert fragment in lines[0]
    assert "Traceback" not in result.output
