"""World input the audit found loose: ``--set`` order and spelling, user files that claim a
built-in world's name or say nothing, and misspelled keys. Bad input is one line naming the
problem (exit status 2 on the command line); good input gives the same world in any order."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner, Result
from conftest import assert_one_line_error

from juggler.cli import main
from juggler.world.params import (
    BUILTIN_WORLDS,
    WorldFileError,
    WorldParameterError,
    apply_settings,
    load_world,
)

PERIODS = ("simulation.timestep_s=0.0005", "simulation.control_period_s=0.0005")


def _invoke(*args: str) -> Result:
    return CliRunner().invoke(main, list(args))


def _world_file(tmp_path: Path, text: str, stem: str = "mine") -> Path:
    path = tmp_path / f"{stem}.toml"
    path.write_text(text)
    return path


# --- 1. --set: all settings applied, then the rules between values checked once ------------

def test_settings_tied_by_a_rule_apply_in_either_order() -> None:
    lab = load_world("lab1989")
    for order in (PERIODS, PERIODS[::-1]):
        world = apply_settings(lab, order)
        assert world.simulation.timestep_s == world.simulation.control_period_s == 0.0005


def test_cli_settings_tied_by_a_rule_run_in_either_order() -> None:
    for order in (PERIODS, PERIODS[::-1]):
        result = _invoke("juggle", "--runs", "1", "--max-hits", "2", "--json",
                         "--set", order[0], "--set", order[1])
        assert result.exit_code == 0, (order, result.output, result.exception)
        start = result.stdout.index("{")
        assert json.loads(result.stdout[start:])["world"] == (
            "lab1989 (simulation.control_period_s=0.0005, simulation.timestep_s=0.0005)")


def test_settings_breaking_a_rule_together_name_the_setting_responsible() -> None:
    """The rule is checked on the final world (not after the first setting); the message
    names the ``--set``s behind it, not the others."""
    settings = ["simulation.timestep_s=0.002", "ball.mass_kg=0.06",
                "simulation.control_period_s=0.003"]
    with pytest.raises(WorldFileError) as info:
        apply_settings(load_world("lab1989"), settings)
    message = str(info.value)
    assert message == ("--set simulation.timestep_s=0.002 --set simulation.control_period_s="
                       "0.003: [simulation] control_period_s = 0.003: expected a whole "
                       "multiple of timestep_s = 0.002"), message
    assert "ball.mass_kg" not in message and "\n" not in message


def test_cli_settings_breaking_a_rule_is_one_line_exit_2() -> None:
    assert_one_line_error(
        _invoke("drop", "--drops", "2", "--set", "paddle.restitution=0.7",
                "--set", "paddle.restitution_edge_loss=0.3"),
        "--set paddle.restitution=0.7", "--set paddle.restitution_edge_loss=0.3",
        "restitution_edge_loss = 0.3", "corners")


# --- 2. --set: the world's name is canonical ------------------------------------------------

def test_settings_name_is_the_same_in_any_order() -> None:
    lab = load_world("lab1989")
    one = apply_settings(lab, ["cameras.latency_s=0.02", "ball.mass_kg=0.06"])
    other = apply_settings(lab, ["ball.mass_kg=0.06", "cameras.latency_s=0.02"])
    assert one.name == other.name == "lab1989 (ball.mass_kg=0.06, cameras.latency_s=0.02)"
    assert one == other and one.parameter_hash() == other.parameter_hash()


SPELLINGS = [  # (a spelling with spaces, its standard form)
    (" ball.mass_kg = 0.07 ", "ball.mass_kg=0.07"),
    ("ball.mass_kg =0.07", "ball.mass_kg=0.07"),
    ("ball . mass_kg=0.07", "ball.mass_kg=0.07"),
    ("  ball.mass_kg=7e-2  ", "ball.mass_kg=7e-2"),
    ("cameras.projection = orthographic", "cameras.projection=orthographic"),
    ('cameras.projection= "perspective"', 'cameras.projection="perspective"'),
    ("arm.joint_zero_offset_rad = [0,-0.02,-0.03]", "arm.joint_zero_offset_rad=[0,-0.02,-0.03]"),
]


@pytest.mark.parametrize(("spelling", "standard"), SPELLINGS, ids=[s[1] for s in SPELLINGS])
def test_settings_name_ignores_spaces_around_key_and_value(spelling: str, standard: str) -> None:
    """Spaces around key and value do not enter the name; the standard form's name is the
    same as it always was (stored results carry it): ``world (section.key=value)``."""
    for world in BUILTIN_WORLDS:
        params = load_world(world)
        spaced, plain = apply_settings(params, [spelling]), apply_settings(params, [standard])
        assert spaced.name == plain.name == f"{world} ({standard})"
        assert spaced == plain


def test_cli_settings_name_is_the_same_in_any_order() -> None:
    names = set()
    for settings in (["cameras.latency_s=0.02", "ball.mass_kg=0.06"],
                     [" ball.mass_kg = 0.06 ", "cameras.latency_s=0.02"]):
        result = _invoke("drop", "--drops", "2", "--json", "--set", settings[0],
                         "--set", settings[1])
        assert result.exit_code == 0, (result.output, result.exception)
        names.add(json.loads(result.stdout[result.stdout.index("{"):])["world"])
    assert names == {"lab1989 (ball.mass_kg=0.06, cameras.latency_s=0.02)"}


# --- 3. a user file's name ------------------------------------------------------------------

BAD_NAMES = [
    ("builtin", '"lab1989"', ["'lab1989'", "built-in", "choose another name"]),
    ("builtin_ideal", '"ideal"', ["'ideal'", "built-in", "choose another name"]),
    ("builtin_other_case", '"Workshop "', ["built-in", "choose another name"]),
    ("builtin_with_settings", '"lab1989 (ball.mass_kg=0.07)"',
     ["built-in", "choose another name"]),
    ("empty", '""', ["name = ''", "non-empty"]),
    ("blank", '"   "', ["name = '   '", "non-empty"]),
    ("unprintable", '"my\\u0007world"', ["name = 'my\\x07world'", "printable"]),
    ("newline", '"my\\nworld"', ["name = 'my\\nworld'", "printable"]),
]


@pytest.mark.parametrize(("case", "name", "fragments"), BAD_NAMES, ids=[c[0] for c in BAD_NAMES])
def test_user_file_bad_name_is_refused(tmp_path: Path, case: str, name: str,
                                       fragments: list[str]) -> None:
    path = _world_file(tmp_path, f'base = "lab1989"\nname = {name}\nversion = 2\n'
                                 "[ball]\nmass_kg = 0.05\n")
    with pytest.raises(WorldFileError) as info:
        load_world(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    for fragment in fragments:
        assert fragment in message, (fragment, message)
    assert_one_line_error(_invoke("drop", "--drops", "2", "--world", str(path)),
                           str(path), *fragments)
    # A name of its own is fine.
    path.write_text('base = "lab1989"\nname = "lab1989-heavy ball"\n[ball]\nmass_kg = 0.05\n')
    assert load_world(path).name == "lab1989-heavy ball"


def test_user_file_named_like_a_built_in_world_keeps_its_suffix(tmp_path: Path) -> None:
    """A copy of lab1989.toml being edited, with no name of its own, is not taken for the
    built-in world: it is named "lab1989.toml"; another file is named after its stem."""
    copy = tmp_path / "lab1989.toml"
    copy.write_text('base = "lab1989"\n[ball]\nmass_kg = 0.05\n')
    assert load_world(copy).name == "lab1989.toml"
    other = tmp_path / "heavy.toml"
    other.write_text('base = "lab1989"\n[ball]\nmass_kg = 0.05\n')
    assert load_world(other).name == "heavy"


# --- 4. an empty file -----------------------------------------------------------------------

@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n"], ids=["empty", "blank",
                                                                         "comment"])
def test_empty_world_file_is_refused(tmp_path: Path, text: str) -> None:
    path = _world_file(tmp_path, text)
    with pytest.raises(WorldFileError, match=r"no settings.*base = \"lab1989\""):
        load_world(path)
    assert_one_line_error(_invoke("drop", "--drops", "2", "--world", str(path)),
                           str(path), "no settings", 'base = "lab1989"')
    # base stays optional: a file with only a change starts from ideal.
    world = load_world(_world_file(tmp_path, text + "[ball]\nmass_kg = 0.07\n"))
    ideal = load_world("ideal")
    assert world.ball.mass_kg == 0.07
    assert world.cameras == ideal.cameras and world.paddle == ideal.paddle


# --- 5. did you mean ------------------------------------------------------------------------

MISSPELLINGS = [
    ("file_key", "[ball]\nmass_kgs = 0.07\n", ["[ball]", "'mass_kgs'", "did you mean 'mass_kg'?"]),
    ("file_section", "[bal]\nmass_kg = 0.07\n", ["'bal'", "did you mean 'ball'?"]),
    ("file_key_of_another_section", "[ball]\nrestitution = 0.8\n",
     ["[ball]", "'restitution'", "did you mean [paddle] restitution?"]),
    ("file_top_level", 'bsae = "lab1989"\n', ["'bsae'", "did you mean 'base'?"]),
]


@pytest.mark.parametrize(("case", "text", "fragments"), MISSPELLINGS,
                         ids=[c[0] for c in MISSPELLINGS])
def test_world_file_misspelling_gets_a_suggestion(tmp_path: Path, case: str, text: str,
                                                  fragments: list[str]) -> None:
    path = _world_file(tmp_path, text)
    with pytest.raises(WorldFileError) as info:
        load_world(path)
    for fragment in fragments:
        assert fragment in str(info.value), (fragment, str(info.value))
    assert_one_line_error(_invoke("drop", "--drops", "2", "--world", str(path)),
                           str(path), *fragments)


SETTING_MISSPELLINGS = [
    ("key", "ball.mass_kgs=0.07", ["[ball]", "'mass_kgs'", "did you mean 'mass_kg'?"]),
    ("section", "bal.mass_kg=0.07", ["unknown section 'bal'", "did you mean 'ball'?"]),
    ("key_of_another_section", "ball.restitution=0.8",
     ["'restitution'", "did you mean [paddle] restitution?"]),
]


@pytest.mark.parametrize(("case", "setting", "fragments"), SETTING_MISSPELLINGS,
                         ids=[c[0] for c in SETTING_MISSPELLINGS])
def test_setting_misspelling_gets_a_suggestion(case: str, setting: str,
                                               fragments: list[str]) -> None:
    with pytest.raises(WorldFileError) as info:
        apply_settings(load_world("lab1989"), [setting])
    assert str(info.value).startswith(f"--set {setting}: ")
    for fragment in fragments:
        assert fragment in str(info.value), (fragment, str(info.value))
    assert_one_line_error(_invoke("drop", "--drops", "2", "--set", setting),
                           f"--set {setting}", *fragments)
    # A key like none of them gets no guess.
    with pytest.raises(WorldFileError) as info:
        apply_settings(load_world("lab1989"), ["ball.zzz=1" if case != "section" else
                                               "qqqq.mass_kg=1"])
    assert "did you mean" not in str(info.value)


def test_numpy_numbers_are_world_values_as_python_numbers_are() -> None:
    """A sweep built with numpy (np.linspace, np.int64 counts, arrays for vectors) sets
    worlds as lists and floats do: the same values, the same parameter hash."""
    import numpy as np

    lab = load_world("lab1989")
    assert lab.with_value("cameras.resolution_px", np.int64(64)) == \
        lab.with_value("cameras.resolution_px", 64)
    assert type(lab.with_value("cameras.resolution_px", np.int64(64)).cameras.resolution_px) \
        is int
    swept = lab.with_value("ball.mass_kg", np.linspace(0.05, 0.07, 3)[2])
    assert swept.parameter_hash() == lab.with_value("ball.mass_kg", 0.07).parameter_hash()
    assert lab.with_value("release.position_m", np.array([0.01, 0.0])).release.position_m == \
        (0.01, 0.0)
    with pytest.raises(WorldParameterError, match="expected an integer"):
        lab.with_value("cameras.resolution_px", np.float64(64.0))
    with pytest.raises(WorldParameterError, match="expected a number"):
        lab.with_value("ball.mass_kg", np.bool_(True))


@pytest.mark.parametrize(("key", "message"), [
    ("ball.nosuch", r"parameter 'ball.nosuch': \[ball\] unknown key 'nosuch'"),
    ("ballmass", r"parameter 'ballmass': expected 'section.key'"),
    ("nosuch.x", r"parameter 'nosuch.x': unknown section 'nosuch'"),
    ("ball.mass_kg.x", r"expected 'section.key'"),
])
def test_a_bad_parameter_key_in_the_api_is_named(key, message) -> None:
    lab = load_world("lab1989")
    with pytest.raises(WorldParameterError, match=message):
        lab.with_value(key, 1.0)
    with pytest.raises(WorldParameterError, match=message):
        lab.value(key)


@pytest.mark.parametrize(("distance", "fov", "k", "accepted"), [
    (5.0, 2.2, (1.0, 1.0), True), (5.0, 2.2, (-1.0, -1.0), True),
    (1.0, 2.2, (1.0, 1.0), False), (1.0, 2.2, (-1.0, 0.0), False),
    (2.0, 3.0, (-0.5, 0.0), False), (1.0, 2.2, (-0.15, 0.0), False),
])
def test_a_lens_the_cameras_cannot_invert_is_refused(distance, fov, k, accepted) -> None:
    """radial_distortion's range (|k| <= 1) holds at the nominal 5 m and 2.2 m; nearer or
    wider, the undistortion diverged and the frames were silently wrong (~880 px at 1 m with
    k = (1, 1)). Such a lens is now refused, naming the geometry."""
    from juggler.world.params import CameraParams

    def make() -> CameraParams:
        return CameraParams(distance_m=distance, field_of_view_m=fov, radial_distortion=k)

    if accepted:
        assert make().radial_distortion == k
    else:
        with pytest.raises(WorldParameterError, match=rf"radial_distortion = .*: the image "
                           rf"cannot be undistorted out to its corner .*distance_m = "
                           rf"{distance:g} and field_of_view_m = {fov:g}"):
            make()
