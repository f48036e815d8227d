"""World parameters: every imperfection of the simulated lab is a named, documented field.

A world file is TOML. It names a built-in world to start from and overrides any parameter::

    base = "lab1989"          # or "ideal", "workshop"
    [ball]
    mass_kg = 0.07
    [cameras]
    latency_s = 0.02

On the command line, ``--set SECTION.KEY=VALUE`` (:func:`apply_settings`) changes one value of
the chosen world the same way, e.g. ``--set cameras.latency_s=0.02``.

The dataclass defaults below describe the **ideal** world: the lab exactly as the robot's
simple models assume it (orthographic cameras without pose error, no drag, no spin, no
latency, no noise, nominal geometry), but for one setting: ``ideal.toml`` (version 3) sets
``paddle.restitution`` to the value at which MuJoCo's soft contact sends the unlearned
robot's hits to their aims. The ``lab1989`` file lists each way the real lab differs, with
the reason for its value.

Every field carries its unit, its meaning and its allowed range. Each section checks its
fields when it is built (``__post_init__``), so a world made in Python or with
``dataclasses.replace`` is checked like a file: bad values raise :class:`WorldParameterError`
with a one-line message naming the key, the value and what was expected; the loader raises the
same message as :class:`WorldFileError`, prefixed with the file (or ``--set``) it came from.

A world file may state ``version = N``: the revision of that world's definition, which
results carry beside :meth:`WorldParams.parameter_hash`. A file's version is its own, not its
base's; a user file that does not state one is version 1. The built-in worlds always state
theirs.
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import hashlib
import json
import math
import numbers
import re
import tomllib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from juggler import geometry
from juggler.validation import finite_vector, int_parameter

BUILTIN_WORLDS = ("ideal", "lab1989", "workshop")
DEFAULT_WORLD = "lab1989"

RESTITUTION_RANGE = (0.3, 0.95)
"""Allowed restitution of the ball on the paddle (``paddle.restitution``). It sets the
contact's damping, and the bounce a drop measures is close to it above 0.7 and livelier
below (``juggler drop --world ideal --set paddle.restitution=E --drops 5``: 0.3 gives 0.388,
0.5 gives 0.543, 0.704 gives 0.717, 0.8 gives 0.804). At the floor of 0.3 a ball dropped from
1.5 m rises 0.25 m, no juggling; above 0.95 is livelier than any ball and paddle of the
paper's kind (a platform tennis ball bounces at about 0.75-0.8)."""
WHOLE_NUMBER_TOLERANCE = 1e-9
"""How far a ratio of two times may be from a whole number and count as one: far above the
rounding error of dividing decimal times (~1e-16 relative), far below any real mismatch."""


MIN_CONTACT_STEPS = 10
"""The fewest physics steps a ball-paddle contact (about pi / sqrt(contact_stiffness) s) may
span: fewer, and the spring-damper is integrated wrongly (measured on ideal: at 5.7 steps
the restitution 0.72 came out 0.78, at 2 steps 1.48, the ball gaining energy)."""
BUMPS_MAX = 16
"""Most dents and bumps a paddle may have (``paddle.bumps``): enough for a worn face."""
BUMP_AMPLITUDE_MAX_M = 0.005
"""Largest height of a paddle bump or depth of a dent: 5 mm, a dent a hard knock leaves in a
wooden or aluminium paddle. With the narrowest width the steepest slope is then
0.005 / 0.03 exp(-1/2) = 0.10 (5.8 degrees)."""
BUMP_WIDTH_MIN_M = 0.03
"""Narrowest bump (its Gaussian width w): about the ball's radius. The ball feels the surface
as the tangent plane at the point under its centre, which is right for bumps wider than the
ball; a much narrower one the ball would bridge rather than follow."""


ENCODER_COUNTS_MIN = 1024
"""Coarsest joint encoder a world may have: 1024 counts a revolution (6 mrad, 4.7 mm at the
paddle), already coarser than any arm of the kind."""


class WorldParameterError(ValueError):
    """A world parameter is wrong; the message is one line, names the key, the value and what
    was expected."""


class WorldFileError(WorldParameterError):
    """A world file or world name is wrong; the message is one line and names the problem."""


LENS_INVERSE_TOLERANCE_PX = 0.01
"""How far, in pixels, the cameras' undistortion may miss at the image's corner for a lens to
be accepted (``CameraParams``): the binary image is sampled at pixel centres, so a hundredth
of a pixel is below what it can show; a lens that cannot be inverted misses by pixels."""


def param(
    default: Any,
    *,
    unit: str,
    doc: str,
    low: float | None = None,
    high: float | None = None,
    choices: tuple[str, ...] | None = None,
    length: int | None = None,
    rows: int | None = None,
    limit: str | None = None,
    random: bool = False,
) -> Any:
    """A dataclass field with its documentation and allowed range (inclusive bounds).

    ``length`` makes the value a vector of that many numbers, each within [low, high];
    ``rows`` a list of at most ``rows`` such vectors (``low`` and ``high`` then give one bound
    per component, e.g. the paddle's bumps ``[[x, y, amplitude, width], ...]``).
    ``limit`` states a further bound that depends on other parameters (checked by the
    section's or the world's ``__post_init__``), as ``juggler params`` shows it. ``random``
    marks the size of a random term (a noise that no learner can learn away): a world's
    noise-only twin keeps exactly these (``juggler.world.twins``).
    """
    meta = {"unit": unit, "doc": doc, "low": low, "high": high, "choices": choices,
            "length": length, "rows": rows, "limit": limit, "random": random}
    return field(default=default, metadata=meta)


def toml_spelling(value: Any) -> str:
    """``value`` as a world file writes it: ``true`` and ``false`` for booleans (Python's
    ``True`` would read as a typo in TOML), lists with their items so, the rest as ``repr``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_spelling(v) for v in value) + "]"
    return repr(value)


def _checked_value(section: str, f: dataclasses.Field, value: Any) -> Any:
    """Validate one value against a field's type and range; return the value as stored
    (floats as float, vectors as tuples of floats; ``-0.0`` as ``0.0``, so that the two,
    which simulate alike, hash alike).

    Raises :class:`WorldParameterError` ``[section]: key = value: expected ...``, with the
    value as it was given (a TOML list shows as a list).
    """
    meta = f.metadata
    unit = f" ({meta['unit']})" if meta.get("unit") not in (None, "-", "1") else ""

    def fail(expected: str) -> WorldParameterError:
        return WorldParameterError(f"[{section}]: {f.name} = {toml_spelling(value)}: "
                                   f"expected {expected}")

    def in_range(x: float) -> None:
        low, high = meta.get("low"), meta.get("high")
        if (low is not None and x < low) or (high is not None and x > high):
            raise fail(f"a value in [{low}, {high}]{unit}")

    def is_number(x: Any) -> bool:  # numpy's numbers too (a sweep's np.linspace)
        return not isinstance(x, bool | np.bool_) and isinstance(x, numbers.Real)

    if meta.get("rows"):
        n, most = meta["length"], meta["rows"]
        lows, highs = meta["low"], meta["high"]
        expected = f"a list of at most {most} lists of {n} numbers{unit}"
        if not isinstance(value, list | tuple | np.ndarray) or len(value) > most:
            raise fail(expected)
        checked = []
        for row in value:
            if (not isinstance(row, list | tuple | np.ndarray) or len(row) != n
                    or not all(is_number(x) for x in row)):
                raise fail(expected)
            if not all(math.isfinite(x) for x in row):
                raise fail("finite numbers")
            for x, low, high in zip(row, lows, highs, strict=True):
                if not low <= x <= high:
                    raise fail("each row within [" + ", ".join(f"{a}..{b}" for a, b
                                                              in zip(lows, highs, strict=True))
                               + f"]{unit}")
            checked.append(tuple(float(x) + 0.0 for x in row))
        return tuple(checked)
    if meta.get("choices"):
        if value not in meta["choices"]:
            raise fail("one of " + ", ".join(repr(c) for c in meta["choices"]))
        return value
    if meta.get("length"):
        n = meta["length"]
        if not isinstance(value, list | tuple | np.ndarray) or len(value) != n:
            raise fail(f"a list of {n} numbers{unit}")
        if not all(is_number(x) for x in value):
            raise fail("a number" + unit)
        try:
            vector = finite_vector(f.name, value, n)
        except ValueError:
            raise fail("a finite number") from None
        for x in vector:
            in_range(x)
        return tuple(float(x) + 0.0 for x in vector)
    integer = f.type in ("int", int)
    if not is_number(value):
        raise fail("an integer" if integer else "a number" + unit)
    if integer and not isinstance(value, numbers.Integral):
        raise fail("an integer")
    if not math.isfinite(value):
        raise fail("a finite number")
    in_range(value)
    return int(value) if integer else float(value) + 0.0


class _Section:
    """Base of the parameter sections: every field is checked (and normalised) when built."""

    SECTION = ""
    """The section's name in a world file, ``[SECTION]``."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            # Frozen dataclass: normalise in place while it is being built.
            object.__setattr__(self, f.name,
                               _checked_value(self.SECTION, f, getattr(self, f.name)))


@dataclass(frozen=True)
class SimulationParams(_Section):
    SECTION = 'simulation'

    timestep_s: float = param(0.0001, unit="s", low=1e-5, high=0.002,
                              doc="fine MuJoCo physics step, of every contact (and of every tick "
                                  "when step_mode = 'fixed'); a ball contact must span >= ~10 "
                                  "steps")
    control_period_s: float = param(0.001, unit="s", low=1e-4, high=0.01,
                                    doc="joint servo tick; a whole number of physics steps",
                                    limit="a whole multiple of simulation.timestep_s")
    step_mode: str = param("adaptive", unit="-", choices=("adaptive", "fixed"),
                           doc="'adaptive': timestep_s only near ball-paddle contact, one "
                               "flight_integrator step per control tick in free flight (the "
                               "fixed step for servos too stiff for that: arm.servo_kp/kv "
                               "with a mode faster than 1 / control_period_s); "
                               "'fixed': timestep_s (implicitfast) throughout")
    flight_integrator: str = param("rk4", unit="-", choices=("rk4", "implicitfast", "euler"),
                                   doc="MuJoCo integrator of the adaptive step's free-flight "
                                       "ticks (contacts always use implicitfast at timestep_s)")

    def __post_init__(self) -> None:
        super().__post_init__()
        ratio = self.control_period_s / self.timestep_s
        if abs(ratio - round(ratio)) > WHOLE_NUMBER_TOLERANCE or round(ratio) < 1:
            raise WorldParameterError(
                f"[simulation] control_period_s = {self.control_period_s!r}: "
                f"expected a whole multiple of timestep_s = {self.timestep_s!r}")


@dataclass(frozen=True)
class BallParams(_Section):
    SECTION = 'ball'

    diameter_m: float = param(geometry.BALL_DIAMETER_M, unit="m", low=0.02, high=0.2,
                              doc="platform tennis ball diameter")
    mass_kg: float = param(0.01, unit="kg", low=0.001, high=1.0,
                           doc="ball mass; a real platform tennis ball is ~0.07 kg, the ideal "
                               "world's is light so that the paddle acts as the infinitely "
                               "heavy bat the robot's restitution model assumes")
    drag_coefficient: float = param(0.0, unit="1", low=0.0, high=2.0,
                                    doc="quadratic drag Cd: F = 1/2 rho Cd A v^2 (0 = no drag)")
    magnus_coefficient: float = param(0.0, unit="1", low=0.0, high=2.0,
                                      doc="MuJoCo fluid Magnus lift coefficient (0 = none)")


@dataclass(frozen=True)
class PaddleParams(_Section):
    SECTION = 'paddle'

    size_m: float = param(geometry.PADDLE_SIZE_M, unit="m", low=0.1, high=1.0,
                          doc="side of the square paddle")
    thickness_m: float = param(0.03, unit="m", low=0.005, high=0.1, doc="paddle thickness")
    mass_kg: float = param(1.2, unit="kg", low=0.1, high=20.0, doc="paddle mass")
    restitution: float = param(geometry.RESTITUTION, unit="1", low=RESTITUTION_RANGE[0],
                               high=RESTITUTION_RANGE[1],
                               doc="restitution of the ball on the paddle, as the contact's "
                                   "setting: a drop measures about this above 0.7 and a "
                                   "livelier bounce below (0.3 bounces at 0.39, 0.5 at 0.54)")
    restitution_std: float = param(0.0, unit="1", low=0.0, high=0.1, random=True,
                                   doc="per-impact standard deviation of the restitution")
    surface_tilt_std_rad: float = param(
        0.0, unit="rad", low=0.0, high=0.1, random=True,
        doc="per-impact random tilt of the contact normal (paddle and ball irregularity)")
    friction: float = param(0.0, unit="1", low=0.0, high=2.0,
                            doc="ball-paddle sliding friction; > 0 makes oblique hits spin the "
                                "ball (0 = frictionless)")
    contact_stiffness: float = param(3e5, unit="1/s^2", low=5e4, high=1e7,
                                     doc="contact spring stiffness per unit mass (solref -k); "
                                         "a contact lasts about pi / sqrt(k) s",
                                     limit=f"its contact, pi / sqrt(k), at least "
                                           f"{MIN_CONTACT_STEPS} simulation.timestep_s")
    surface_curvature_per_m: tuple[float, float] = param(
        (0.0, 0.0), unit="1/m", low=-2.0, high=2.0, length=2,
        doc="curvature of the paddle surface along x and along y (height c x^2 / 2): > 0 is "
            "concave (edges high), < 0 convex, 0 flat; the local normal tilts by atan(c x)")
    restitution_edge_loss: float = param(
        0.0, unit="1", low=0.0, high=0.5,
        doc="drop of the restitution at the middle of a paddle edge (half the side from the "
            "centre), growing with the squared distance from the centre mount",
        limit=f"at most (paddle.restitution - {RESTITUTION_RANGE[0]}) / 2")
    restitution_speed_slope_s_per_m: float = param(
        0.0, unit="s/m", low=0.0, high=0.05,
        doc="fall of the restitution with normal impact speed (tennis balls, Cross 1999): "
            "e = restitution - slope (|v_n| - restitution_reference_speed_mps), clipped to "
            f"[{RESTITUTION_RANGE[0]}, {RESTITUTION_RANGE[1]}]; |v_n| relative to the paddle "
            "(0 = the same e at every speed)")
    restitution_reference_speed_mps: float = param(
        5.4, unit="m/s", low=0.5, high=10.0,
        doc="normal impact speed at which the restitution is paddle.restitution: 5.4 m/s, "
            "the 1.5 m drop's, so that the drop test measures restitution itself")
    bumps: tuple[tuple[float, float, float, float], ...] = param(
        (), unit="m", rows=BUMPS_MAX, length=4,
        low=(-0.5, -0.5, -BUMP_AMPLITUDE_MAX_M, BUMP_WIDTH_MIN_M),
        high=(0.5, 0.5, BUMP_AMPLITUDE_MAX_M, 0.2),
        doc="dents (< 0) and bumps (> 0) of the paddle face, [[x, y, amplitude, width], ...] "
            "in paddle coordinates: height sum a exp(-|p - c|^2 / (2 w^2)) on top of the "
            "curvature's; the contact normal follows the surface gradient")

    def __post_init__(self) -> None:
        super().__post_init__()
        # A corner is sqrt(2) half-sides out: the loss there is twice the edge's. It must
        # still bounce within the allowed range of a restitution.
        low = RESTITUTION_RANGE[0]
        if self.restitution - 2.0 * self.restitution_edge_loss < low:
            raise WorldParameterError(
                f"[paddle] restitution_edge_loss = {self.restitution_edge_loss!r} with "
                f"restitution = {self.restitution!r}: expected at most (restitution - {low}) "
                f"/ 2 = {(self.restitution - low) / 2:.3g}, so that the corners still bounce "
                "(lower restitution_edge_loss or raise restitution)")


@dataclass(frozen=True)
class ArmParams(_Section):
    SECTION = 'arm'

    link_length_m: float = param(geometry.LINK_LENGTH_M, unit="m", low=0.6, high=0.9,
                                 doc="distance from the joint-3 axis to the paddle centre")
    link_mass_kg: float = param(6.0, unit="kg", low=0.1, high=50.0,
                                doc="mass of the link from joint 3 to the paddle")
    joint_zero_offset_rad: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), unit="rad", low=-0.2, high=0.2, length=3,
        doc="true joint angle minus encoder reading, joints 1-3 (uncalibrated zeros)")
    armature_kgm2: tuple[float, float, float] = param(
        (0.5, 0.02, 2.0), unit="kg m^2", low=0.0, high=10.0, length=3,
        doc="rotor inertia of each direct-drive motor, joints 1-3")
    friction_loss_nm: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), unit="N m", low=0.0, high=50.0, length=3,
        doc="dry friction of each joint")
    torque_limit_nm: tuple[float, float, float] = param(
        (300.0, 60.0, 250.0), unit="N m", low=1.0, high=5000.0, length=3,
        doc="motor torque limit of each joint")
    servo_kp_nm_per_rad: tuple[float, float, float] = param(
        (3000.0, 400.0, 3000.0), unit="N m/rad", low=0.0, high=1e6, length=3,
        doc="servo position gain of each joint")
    servo_kv_nms_per_rad: tuple[float, float, float] = param(
        (150.0, 8.0, 200.0), unit="N m s/rad", low=0.0, high=1e5, length=3,
        doc="servo velocity gain of each joint")
    encoder_counts_per_rev: int = param(
        0, unit="counts/rev", low=0, high=2**24,
        doc="joint encoder resolution (what RobotPort.read_encoders returns; the paper's "
            "controller plans from vision and never reads them, and the servos close on the "
            "drives' own feedback, so it changes nothing for the built-in robot): each angle "
            "the robot reads is a whole number of "
            "2 pi / counts (rounded); direct drive has no gearbox, so no gear backlash, but "
            "also none to multiply the motor encoder's counts. 0 = exact readings",
        limit=f"0 (exact) or at least {ENCODER_COUNTS_MIN}")
    zero_offset_warmup_rad: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), unit="rad", low=-0.05, high=0.05, length=3,
        doc="drift of the joint zero offsets over a session as the motors and drives warm: "
            "run r of a session has joint_zero_offset_rad + warmup (1 - exp(-r / "
            "zero_offset_warmup_runs)), r the last element of the run seed's spawn key")
    zero_offset_warmup_runs: float = param(
        10.0, unit="runs", low=1.0, high=1000.0,
        doc="time constant of the zero offsets' warm-up, in runs of a session")

    def __post_init__(self) -> None:
        super().__post_init__()
        counts = self.encoder_counts_per_rev
        if 0 < counts < ENCODER_COUNTS_MIN:
            raise WorldParameterError(
                f"[arm] encoder_counts_per_rev = {counts!r}: expected 0 (exact) or at least "
                f"{ENCODER_COUNTS_MIN}")


@dataclass(frozen=True)
class ReleaseParams(_Section):
    SECTION = 'release'

    height_m: float = param(geometry.RELEASE_HEIGHT_M, unit="m", low=0.2, high=3.0,
                            doc="height of the ball centre above the paddle at release",
                            limit="more than the ball radius, ball.diameter_m / 2")
    position_m: tuple[float, float] = param(
        (0.0, 0.0), unit="m", low=-0.2, high=0.2, length=2,
        doc="where the solenoid holds the ball over the paddle: (x, y) in paddle coordinates",
        limit="over the paddle: |x| and |y| below paddle.size_m / 2")
    position_std_m: float = param(0.0, unit="m", low=0.0, high=0.1, random=True,
                                  doc="horizontal release jitter of the solenoid (per axis)")
    velocity_std_mps: float = param(0.0, unit="m/s", low=0.0, high=1.0, random=True,
                                    doc="release velocity jitter (per axis)")


@dataclass(frozen=True)
class AirParams(_Section):
    SECTION = 'air'

    density_kgpm3: float = param(0.0, unit="kg/m^3", low=0.0, high=2.0,
                                 doc="air density (0 = vacuum)")
    viscosity_pas: float = param(0.0, unit="Pa s", low=0.0, high=1e-3, doc="air viscosity")


@dataclass(frozen=True)
class CameraParams(_Section):
    SECTION = 'cameras'

    projection: str = param("orthographic", unit="-", choices=("orthographic", "perspective"),
                            doc="true image formation (the robot always assumes orthographic)")
    renderer: str = param("analytic", unit="-", choices=("analytic", "mujoco"),
                          doc="how frames are made: analytic rasterizer or MuJoCo's OpenGL "
                              "(which draws no pixel noise)")
    distance_m: float = param(geometry.CAMERA_DISTANCE_M, unit="m", low=1.0, high=20.0,
                              doc="distance of each camera from the paddle centre")
    height_m: float = param(geometry.CAMERA_HEIGHT_M, unit="m", low=-1.0, high=3.0,
                            doc="height of the optical axis above the paddle")
    resolution_px: int = param(geometry.CAMERA_RESOLUTION_PX, unit="px", low=32, high=2048,
                               doc="image side (square images; the robot reads it off "
                                   "the images)")
    field_of_view_m: float = param(geometry.CAMERA_FIELD_OF_VIEW_M, unit="m", low=0.5, high=10.0,
                                   doc="vertical extent of the view at the paddle centre "
                                       "(the robot's vision assumes the nominal 2.2 m: another "
                                       "value is a calibration error it does not know of)")
    frame_rate_hz: float = param(geometry.CAMERA_FRAME_RATE_HZ, unit="Hz", low=1.0,
                                 high=1000.0, doc="frame rate",
                                 limit="at most 1 / simulation.control_period_s (an exposure "
                                       "is taken on a control tick)")
    latency_s: float = param(0.0, unit="s", low=0.0, high=0.2,
                             doc="delay from exposure to delivery of a frame")
    timestamp_offset_s: float = param(0.0, unit="s", low=-0.1, high=0.1,
                                      doc="error of the frame timestamp (stamp - exposure)")
    pixel_noise_std: float = param(0.0, unit="1", low=0.0, high=1.0, random=True,
                                   doc="sensor noise added to pixel brightness before threshold, "
                                       "over a box 3 px beyond the ball's image (edge pixels "
                                       "flip; the background stays black); analytic renderer "
                                       "only")
    pose_error_x_camera: tuple[float, ...] = param(
        (0.0,) * 6, unit="m, rad", low=-0.5, high=0.5, length=6,
        doc="camera viewing along -y: position error (x, y, z) then rotation (roll, pitch, yaw)")
    pose_error_y_camera: tuple[float, ...] = param(
        (0.0,) * 6, unit="m, rad", low=-0.5, high=0.5, length=6,
        doc="camera viewing along -x: position error (x, y, z) then rotation (roll, pitch, yaw)")
    radial_distortion: tuple[float, float] = param(
        (0.0, 0.0), unit="1", low=-1.0, high=1.0, length=2,
        doc="radial lens distortion (k1, k2) of both true cameras: an image point at "
            "normalized coordinates x (from the principal point, in focal lengths) is seen at "
            "x (1 + k1 r^2 + k2 r^4), r = |x|; the robot's model has none",
        limit="(0, 0) with cameras.renderer = 'mujoco'; a lens whose image the cameras can "
              "invert out to the image's corner (with distance_m and field_of_view_m)")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.renderer == "mujoco" and any(self.radial_distortion):
            raise WorldParameterError(
                f"[cameras] radial_distortion = {list(self.radial_distortion)!r}: expected "
                "[0, 0] with renderer = 'mujoco' (OpenGL renders a perfect lens)")
        if any(self.radial_distortion):
            self._check_lens_invertible()

    def _check_lens_invertible(self) -> None:
        """The rasterizer inverts the distortion at every pixel by fixed-point iteration
        (``juggler.world.camera.undistort``); refuse a lens for which that fails within the
        image: the radial map r (1 + k1 r^2 + k2 r^4) must rise all the way to the corner's
        ray, and the iteration must reach it there to LENS_INVERSE_TOLERANCE_PX. The same k
        at another distance or field of view can fail: (1, 1) inverts at 5 m and 2.2 m (to
        ~1e-5 px), and at 1 m came out ~880 px wrong."""
        from juggler.world.camera import distort, undistort  # camera imports this module

        k1, k2 = self.radial_distortion
        corner = math.sqrt(2.0) * 0.5 * self.field_of_view_m / self.distance_m  # focal lengths
        x = y = np.array([corner / math.sqrt(2.0)])
        with np.errstate(all="ignore"):
            ux, uy = undistort(x, y, k1, k2)
            back = distort(ux, uy, k1, k2)
            r_ray = float(np.hypot(ux, uy)[0])
            radii = np.linspace(0.0, r_ray, 200) if math.isfinite(r_ray) else np.zeros(1)
            slope = 1.0 + 3.0 * k1 * radii**2 + 5.0 * k2 * radii**4
        focal_px = 0.5 * self.resolution_px * self.distance_m / (0.5 * self.field_of_view_m)
        error_px = float(np.hypot(back[0] - x, back[1] - y)[0]) * focal_px
        if not (math.isfinite(error_px) and error_px < LENS_INVERSE_TOLERANCE_PX
                and np.all(slope > 0.0)):
            raise WorldParameterError(
                f"[cameras] radial_distortion = {list(self.radial_distortion)!r}: the image "
                f"cannot be undistorted out to its corner ({corner:.3g} focal lengths from "
                f"the centre, with distance_m = {self.distance_m:g} and field_of_view_m = "
                f"{self.field_of_view_m:g}): expected smaller |k1|, |k2|")


@dataclass(frozen=True)
class WorldParams:
    """A whole world: its name, the revision of its definition and every section.

    Built from the sections' checked values; checks that span sections are made here.
    """

    name: str = "ideal"
    version: int = 1
    simulation: SimulationParams = field(default_factory=SimulationParams)
    ball: BallParams = field(default_factory=BallParams)
    paddle: PaddleParams = field(default_factory=PaddleParams)
    arm: ArmParams = field(default_factory=ArmParams)
    release: ReleaseParams = field(default_factory=ReleaseParams)
    air: AirParams = field(default_factory=AirParams)
    cameras: CameraParams = field(default_factory=CameraParams)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise WorldParameterError(f"name = {self.name!r}: expected a string")
        try:
            int_parameter("version", self.version, minimum=1)
        except ValueError as exc:
            raise WorldParameterError(str(exc)) from None
        if self.release.height_m <= self.ball_radius_m:
            raise WorldParameterError(
                f"[release] height_m = {self.release.height_m!r}: expected more than the "
                f"ball radius {self.ball_radius_m} m")
        steps = math.pi / math.sqrt(self.paddle.contact_stiffness) / self.simulation.timestep_s
        if steps < MIN_CONTACT_STEPS:
            # Fewer steps than that and the contact's damping is integrated wrongly: measured,
            # 1e7 1/s^2 at 0.5 ms (2 steps) threw the ball up with e = 1.48.
            raise WorldParameterError(
                f"[paddle] contact_stiffness = {self.paddle.contact_stiffness!r}: its contact "
                f"(pi / sqrt(k) = {1000 * math.pi / math.sqrt(self.paddle.contact_stiffness):.2g}"
                f" ms) spans {steps:.1f} physics steps of simulation.timestep_s = "
                f"{self.simulation.timestep_s!r}; expected at least {MIN_CONTACT_STEPS}: lower "
                f"the stiffness or the step")
        if self.cameras.frame_rate_hz * self.simulation.control_period_s > 1.0 + 1e-9:
            raise WorldParameterError(
                f"[cameras] frame_rate_hz = {self.cameras.frame_rate_hz!r}: expected at most "
                f"1 / simulation.control_period_s = {1.0 / self.simulation.control_period_s:g} "
                "Hz (an exposure is taken on a control tick; faster, the frames fall ever "
                "further behind)")
        half = 0.5 * self.paddle.size_m
        if any(abs(v) >= half for v in self.release.position_m):
            # Beside the paddle the ball falls past it: no drop test, no run can start.
            raise WorldParameterError(
                f"[release] position_m = {list(self.release.position_m)!r}: expected a point "
                f"over the paddle, |x| and |y| below paddle.size_m / 2 = {half:g} m")

    @property
    def ball_radius_m(self) -> float:
        return 0.5 * self.ball.diameter_m

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def value(self, key: str) -> Any:
        """The parameter ``"section.key"`` (as ``juggler params`` lists it)."""
        section, name = _parameter_key(key)
        return getattr(getattr(self, section), name)

    def with_value(self, key: str, value: Any, *, name: str | None = None) -> WorldParams:
        """A copy with parameter ``"section.key"`` set to ``value`` (checked), and renamed."""
        section, field_name = _parameter_key(key)
        changed = dataclasses.replace(getattr(self, section), **{field_name: value})
        return dataclasses.replace(self, name=self.name if name is None else name,
                                   **{section: changed})

    def parameter_hash(self) -> str:
        """SHA-256 (hex) of every parameter but ``name`` and ``version``, as canonical JSON
        (keys sorted, no spaces, floats by their shortest round-trip repr): two worlds hash
        alike exactly when they simulate alike, whatever they are called."""
        values = {k: v for k, v in self.to_dict().items() if k not in ("name", "version")}
        text = json.dumps(values, sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


SECTIONS: dict[str, type] = {
    f.name: f.default_factory  # type: ignore[misc]
    for f in dataclasses.fields(WorldParams)
    if f.name not in ("name", "version")
}


@contextlib.contextmanager
def _from_source(source: str) -> Iterator[None]:
    """Report a parameter's own check as coming from ``source`` (a file or ``--set``)."""
    try:
        yield
    except WorldFileError:
        raise
    except WorldParameterError as exc:
        raise WorldFileError(f"{source}: {exc}") from None


def _did_you_mean(word: str, choices: Sequence[str]) -> str:
    """``"; did you mean 'x'?"`` for the choice closest to a misspelled ``word``, or ``""``."""
    close = difflib.get_close_matches(word, list(choices), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def _parameter_key(key: Any) -> tuple[str, str]:
    """``"section.key"`` split in two, or a :class:`WorldFileError` naming what is wrong (not
    a string of two names, an unknown section, an unknown key)."""
    parts = key.split(".") if isinstance(key, str) else []
    if len(parts) != 2:
        raise WorldFileError(f"parameter {key!r}: expected 'section.key', e.g. 'ball.mass_kg'")
    section, name = parts
    source = f"parameter {key!r}"
    if section not in SECTIONS:
        raise _unknown_section(section, source, top_level=False)
    if name not in {f.name for f in dataclasses.fields(SECTIONS[section])}:
        raise _unknown_key(section, name, source)
    return section, name


def _unknown_section(section: str, source: str, *, top_level: bool) -> WorldFileError:
    """The error of a section (or, in a file, a top-level key) that does not exist."""
    if top_level:
        known = ("base", "name", "version", *SECTIONS)
        return WorldFileError(
            f"{source}: unknown key {section!r}: expected 'base', 'name', 'version' or "
            f"a section ({', '.join(SECTIONS)}){_did_you_mean(section, known)}")
    return WorldFileError(f"{source}: unknown section {section!r}: expected one of "
                          f"{', '.join(SECTIONS)}{_did_you_mean(section, tuple(SECTIONS))}")


def _unknown_key(section: str, key: str, source: str) -> WorldFileError:
    """The error of a key that section ``section`` does not have: suggests the closest key of
    the section, or else the section that has exactly this key."""
    fields = [f.name for f in dataclasses.fields(SECTIONS[section])]
    hint = _did_you_mean(key, fields)
    if not hint:
        elsewhere = [other for other, cls in SECTIONS.items()
                     if key in {f.name for f in dataclasses.fields(cls)}]
        if elsewhere:
            hint = f"; did you mean [{elsewhere[0]}] {key}?"
    return WorldFileError(f"{source}: [{section}] unknown key {key!r}: expected one of "
                          f"{', '.join(fields)}{hint}")


def _apply(params: WorldParams, data: dict[str, Any], source: str) -> WorldParams:
    """:func:`apply_overrides` without the ``source`` prefix on the values' own checks."""
    changes: dict[str, Any] = {}
    for section, table in data.items():
        if section in ("base", "name", "version"):
            continue
        if section not in SECTIONS:
            raise _unknown_section(section, source, top_level=True)
        if not isinstance(table, dict):
            raise WorldFileError(
                f"{source}: {section} = {table!r}: expected a [{section}] table")
        fields = [f.name for f in dataclasses.fields(SECTIONS[section])]
        for key in table:
            if key not in fields:
                raise _unknown_key(section, key, source)
        changes[section] = dataclasses.replace(getattr(params, section), **table)
    return dataclasses.replace(params, name=data.get("name", params.name),
                               version=data.get("version", params.version), **changes)


def apply_overrides(params: WorldParams, data: dict[str, Any], source: str) -> WorldParams:
    """Return ``params`` with the sections of a parsed TOML table applied on top.

    The table's structure (sections, keys) is checked here; its values by the sections
    themselves as they are rebuilt, their messages prefixed with ``source``.
    """
    with _from_source(source):
        return _apply(params, data, source)


def apply_settings(params: WorldParams, settings: Sequence[str]) -> WorldParams:
    """Return ``params`` with command-line settings ``SECTION.KEY=VALUE`` applied together.

    The value is read as TOML (``0.07``, ``[0, -0.02, -0.03]``, ``"perspective"``); a bare
    word that is not TOML is taken as a string, so ``cameras.projection=orthographic`` works.
    Each setting's key and value are checked like a line of a world file; the rules that tie
    parameters together (``simulation.control_period_s`` a whole multiple of
    ``simulation.timestep_s``, ...) once all are applied, so their order does not matter.
    The world's name gains the settings, sorted by key, each as ``section.key=value`` with
    the spaces around the key and the value removed, so that every report and JSON output
    says which world was really run, and the same settings always give the same name.
    """
    if isinstance(settings, str):  # iterated, it would be one setting per character
        raise TypeError(f"settings must be a list of 'SECTION.KEY=VALUE' strings, not one "
                        f"string: give [{settings!r}]")
    seen: set[str] = set()
    given: list[tuple[str, str, str, str]] = []  # (section, key, canonical text, setting)
    data: dict[str, dict[str, Any]] = {}
    for setting in settings:
        if not isinstance(setting, str) or not setting.isprintable():
            raise WorldFileError(f"--set {setting!r}: expected SECTION.KEY=VALUE on one line")
        source = f"--set {setting}"
        key, equals, text = setting.partition("=")
        section, dot, name = key.strip().partition(".")
        section, name, text = section.strip(), name.strip(), text.strip()
        if not equals or not dot or not section or not name:
            raise WorldFileError(f"{source}: expected SECTION.KEY=VALUE, e.g. ball.mass_kg=0.07")
        # A key set twice would silently keep the last value: say which one is meant.
        if f"{section}.{name}" in seen:
            raise WorldFileError(f"--set {section}.{name} given twice")
        seen.add(f"{section}.{name}")
        if section not in SECTIONS:
            raise _unknown_section(section, source, top_level=False)
        fields = {f.name: f for f in dataclasses.fields(SECTIONS[section])}
        if name not in fields:
            raise _unknown_key(section, name, source)
        try:
            parsed = tomllib.loads(f"value = {text}")
        except tomllib.TOMLDecodeError:
            parsed = {"value": text}
        if set(parsed) != {"value"}:
            raise WorldFileError(f"{source}: expected a single value after '='")
        value = parsed["value"]
        if "#" in text and not (isinstance(value, str) and "#" in value):
            # TOML read a comment, which the world's name would keep as written.
            raise WorldFileError(f"{source}: a --set value takes no comment (#)")
        with _from_source(source):
            _checked_value(section, fields[name], value)  # this value on its own
        data.setdefault(section, {})[name] = value
        given.append((section, name, f"{section}.{name}={text}", setting))
    if not settings:
        return params
    try:
        params = _apply(params, data, "--set")
    except WorldFileError:
        raise
    except WorldParameterError as exc:
        # A rule tying values together: name the settings of the parameters it names (in the
        # section it reports), else all of them.
        message = str(exc)
        reported = re.match(r"\[(\w+)\]", message)
        blamed = [setting for section, name, _, setting in given
                  if reported and section == reported.group(1)
                  and re.search(rf"\b{re.escape(name)}\b", message)]
        source = " ".join(f"--set {setting}" for setting in (blamed or
                                                              [g[3] for g in given]))
        raise WorldFileError(f"{source}: {message}") from None
    canonical = [text for _, _, text, _ in sorted(given, key=lambda g: (g[0], g[1]))]
    return dataclasses.replace(params, name=f"{params.name} ({', '.join(canonical)})")


def _user_name_problem(name: Any) -> str | None:
    """Why a user world file may not be called ``name``, or None (a name that is not a string
    is left to :class:`WorldParams`' own check)."""
    if not isinstance(name, str):
        return None
    if not name.strip():
        return "expected a non-empty name"
    if not name.isprintable():
        return "expected a name of printable characters on one line"
    claimed = name.strip().casefold()
    for builtin in BUILTIN_WORLDS:
        if claimed == builtin or claimed.startswith(f"{builtin} ("):
            return (f"is the name of the built-in world {builtin!r}: choose another name for your "
                    "world (or leave name out to use the file's name)")
    return None


def _builtin_text(name: str) -> str:
    return resources.files("juggler.world").joinpath("worlds", f"{name}.toml").read_text()


def _parse(text: str, source: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise WorldFileError(f"{source}: not valid TOML: {exc}") from None


def world_argument(world: WorldParams | str | Path) -> WorldParams:
    """The world an experiment's function was given: a :class:`WorldParams` as it is, a
    built-in name or a world file loaded (:func:`load_world`, as the command line and
    ``gymnasium.make`` take them); anything else refused by name, not by an AttributeError
    from inside the run."""
    if isinstance(world, WorldParams):
        return world
    if isinstance(world, str | Path):
        return load_world(world)
    raise TypeError(f"The world must be a WorldParams, a built-in world's name or a world "
                    f"file's path. Got {world!r} ({type(world).__name__}) instead.")


def load_world(spec: str | Path) -> WorldParams:
    """Load a built-in world by name (``"ideal"``, ``"lab1989"``, ``"workshop"``) or a TOML
    world file.

    A file may say ``base = "<built-in name>"`` to start from that world (default: ideal).
    """
    spec_str = str(spec)
    if not spec_str.strip():
        raise WorldFileError(f"world {spec_str!r}: empty: expected one of "
                             f"{', '.join(BUILTIN_WORLDS)} or a path to a .toml world file")
    if spec_str in BUILTIN_WORLDS:
        data = _parse(_builtin_text(spec_str), f"{spec_str}.toml")
        data.setdefault("name", spec_str)
        # A built-in world may build on an earlier one (workshop on lab1989), never on itself.
        base = data.get("base", "ideal")
        earlier = BUILTIN_WORLDS[:BUILTIN_WORLDS.index(spec_str)]
        if base != "ideal" and base not in earlier:
            raise WorldFileError(f"built-in world {spec_str!r}: base = {base!r}: expected "
                                 f"'ideal' or an earlier built-in world")
        start = WorldParams() if base == "ideal" else load_world(base)
        return apply_overrides(start, data, f"built-in world {spec_str!r}")
    path = Path(spec_str)
    if path.suffix != ".toml" and not path.exists():
        raise WorldFileError(
            f"unknown world {spec_str!r}: expected one of {', '.join(BUILTIN_WORLDS)} "
            "or a path to a .toml world file")
    if path.is_dir():
        raise WorldFileError(f"{spec_str}: is a folder, expected a .toml world file")
    if not path.is_file():
        raise WorldFileError(f"{spec_str}: world file not found")
    try:
        # utf-8-sig: a byte-order mark, which some editors write first, is not TOML.
        text = path.read_bytes().decode("utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise WorldFileError(f"{spec_str}: cannot read world file: {exc}") from None
    data = _parse(text, spec_str)
    if not data:
        raise WorldFileError(
            f"{spec_str}: the world file has no settings: expected the world to start from "
            'and the changes, e.g. base = "lab1989" and [cameras] latency_s = 0.03')
    if "name" in data and (problem := _user_name_problem(data["name"])):
        raise WorldFileError(f"{spec_str}: name = {data['name']!r}: {problem}")
    base = data.get("base", "ideal")
    if base not in BUILTIN_WORLDS:
        raise WorldFileError(
            f"{spec_str}: base = {base!r}: expected one of {', '.join(BUILTIN_WORLDS)}")
    params = load_world(base)
    # Named after the file; a file named like a built-in world (a copy of lab1989.toml being
    # edited) keeps its suffix, so that no output takes it for the built-in world.
    data.setdefault("name", path.name if path.stem.casefold() in BUILTIN_WORLDS else path.stem)
    data.setdefault("version", 1)  # the file's own revision, not its base's
    return apply_overrides(params, data, spec_str)


def describe_parameters() -> list[dict[str, Any]]:
    """Every world parameter with its section, unit, default (ideal's, but where
    ``ideal.toml`` sets another), range (per component
    for a list of rows: ``rows`` is then the most rows allowed, else None), the limit it has
    from other parameters (or None) and meaning."""
    rows = []
    for section, cls in SECTIONS.items():
        for f in dataclasses.fields(cls):
            m = f.metadata
            rows.append({
                "key": f"{section}.{f.name}", "unit": m["unit"], "default": f.default,
                "low": m["low"], "high": m["high"], "choices": m["choices"],
                "rows": m["rows"], "limit": m["limit"], "random": m["random"],
                "doc": m["doc"],
            })
    return rows
