"""World parameters: overrides, documentation, ranges, and the built-in worlds."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from juggler.world.params import (
    BUILTIN_WORLDS,
    SECTIONS,
    WorldFileError,
    WorldParams,
    apply_settings,
    describe_parameters,
    load_world,
)


def _toml_value(value: object) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)


def _toml(params_dict: dict, base: str) -> str:
    """Every parameter of ``params_dict`` (WorldParams.to_dict()) as a world file."""
    lines = [f'base = "{base}"']
    for section in SECTIONS:
        lines.append(f"[{section}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in params_dict[section].items()]
    return "\n".join(lines) + "\n"


def _flat(params: WorldParams) -> dict[str, object]:
    return {f"{s}.{k}": v for s, table in params.to_dict().items() if s != "name"
            for k, v in table.items()}


def test_params_user_file_overrides_only_its_value(tmp_path: Path) -> None:
    """base = "lab1989" plus one value: that value changes, nothing else (the name becomes the
    file's stem)."""
    path = tmp_path / "slow_camera.toml"
    path.write_text('base = "lab1989"\n[cameras]\nlatency_s = 0.05\n')
    user, lab = load_world(path), load_world("lab1989")
    changed = {k for k, v in _flat(user).items() if _flat(lab)[k] != v}
    assert changed == {"cameras.latency_s"}
    assert user.cameras.latency_s == 0.05
    assert user.name == "slow_camera"
    assert lab.cameras.latency_s != 0.05


def test_params_settings_change_only_their_values_and_rename_the_world() -> None:
    """``--set`` values are read as TOML (numbers, lists) or as a bare word; each changes its
    one parameter, and the name says what was changed."""
    lab = load_world("lab1989")
    settings = ("arm.joint_zero_offset_rad=[0, -0.02, -0.03]", "cameras.projection=orthographic",
                "ball.mass_kg = 0.06")
    user = apply_settings(lab, settings)
    changed = {k for k, v in _flat(user).items() if _flat(lab)[k] != v}
    assert changed == {"arm.joint_zero_offset_rad", "cameras.projection", "ball.mass_kg"}
    assert user.arm.joint_zero_offset_rad == (0.0, -0.02, -0.03)
    assert user.cameras.projection == "orthographic"
    assert user.ball.mass_kg == 0.06
    assert user.name == "lab1989 (" + ", ".join(settings) + ")"
    assert apply_settings(lab, ()) == lab


def test_params_file_base_defaults_to_ideal(tmp_path: Path) -> None:
    path = tmp_path / "heavier.toml"
    path.write_text("[ball]\nmass_kg = 0.02\n")
    user, ideal = _flat(load_world(path)), _flat(load_world("ideal"))
    assert {k for k, v in user.items() if ideal[k] != v} == {"ball.mass_kg"}


def test_params_every_parameter_documented_with_range() -> None:
    """Each parameter has a unit, a doc and either a [low, high] range or choices."""
    rows = describe_parameters()
    assert len(rows) == sum(len(dataclasses.fields(cls)) for cls in SECTIONS.values())
    for row in rows:
        assert row["unit"], row["key"]
        assert row["doc"] and len(row["doc"]) > 5, row["key"]
        has_range = row["low"] is not None and row["high"] is not None
        has_choices = bool(row["choices"])
        assert has_range != has_choices, row["key"]
        if has_range:
            assert row["low"] < row["high"], row["key"]


def test_params_defaults_within_their_ranges() -> None:
    for row in describe_parameters():
        default = row["default"]
        if row["choices"]:
            assert default in row["choices"], row["key"]
            continue
        values = default if isinstance(default, tuple) else (default,)
        for value in values:
            assert row["low"] <= value <= row["high"], (row["key"], value)


def test_params_defaults_are_the_ideal_world() -> None:
    assert load_world("ideal") == WorldParams(name="ideal")


@pytest.mark.parametrize("world", BUILTIN_WORLDS)
def test_params_world_round_trips_through_a_file(tmp_path: Path, world: str) -> None:
    """Writing every value of a built-in world to a file and loading it gives the world back:
    the validation accepts every value it should (types, ints, lists, choices)."""
    params = load_world(world)
    path = tmp_path / f"{world}.toml"
    path.write_text(_toml(params.to_dict(), base="ideal"))
    assert load_world(path) == params


def test_params_lab1989_departs_from_ideal() -> None:
    """lab1989 is the imperfect lab: drag, spin, noise, latency, perspective, pose errors."""
    ideal, lab = _flat(load_world("ideal")), _flat(load_world("lab1989"))
    changed = {k for k in ideal if ideal[k] != lab[k]}
    assert {"ball.drag_coefficient", "air.density_kgpm3", "paddle.restitution",
            "paddle.restitution_std", "paddle.surface_tilt_std_rad", "cameras.projection",
            "cameras.latency_s", "cameras.pose_error_x_camera",
            "arm.joint_zero_offset_rad"} <= changed


def test_params_load_world_errors_are_one_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[paddle]\nrestitution = 1.5\n")
    with pytest.raises(WorldFileError) as info:
        load_world(path)
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message and "restitution" in message and "1.5" in message
