"""The MuJoCo model of the lab (MJCF), built from the world parameters.

Kinematic tree (paddle coordinates, see ``juggler.geometry``)::

    base  at (0, -L3_nominal, 0)   joint1: hinge about z   (base yaw, held still by its servo)
     link                          joint3: hinge about x   (pitch; the axis lies in the plane
      |                                                     of the paddle surface)
      paddle at (0, L3_true, 0)    joint2: hinge about y   (roll about the link)
        box geom, top surface at the paddle body's origin
    ball   free body, hollow sphere (shell inertia), quadratic drag and Magnus lift

Only the ball and the paddle collide, through one explicit contact pair (a pair replaces
MuJoCo's automatic contact and its element-wise mixing of the two geoms' settings) whose
negative ``solref`` (-stiffness, -damping) sets the coefficient of restitution nearly
independently of impact speed: the penetration behaves as a unit-mass damped spring, so
damping = 2 zeta sqrt(k), zeta = -ln e / sqrt(pi^2 + ln^2 e). Measured with mujoco 4.0: e is
flat within about +-1 % over 1-6 m/s when one contact spans at least ~10 physics steps
(pi / sqrt(k) >= 10 dt); with fewer it drifts up with speed; below k ~ 1e5 a fast ball can
tunnel through the paddle (``paddle.contact_stiffness`` still allows down to 5e4, lab1989
has 1e5: a softer world is the user's to check, and the referee counts each tunnelling as a
fault); the positive solref form (time constant, damping ratio) with a
small time constant blew up (e of 5-45).

Each joint has a position, a velocity and a motor actuator: together the joint servo
``tau = kp (q_ref - q) + kv (qd_ref - qd) + tau_ff``, clamped by the joint's
``actuatorfrcrange`` to the motor's torque limit.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

from juggler import geometry
from juggler.world.camera import TrueCamera
from juggler.world.params import WorldParams

FRICTION_SOLREF = "-0 -450"
"""Friction-row reference of the ball-paddle pair, (-stiffness, -damping) = no spring, damping
450 1/s. Measured with mujoco 4.0 on this model: with the default friction reference an
oblique bounce transfers only ~40 % of the rigid-body tangential impulse (the friction rows
relax too slowly for a contact of ~6 ms); damping 400-500 comes close to the rigid-body
result; 10000 was unstable."""


def restitution_damping(restitution: float, stiffness: float) -> float:
    """Contact damping b for a unit-mass spring of stiffness k to rebound with restitution e.

    b = 2 zeta sqrt(k),  zeta = -ln(e) / sqrt(pi^2 + ln(e)^2)
    """
    log_e = math.log(restitution)
    zeta = -log_e / math.sqrt(math.pi**2 + log_e**2)
    return 2.0 * zeta * math.sqrt(stiffness)


def _fmt(*values: float) -> str:
    return " ".join(f"{v:.9g}" for v in values)


def build_mjcf(params: WorldParams, cameras: list[TrueCamera]) -> str:
    """MJCF text of the lab described by ``params``, with the given true cameras."""
    p = params
    r = p.ball_radius_m
    half = 0.5 * p.paddle.size_m
    t = p.paddle.thickness_m
    arm = p.arm
    # Blunt drag in MuJoCo's ellipsoid model is rho C A v^2, so C = Cd / 2.
    blunt = 0.5 * p.ball.drag_coefficient
    # Spin decays in air at MuJoCo's default angular-drag coefficient (its fluidcoef default
    # is "0.5 0.25 1.5 1 1"); a world without drag has none.
    angular = 1.5 if p.ball.drag_coefficient > 0.0 else 0.0
    coefs = _fmt(blunt, 0.0, angular, 0.0, p.ball.magnus_coefficient)
    fluid = f'fluidshape="ellipsoid" fluidcoef="{coefs}"'
    # Arm geoms get zero fluid coefficients, so that only the ball feels the air.
    no_fluid = 'fluidshape="ellipsoid" fluidcoef="0 0 0 0 0"'
    damping = restitution_damping(p.paddle.restitution, p.paddle.contact_stiffness)
    if p.paddle.friction > 0.0:
        mu = p.paddle.friction
        # Sliding friction both ways along the face; torsional and rolling at MuJoCo's defaults
        # (0.005, 1e-4): condim 3 uses only the sliding ones.
        contact_friction = (
            f'condim="3" friction="{_fmt(mu, mu, 0.005, 1e-4, 1e-4)}" '
            f'solreffriction="{FRICTION_SOLREF}"')
    else:
        contact_friction = 'condim="1"'

    def joint(name: str, axis: str, i: int) -> str:
        lim = arm.torque_limit_nm[i]
        return (f'<joint name="{name}" type="hinge" axis="{axis}" '
                f'armature="{arm.armature_kgm2[i]:.9g}" '
                f'frictionloss="{arm.friction_loss_nm[i]:.9g}" '
                f'actuatorfrclimited="true" actuatorfrcrange="{_fmt(-lim, lim)}"/>')

    actuators = []
    for kind in ("position", "velocity", "motor"):
        for i, name in enumerate(("joint1", "joint2", "joint3")):
            if kind == "position":
                actuators.append(f'<position name="{name}_kp" joint="{name}" '
                                 f'kp="{arm.servo_kp_nm_per_rad[i]:.9g}"/>')
            elif kind == "velocity":
                actuators.append(f'<velocity name="{name}_kv" joint="{name}" '
                                 f'kv="{arm.servo_kv_nms_per_rad[i]:.9g}"/>')
            else:
                actuators.append(f'<motor name="{name}_ff" joint="{name}" gear="1"/>')

    camera_xml = []
    for cam in cameras:
        attrs = " ".join(f'{k}="{v}"' for k, v in cam.mjcf_attributes().items())
        camera_xml.append(f'<camera name="camera_{cam.name}" mode="fixed" {attrs}/>')

    link_length = arm.link_length_m
    return f"""<mujoco model={quoteattr("juggler-" + p.name)}>
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{p.simulation.timestep_s:.9g}" integrator="implicitfast"
          gravity="0 0 {-geometry.GRAVITY_MPS2:.9g}"
          density="{p.air.density_kgpm3:.9g}" viscosity="{p.air.viscosity_pas:.9g}"/>
  <visual>
    <quality numslices="128" numstacks="64"/>
    <global offwidth="{max(640, p.cameras.resolution_px)}"
            offheight="{max(480, p.cameras.resolution_px)}"/>
  </visual>
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>
    <light pos="0 0 4" dir="0 0 -1"/>
    <body name="base" pos="0 {-geometry.LINK_LENGTH_M:.9g} 0">
      {joint("joint1", "0 0 1", 0)}
      <geom name="base" type="cylinder" size="0.08 0.05" pos="0 0 -0.15" mass="5" {no_fluid}/>
      <body name="link">
        {joint("joint3", "1 0 0", 2)}
        <geom name="link" type="capsule" size="0.035"
              fromto="0 0 -0.06 0 {link_length - half:.9g} -0.06"
              mass="{arm.link_mass_kg:.9g}" {no_fluid}/>
        <body name="paddle" pos="0 {link_length:.9g} 0">
          {joint("joint2", "0 1 0", 1)}
          <geom name="paddle" type="box" size="{_fmt(half, half, 0.5 * t)}" pos="0 0 {-0.5 * t:.9g}"
                mass="{p.paddle.mass_kg:.9g}" rgba="0.2 0.2 0.2 1" {no_fluid}/>
        </body>
      </body>
    </body>
    <body name="ball" pos="0 0 {p.release.height_m:.9g}">
      <freejoint name="ball"/>
      <geom name="ball" type="sphere" size="{r:.9g}" mass="{p.ball.mass_kg:.9g}"
            shellinertia="true" rgba="1 1 1 1" {fluid}/>
    </body>
    {chr(10).join("    " + c for c in camera_xml).strip()}
  </worldbody>
  <contact>
    <pair name="ball_paddle" geom1="ball" geom2="paddle" {contact_friction}
          solref="{_fmt(-p.paddle.contact_stiffness, -damping)}"/>
  </contact>
  <actuator>
    {chr(10).join("    " + a for a in actuators).strip()}
  </actuator>
</mujoco>
"""
