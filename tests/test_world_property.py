"""No crash on a valid world: worlds sampled across the documented ranges (Hypothesis).

Each example is lab1989 with four parameters drawn inside the ranges ``juggler params``
documents (a value can break a limit that depends on another parameter: that is refused in
one line, which is a valid outcome). ``drop``, ``juggle`` and a short ``reproduce`` must then
run to the end (exit 0) or stop with one line ``juggler: error: ...`` (exit 2), never a
traceback. Left out of the sampling, because they change the cost of a run and not whether it
can crash: the simulation step and control period, the camera resolution and frame rate, and
the MuJoCo renderer (which needs OpenGL). Derandomized: the same examples on every run.
"""

from __future__ import annotations

import json
import re

from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from juggler.cli import main
from juggler.world.params import describe_parameters

COST_ONLY = {"simulation", "cameras.resolution_px", "cameras.frame_rate_hz", "cameras.renderer"}
PARAMETERS = [row for row in describe_parameters()
              if row["key"] not in COST_ONLY and row["key"].split(".")[0] not in COST_ONLY]


def _value(row: dict, draw) -> str:
    """A TOML value for one parameter, uniformly inside its documented range."""
    if row["choices"]:
        return json.dumps(draw(st.sampled_from(row["choices"])))
    if row["rows"]:  # a list of rows, each component within its own range (paddle bumps)
        rows = [[draw(st.floats(min_value=lo, max_value=hi, allow_nan=False))
                 for lo, hi in zip(row["low"], row["high"], strict=True)]
                for _ in range(draw(st.integers(min_value=0, max_value=min(row["rows"], 4))))]
        return json.dumps(rows)
    low, high = float(row["low"]), float(row["high"])
    number = st.floats(min_value=low, max_value=high, allow_nan=False)
    if isinstance(row["default"], int) and not isinstance(row["default"], bool):
        return str(draw(st.integers(min_value=int(low), max_value=int(high))))
    if isinstance(row["default"], tuple):
        values = [draw(number) for _ in row["default"]]
        return "[" + ", ".join(repr(v) for v in values) + "]"
    return repr(draw(number))


@st.composite
def world_settings(draw) -> list[str]:
    rows = draw(st.lists(st.sampled_from(PARAMETERS), min_size=4, max_size=4,
                         unique_by=lambda r: r["key"]))
    settings_ = []
    for row in rows:
        settings_ += ["--set", f"{row['key']}={_value(row, draw)}"]
    return settings_


PROGRESS_LINE = re.compile(r"^.+: (\d+/\d+[^(]* \(\d+ %\)|[^,]+), \d+:\d\d:\d\d elapsed$")
"""A line of the progress a command writes to stderr as it runs
(``juggler.progress.log_line``)."""


def _finishes_or_refuses(args: list[str]) -> str:
    """Exit 0 with the command's JSON on stdout (``"ran"``), or exit 2 with nothing on stdout
    and a last stderr line ``juggler: error: ...`` after nothing but progress lines
    (``"refused"``)."""
    result = CliRunner().invoke(main, args)
    assert "Traceback" not in result.output, (args, result.output)
    if result.exit_code == 0:
        summary = json.loads(result.stdout)
        assert summary["world"].startswith("lab1989 (") and summary["world_version"] >= 1, args
        return "ran"
    assert result.exit_code == 2 and isinstance(result.exception, SystemExit), (
        args, result.exit_code, result.exception, result.output[-2000:])
    assert result.stdout == "", (args, result.stdout)
    *before, last = result.stderr.strip().splitlines()
    assert last.startswith("juggler: error: "), (args, result.stderr)
    assert all(PROGRESS_LINE.match(line) for line in before), (args, result.stderr)
    return "refused"


def _settings(examples: int) -> settings:
    return settings(max_examples=examples, derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])


def _most_ran(outcomes: list[str]) -> None:
    """A refusal is a valid outcome, but a validator that refused every sampled world would
    pass each example: at least half of the documented ranges' worlds must run (measured:
    35 of the 40 drop examples, 2 of the 4 short reproduce examples)."""
    assert outcomes.count("ran") >= len(outcomes) / 2, outcomes


def test_property_drop_finishes_or_refuses() -> None:
    outcomes: list[str] = []

    @_settings(40)
    @given(world=world_settings())
    def example(world: list[str]) -> None:
        outcomes.append(_finishes_or_refuses(["drop", "--drops", "4", "--jobs", "1", "--json",
                                              *world]))

    example()
    _most_ran(outcomes)


def test_property_juggle_finishes_or_refuses() -> None:
    outcomes: list[str] = []

    @_settings(30)
    @given(world=world_settings())
    def example(world: list[str]) -> None:
        outcomes.append(_finishes_or_refuses(["juggle", "--runs", "2", "--max-hits", "3",
                                              "--jobs", "1", "--json", *world]))

    example()
    _most_ran(outcomes)


def test_property_short_reproduce_finishes_or_refuses(tmp_path_factory,
                                                      short_learning_stages) -> None:
    outcomes: list[str] = []

    @_settings(4)
    @given(world=world_settings())
    def example(world: list[str]) -> None:
        out = tmp_path_factory.mktemp("reproduce")
        outcomes.append(_finishes_or_refuses(["reproduce", "--drops", "4", "--runs", "1",
                                              "--max-hits", "2", "--jobs", "1", "--json",
                                              "--out", str(out), *world]))

    example()
    _most_ran(outcomes)
