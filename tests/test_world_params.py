"""World parameters: overrides, documentation, ranges, and the built-in worlds."""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from importlib import resources
from pathlib import Path

import pytest

from juggler.world.params import (
    BUILTIN_WORLDS,
    SECTIONS,
    ArmParams,
    PaddleParams,
    SimulationParams,
    WorldFileError,
    WorldParameterError,
    WorldParams,
    apply_overrides,
    apply_settings,
    describe_parameters,
    load_world,
    toml_spelling,
)


def _toml_value(value: object) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)


def _toml(params_dict: dict, base: str) -> str:
    """Every parameter of ``params_dict`` (WorldParams.to_dict()) as a world file, with its
    version."""
    lines = [f'base = "{base}"', f"version = {params_dict['version']}"]
    for section in SECTIONS:
        lines.append(f"[{section}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in params_dict[section].items()]
    return "\n".join(lines) + "\n"


def _flat(params: WorldParams) -> dict[str, object]:
    return {f"{s}.{k}": v for s, table in params.to_dict().items() if s in SECTIONS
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
    # Named by the settings sorted by key, each in one form (spaces around = dropped).
    assert user.name == ("lab1989 (arm.joint_zero_offset_rad=[0, -0.02, -0.03], "
                         "ball.mass_kg=0.06, cameras.projection=orthographic)")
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


def test_params_defaults_are_the_ideal_world_but_its_restitution_setting() -> None:
    """Every default is the ideal world's value but the setting of its contact's restitution
    (version 3, set so that the unlearned robot's hits rise to their aims: ideal.toml)."""
    defaults = WorldParams(name="ideal", version=3)
    paddle = dataclasses.replace(defaults.paddle, restitution=0.704)
    assert load_world("ideal") == dataclasses.replace(defaults, paddle=paddle)


@pytest.mark.parametrize("world", BUILTIN_WORLDS)
def test_params_world_round_trips_through_a_file(tmp_path: Path, world: str) -> None:
    """Writing every value of a built-in world to a file and loading it gives the world back:
    the validation accepts every value it should (types, ints, lists, choices)."""
    params = load_world(world)
    path = tmp_path / f"{world}.toml"
    path.write_text(_toml(params.to_dict(), base="ideal"))
    # Named after the file, whole: a copy of a built-in world is not taken for it.
    assert load_world(path) == dataclasses.replace(params, name=f"{world}.toml")
    assert load_world(path).parameter_hash() == params.parameter_hash()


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


# One bad value per line: (section, key, value as a world file gives it, the same value built
# in Python). The check made on construction and the loader's must say the same thing.
BAD_VALUES = [
    ("paddle", "restitution", 1.5, 1.5),
    ("paddle", "restitution", True, True),
    ("paddle", "restitution", float("nan"), float("nan")),
    ("cameras", "resolution_px", 64.5, 64.5),
    ("cameras", "projection", "fisheye", "fisheye"),
    ("arm", "joint_zero_offset_rad", [0.0, 0.0], (0.0, 0.0)),
    ("arm", "joint_zero_offset_rad", [0.0, "a", 0.0], (0.0, "a", 0.0)),
    ("arm", "joint_zero_offset_rad", [0.0, float("inf"), 0.0], (0.0, float("inf"), 0.0)),
    ("arm", "joint_zero_offset_rad", [0.0, 0.5, 0.0], (0.0, 0.5, 0.0)),
    ("simulation", "control_period_s", 0.00105, 0.00105),
]


@pytest.mark.parametrize(("section", "key", "toml_value", "value"), BAD_VALUES,
                         ids=[f"{s}.{k}={v!r}" for s, k, v, _ in BAD_VALUES])
def test_params_construction_checks_like_the_loader(section: str, key: str, toml_value: object,
                                                    value: object) -> None:
    """A section built in Python (or by dataclasses.replace) refuses a bad value with the
    loader's message, less the file's name in front."""
    with pytest.raises(WorldFileError) as from_file:
        apply_overrides(WorldParams(), {section: {key: toml_value}}, "w.toml")
    with pytest.raises(WorldParameterError) as built:
        SECTIONS[section](**{key: value})
    with pytest.raises(WorldParameterError) as replaced:
        dataclasses.replace(getattr(WorldParams(), section), **{key: value})
    assert not isinstance(built.value, WorldFileError)
    expected = str(from_file.value).removeprefix("w.toml: ")
    # Values as the world file spells them: a tuple as a TOML list, True as true.
    assert f"{key} = {toml_spelling(toml_value)}: " in expected
    assert "True" not in expected and "(0.0" not in expected
    assert str(built.value) == expected
    assert str(replaced.value) == expected


def test_params_construction_checks_across_fields() -> None:
    """Limits that depend on another parameter are checked on construction too, with the
    loader's messages."""
    with pytest.raises(WorldParameterError, match=r"^\[paddle\] restitution_edge_loss = 0.3 "
                       r"with restitution = 0.7: expected at most \(restitution - 0.3\) / 2 = "
                       r"0.2, so"):
        PaddleParams(restitution=0.7, restitution_edge_loss=0.3)
    with pytest.raises(WorldParameterError, match=r"^\[simulation\] control_period_s = 0.001: "
                       r"expected a whole multiple of timestep_s = 0.0003$"):
        SimulationParams(timestep_s=0.0003)
    with pytest.raises(WorldParameterError, match=r"^name = 3: expected a string$"):
        WorldParams(name=3)  # type: ignore[arg-type]
    with pytest.raises(WorldParameterError, match="'version' parameter must be an int >= 1"):
        WorldParams(version=0)


def test_params_construction_normalises_values() -> None:
    """Numbers are stored as floats and vectors as tuples, however they were given, so equal
    worlds compare (and hash) equal."""
    arm = ArmParams(joint_zero_offset_rad=[0, -0.02, 0], link_mass_kg=6)  # type: ignore[arg-type]
    assert arm.joint_zero_offset_rad == (0.0, -0.02, 0.0)
    assert type(arm.link_mass_kg) is float
    assert all(type(x) is float for x in arm.joint_zero_offset_rad)


def test_params_dependent_limits_are_described() -> None:
    """``juggler params`` shows the limits that depend on other parameters."""
    limits = {row["key"]: row["limit"] for row in describe_parameters() if row["limit"]}
    assert limits == {
        "simulation.control_period_s": "a whole multiple of simulation.timestep_s",
        "paddle.restitution_edge_loss": "at most (paddle.restitution - 0.3) / 2",
        "release.height_m": "more than the ball radius, ball.diameter_m / 2",
        "release.position_m": "over the paddle: |x| and |y| below paddle.size_m / 2",
        "arm.encoder_counts_per_rev": "0 (exact) or at least 1024",
        "cameras.radial_distortion": "(0, 0) with cameras.renderer = 'mujoco'; a lens whose "
                                     "image the cameras can invert out to the image's corner "
                                     "(with distance_m and field_of_view_m)",
        "paddle.contact_stiffness": "its contact, pi / sqrt(k), at least 10 "
                                    "simulation.timestep_s",
        "cameras.frame_rate_hz": "at most 1 / simulation.control_period_s (an exposure is "
                                 "taken on a control tick)",
    }


@pytest.mark.parametrize("world", BUILTIN_WORLDS)
def test_params_builtin_worlds_state_their_version(world: str) -> None:
    """Version 2: the adaptive step changed ideal's and lab1989's numbers; workshop is new.
    Version 3 of ideal: its restitution set so that unlearned hits rise to their aims."""
    text = resources.files("juggler.world").joinpath("worlds", f"{world}.toml").read_text()
    expected = {"ideal": 3, "lab1989": 2, "workshop": 1}[world]
    assert tomllib.loads(text)["version"] == load_world(world).version == expected


def test_params_step_mode_and_flight_integrator_are_checked() -> None:
    """The fixed step can be forced, from a file or ``--set``; other words are refused."""
    fixed = apply_settings(load_world("lab1989"), ["simulation.step_mode=fixed"])
    assert fixed.simulation.step_mode == "fixed"
    assert load_world("lab1989").simulation.step_mode == "adaptive"
    with pytest.raises(WorldParameterError, match=r"^\[simulation\]: step_mode = 'auto': "
                                                  r"expected one of 'adaptive', 'fixed'$"):
        SimulationParams(step_mode="auto")
    with pytest.raises(WorldParameterError, match="flight_integrator = 'rk45'"):
        SimulationParams(flight_integrator="rk45")


def test_params_version_read_from_file_and_defaults_to_one(tmp_path: Path) -> None:
    """A file's version is its own: stated, it is read; not stated, it is 1 whatever the base."""
    stated = tmp_path / "stated.toml"
    stated.write_text('base = "lab1989"\nversion = 3\n[ball]\nmass_kg = 0.06\n')
    assert load_world(stated).version == 3
    silent = tmp_path / "silent.toml"
    silent.write_text('base = "lab1989"\n')
    assert load_world(silent).version == 1
    bad = tmp_path / "bad.toml"
    bad.write_text("version = 0\n")
    with pytest.raises(WorldFileError, match=r"bad.toml: The 'version' parameter must be"):
        load_world(bad)
    assert apply_settings(load_world(stated), ["ball.mass_kg=0.07"]).version == 3


def test_params_hash_ignores_name_and_version_and_follows_every_parameter() -> None:
    """The hash is the same for the same parameters (whatever the name and version, and for
    values given as ints or lists) and changes when any one parameter changes."""
    lab = load_world("lab1989")
    digest = lab.parameter_hash()
    assert re.fullmatch(r"[0-9a-f]{64}", digest), digest  # SHA-256, lowercase hex
    assert load_world("lab1989").parameter_hash() == digest  # equal params, a fresh load
    assert dataclasses.replace(lab, name="other", version=7).parameter_hash() == digest
    again = apply_overrides(WorldParams(), {s: dataclasses.asdict(getattr(lab, s))
                                            for s in SECTIONS}, "copy")
    assert again.parameter_hash() == digest
    assert apply_settings(lab, ["ball.mass_kg=0.0700001"]).parameter_hash() != digest
    assert apply_settings(lab, ["cameras.renderer=mujoco"]).parameter_hash() != digest
    assert load_world("ideal").parameter_hash() != digest


IDEAL_HASH = "bb5c300373371b9080a2ca62111160eec56f7438ab4d33798480da459aa07b64"
"""The defaults' parameter hash (until ideal's version 3, the ideal world's), written down
when it was introduced, again when ``simulation.step_mode`` and
``simulation.flight_integrator`` were added (world version 2), and again when the
imperfections of issue 11 were added, each off (bumps, speed-dependent restitution, lens
distortion, encoder counts, the zero offsets' warm-up): same numbers, same version, a new
hash."""


def test_params_hash_is_stable_across_processes() -> None:
    """The hash does not depend on the process (no salted ``hash()``, no dict order): results
    hashed today compare with results hashed later. A new parameter changes it, on purpose."""
    assert WorldParams().parameter_hash() == IDEAL_HASH


BUILTIN_VERSIONS_AND_HASHES = {
    "ideal": (3, "6ecdb53852dc5091bb5a122965740d6d92840c21feb1b5f7d50d73034864c2b6"),
    "lab1989": (2, "34b35fe0aa00bbde6da4bedb1355296dd2553be6b2bb4a2efa4763aec0700ebe"),
    "workshop": (1, "6b2ce312c8cc57240e144cf7a9836b562b64ac076235a4ca7c15e69c82a77f55"),
}
"""Each built-in world's version with its parameter hash, pinned: a built-in world is
calibrated once and kept, and a change of its values must bump its version. Changing a value
fails this test; the fix is a new version (and a new pair here, with the reason in the world's
file), never a new hash under the old version. A new parameter (off) changes every hash at
the same version, as IDEAL_HASH's history says."""


@pytest.mark.parametrize("world", sorted(BUILTIN_VERSIONS_AND_HASHES))
def test_params_builtin_world_values_are_pinned_to_its_version(world: str) -> None:
    params = load_world(world)
    assert (params.version, params.parameter_hash()) == BUILTIN_VERSIONS_AND_HASHES[world]



@pytest.mark.parametrize(("settings", "fragment"), [
    (["paddle.contact_stiffness=1e7", "simulation.timestep_s=0.0005"],
     "its contact (pi / sqrt(k) = 0.99 ms) spans 2.0 physics steps"),
    (["simulation.timestep_s=0.001"], "spans 5.7 physics steps"),
    (["cameras.frame_rate_hz=200", "simulation.control_period_s=0.01",
      "simulation.timestep_s=0.0001"], "frame_rate_hz = 200.0: expected at most 1 / "
                                       "simulation.control_period_s = 100 Hz"),
])
def test_params_numerics_that_cannot_hold_are_refused(settings: list[str],
                                                      fragment: str) -> None:
    """A contact of 2 steps threw the ball up with e = 1.48 (measured on ideal; 5.7 steps gave
    0.78 for 0.72), and frames faster than the control ticks fell ever further behind."""
    with pytest.raises(WorldParameterError, match=re.escape(fragment)):
        apply_settings(load_world("ideal"), settings)
    assert apply_settings(load_world("ideal"), ["paddle.contact_stiffness=1e6"])  # 31 steps



def test_params_minus_zero_is_zero() -> None:
    """``-0.0`` and ``0.0`` simulate alike: they are stored alike, and hash alike."""
    lab = load_world("lab1989")
    same = apply_settings(lab, ["paddle.surface_curvature_per_m=[-0.0, 0.15]",
                                "cameras.latency_s=-0.0"])
    assert same.paddle.surface_curvature_per_m == (0.0, 0.15)
    assert math.copysign(1.0, same.paddle.surface_curvature_per_m[0]) == 1.0
    assert math.copysign(1.0, same.cameras.latency_s) == 1.0
    assert same.parameter_hash() == apply_settings(lab, ["cameras.latency_s=0.0"]).parameter_hash()
