"""The ``juggler`` command on bad world input: one line naming the problem, exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner, Result
from conftest import assert_one_line_error

from juggler.cli import main


def _drop(world: str) -> Result:
    return CliRunner().invoke(main, ["drop", "--drops", "2", "--world", world])


# (name, file text, fragments the message must name besides the file)
WORLD_FILE_ERRORS = [
    ("unknown_top_level_key", 'base = "lab1989"\ngravity = 9.81\n', ["'gravity'"]),
    ("unknown_section_key", "[ball]\nmass = 0.07\n", ["[ball]", "'mass'", "mass_kg"]),
    ("wrong_type", '[ball]\nmass_kg = "heavy"\n', ["[ball]", "mass_kg", "'heavy'", "number"]),
    ("out_of_range", "[ball]\nmass_kg = 5.0\n",
     ["[ball]", "mass_kg", "5.0", "[0.001, 1.0]", "kg"]),
    ("not_an_integer", "[cameras]\nresolution_px = 256.5\n",
     ["[cameras]", "resolution_px", "256.5", "integer"]),
    ("not_finite", "[ball]\nmass_kg = nan\n", ["[ball]", "mass_kg", "nan", "finite"]),
    ("wrong_list_length", "[arm]\njoint_zero_offset_rad = [0.0, 0.1]\n",
     ["[arm]", "joint_zero_offset_rad", "[0.0, 0.1]", "3"]),
    ("wrong_list_element", '[arm]\njoint_zero_offset_rad = [0.0, "a", 0.0]\n',
     ["[arm]", "joint_zero_offset_rad", "'a'", "number"]),
    ("bad_choice", '[cameras]\nprojection = "fisheye"\n',
     ["[cameras]", "projection", "'fisheye'", "'orthographic'", "'perspective'"]),
    ("unknown_base", 'base = "lab2000"\n', ["base", "'lab2000'", "ideal", "lab1989"]),
    ("section_not_a_table", "ball = 3\n", ["ball", "3", "table"]),
    ("name_not_a_string", "name = 3\n", ["name", "3", "string"]),
    ("inconsistent_periods", "[simulation]\ncontrol_period_s = 0.00105\n",
     ["[simulation]", "control_period_s", "0.00105", "timestep_s"]),
    ("invalid_toml", "[ball\nmass_kg = 0.07\n", ["not valid TOML", "line 1"]),
]


@pytest.mark.parametrize(("case", "text", "fragments"), WORLD_FILE_ERRORS,
                         ids=[c[0] for c in WORLD_FILE_ERRORS])
def test_cli_world_file_error_is_one_line_exit_2(tmp_path: Path, case: str, text: str,
                                                 fragments: list[str]) -> None:
    path = tmp_path / f"{case}.toml"
    path.write_text(text)
    assert_one_line_error(_drop(str(path)), str(path), *fragments)


def test_cli_missing_world_file_is_one_line_exit_2(tmp_path: Path) -> None:
    path = tmp_path / "absent.toml"
    assert_one_line_error(_drop(str(path)), str(path), "not found")


def test_cli_unknown_world_name_is_one_line_exit_2() -> None:
    assert_one_line_error(_drop("lab2000"), "unknown world", "'lab2000'", "ideal", "lab1989")


def test_cli_world_file_not_utf8_is_one_line_exit_2(tmp_path: Path) -> None:
    path = tmp_path / "utf16.toml"
    path.write_bytes("[ball]\nmass_kg = 0.07\n".encode("utf-16"))
    assert_one_line_error(_drop(str(path)), str(path))


def test_cli_world_file_error_in_real_process(tmp_path: Path) -> None:
    """The same through a real ``juggler`` process: stderr has one line, no traceback."""
    path = tmp_path / "range.toml"
    path.write_text('base = "lab1989"\n[cameras]\nlatency_s = 0.5\n')
    proc = subprocess.run([sys.executable, "-m", "juggler.cli", "drop", "--drops", "2",
                           "--world", str(path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""
    assert proc.stderr.strip().splitlines() == [
        f"juggler: error: {path}: [cameras]: latency_s = 0.5: expected a value in "
        "[0.0, 0.2] (s)"]


def test_cli_valid_world_file_runs(tmp_path: Path) -> None:
    """A correct file passes the same path (the error tests fail for the right reason)."""
    path = tmp_path / "good.toml"
    path.write_text('base = "ideal"\n[ball]\nmass_kg = 0.02\n')
    result = CliRunner().invoke(main, ["drop", "--drops", "2", "--world", str(path), "--json"])
    assert result.exit_code == 0, result.output
    assert '"world": "good"' in result.stdout


# (--set argument, fragments the one-line message must name)
SETTING_ERRORS = [
    ("ball.mass=0.06", ["--set ball.mass=0.06", "'mass'", "mass_kg"]),
    ("ball.mass_kg=5", ["--set ball.mass_kg=5", "mass_kg", "[0.001, 1.0]", "kg"]),
    ("ball.mass_kg=heavy", ["mass_kg", "'heavy'", "number"]),
    ("ball.mass_kg=", ["mass_kg", "''", "number"]),
    ("mass_kg=0.06", ["--set mass_kg=0.06", "SECTION.KEY=VALUE"]),
    ("ball.mass_kg", ["--set ball.mass_kg", "SECTION.KEY=VALUE"]),
    ("base.name=ideal", ["unknown section", "'base'", "ball", "cameras"]),
    ("cameras.projection=fisheye", ["projection", "'fisheye'", "'perspective'"]),
    ("arm.joint_zero_offset_rad=[0, 0.1]", ["joint_zero_offset_rad", "3"]),
    ("ball.mass_kg=0.07\n[ball]", ["on one line"]),
    ("ball.mass_kg=0.07 x = 1", ["mass_kg"]),
    ("paddle.restitution_edge_loss=0.3", ["restitution_edge_loss", "0.3", "corners"]),
]


@pytest.mark.parametrize(("setting", "fragments"), SETTING_ERRORS,
                         ids=[c[0].replace("\n", "\\n") for c in SETTING_ERRORS])
def test_cli_bad_setting_is_one_line_exit_2(setting: str, fragments: list[str]) -> None:
    result = CliRunner().invoke(main, ["drop", "--drops", "2", "--set", setting])
    assert_one_line_error(result, *fragments)


def test_cli_setting_changes_the_run_and_names_it() -> None:
    """``--set release.height_m=1.0`` drops from 1.0 m, and the JSON names the change."""
    result = CliRunner().invoke(main, ["drop", "--drops", "2", "--world", "ideal", "--json",
                                       "--set", "release.height_m=1.0"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["world"] == "ideal (release.height_m=1.0)"
    assert summary["height_m"] == 1.0


def test_cli_world_name_with_quotes_runs(tmp_path: Path) -> None:
    """A world name is free text: quotes and angle brackets do not break the MuJoCo model."""
    path = tmp_path / "named.toml"
    path.write_text('base = "ideal"\nname = "my \\"best\\" <lab>"\n')
    result = CliRunner().invoke(main, ["drop", "--drops", "2", "--world", str(path), "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["world"] == 'my "best" <lab>'


@pytest.mark.parametrize(("args", "named"), [
    (["drop", "--drops", "2", "--seed", "1", "--seed", "2"], "--seed"),
    (["drop", "--drops", "2", "--drops", "3"], "--drops"),
    (["compare", "--floor", "--no-floor", "--learners", "none"], "--floor/--no-floor"),
])
def test_cli_option_given_twice_is_refused(args: list[str], named: str) -> None:
    """click keeps the last of a repeated option silently; juggler names it instead."""
    assert_one_line_error(CliRunner().invoke(main, args), f"option {named} is given more "
                          "than once")


def test_cli_repeatable_options_still_repeat() -> None:
    """``--set`` is made to repeat: two settings both apply."""
    result = CliRunner().invoke(main, ["drop", "--drops", "2", "--world", "ideal", "--json",
                                       "--set", "release.height_m=1.0",
                                       "--set", "ball.mass_kg=0.06"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["world"] == "ideal (ball.mass_kg=0.06, release.height_m=1.0)"


def test_cli_setting_with_a_space_for_its_equals_sign_is_named() -> None:
    """``--set cameras.latency_s 0.03`` was reported as an unexpected extra argument."""
    for command in (["drop", "--drops", "2"], ["params"]):
        result = CliRunner().invoke(main, [*command, "--set", "cameras.latency_s", "0.03"])
        assert_one_line_error(result, "'cameras.latency_s' has no value: write "
                                      "SECTION.KEY=VALUE")
