"""A world's noise-only twin and its noise floor."""

from __future__ import annotations

import dataclasses
import json

from click.testing import CliRunner
from conftest import assert_run_lengths

from juggler.cli import main
from juggler.world.params import SECTIONS, load_world
from juggler.world.twins import PHYSICAL_TERMS, noise_only_twin, physical_twin, random_terms


def test_twin_is_ideal_plus_exactly_the_random_terms() -> None:
    lab, ideal = load_world("lab1989"), load_world("ideal")
    twin = noise_only_twin(lab)
    assert random_terms() == ("paddle.restitution_std", "paddle.surface_tilt_std_rad",
                              "release.position_std_m", "release.velocity_std_mps",
                              "cameras.pixel_noise_std")
    for section in SECTIONS:
        for f in dataclasses.fields(getattr(ideal, section)):
            key = f"{section}.{f.name}"
            source = lab if key in random_terms() else ideal
            assert getattr(getattr(twin, section), f.name) == \
                getattr(getattr(source, section), f.name), key
    assert twin.paddle.restitution_std == 0.0035 and twin.cameras.projection == "orthographic"
    assert twin.name == "lab1989 noise-only twin"


def test_twin_of_the_ideal_world_is_the_ideal_world() -> None:
    ideal = load_world("ideal")
    assert noise_only_twin(ideal).parameter_hash() == ideal.parameter_hash()


def test_floor_cli_reports_run_lengths_with_their_interval() -> None:
    args = ["floor", "--world", "lab1989", "--runs", "3", "--max-hits", "20", "--seed", "4",
            "--jobs", "1", "--json"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["world"] == "lab1989" and summary["twin_base"] == "ideal"
    assert summary["world_version"] == load_world("lab1989").version
    assert_run_lengths(summary, [r["hits"] for r in summary["runs"]], 20)
    assert summary["max_hits_per_run"] == 20 and len(summary["runs"]) == 3
    assert summary["random_terms"]["paddle.surface_tilt_std_rad"] == 0.009
    assert json.loads(CliRunner().invoke(main, args).stdout) == summary


def test_physical_twin_also_keeps_the_worlds_ball_air_and_paddle_contact() -> None:
    """The physical twin is the noise-only twin plus exactly the PHYSICAL_TERMS of the world:
    lab1989's 70 g ball with drag and spin, its air, its rubber paddle's friction and softer
    contact; everything the robot could calibrate (cameras, arm, paddle shape, restitution)
    stays ideal."""
    lab, ideal = load_world("lab1989"), load_world("ideal")
    twin = physical_twin(lab)
    kept = set(random_terms()) | set(PHYSICAL_TERMS)
    for section in SECTIONS:
        for f in dataclasses.fields(getattr(ideal, section)):
            key = f"{section}.{f.name}"
            source = lab if key in kept else ideal
            assert twin.value(key) == source.value(key), key
    assert twin.paddle.friction == 0.4 and twin.ball.mass_kg == 0.07
    assert twin.paddle.restitution == ideal.paddle.restitution  # the robot's own estimate
    assert twin.arm.joint_zero_offset_rad == ideal.arm.joint_zero_offset_rad
    assert twin.name == "lab1989 physical twin"
    assert physical_twin(ideal).parameter_hash() == ideal.parameter_hash()


def test_floor_cli_physical_twin_reports_its_terms() -> None:
    args = ["floor", "--world", "lab1989", "--twin", "physical", "--runs", "2", "--max-hits",
            "10", "--seed", "4", "--jobs", "1", "--json"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["twin"] == "physical"
    assert summary["physical_terms"]["paddle.friction"] == 0.4
    assert summary["twin_hash"] == physical_twin(load_world("lab1989")).parameter_hash()
    noise = json.loads(CliRunner().invoke(main, args[:3] + args[5:]).stdout)
    assert noise["twin"] == "noise" and "physical_terms" not in noise
    assert noise["twin_hash"] != summary["twin_hash"]


def test_floor_refuses_a_setting_its_twin_does_not_keep() -> None:
    """The twin is ideal plus some of the world's terms: a --set of any other changed
    nothing, silently; it is refused, and a kept term is taken."""
    from conftest import assert_one_line_error

    common = ["floor", "--runs", "1", "--max-hits", "2", "--jobs", "1"]
    assert_one_line_error(CliRunner().invoke(main, [*common, "--set", "cameras.latency_s=0.1"]),
                          "--set cameras.latency_s=0.1: the noise-only twin does not keep "
                          "cameras.latency_s", "paddle.restitution_std")
    assert_one_line_error(CliRunner().invoke(main, [*common, "--set", "paddle.friction=0.1"]),
                          "the noise-only twin does not keep paddle.friction")
    kept = CliRunner().invoke(main, [*common, "--set", "paddle.friction=0.1", "--twin",
                                     "physical", "--json"])
    assert kept.exit_code == 0, kept.output
    noisy = CliRunner().invoke(main, [*common, "--set", "paddle.restitution_std=0.05", "--json"])
    assert json.loads(noisy.stdout)["random_terms"]["paddle.restitution_std"] == 0.05


def test_the_physical_twin_of_a_stiff_contact_takes_the_worlds_finer_step() -> None:
    """A contact stiffer than ideal's needs the world's finer step (1e7 at 0.02 ms: ~50 steps
    a contact); the twin with ideal's 0.1 ms step was refused (~10 steps), so `floor --twin
    physical` failed on a valid world. The built-in worlds' twins keep ideal's step."""
    from juggler.world.twins import physical_twin

    stiff = (load_world("lab1989").with_value("simulation.timestep_s", 2e-5)
             .with_value("paddle.contact_stiffness", 1e7))
    twin = physical_twin(stiff)
    assert (twin.simulation.timestep_s, twin.paddle.contact_stiffness) == (2e-5, 1e7)
    ideal_step = load_world("ideal").simulation.timestep_s
    for name in ("lab1989", "workshop"):
        assert physical_twin(load_world(name)).simulation.timestep_s == ideal_step


def test_a_twin_takes_the_pixel_noise_its_world_draws() -> None:
    """MuJoCo's renderer draws no pixel noise (``pixel_noise_std`` is the analytic
    renderer's): the twin of such a world, which renders analytically, has none either."""
    noisy = load_world("lab1989").with_value("cameras.pixel_noise_std", 0.2)
    assert noise_only_twin(noisy).cameras.pixel_noise_std == 0.2
    rendered = noisy.with_value("cameras.renderer", "mujoco")
    assert noise_only_twin(rendered).cameras.pixel_noise_std == 0.0
    assert physical_twin(rendered).cameras.renderer == "analytic"
