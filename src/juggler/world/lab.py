"""The simulated lab: the step loop that runs physics, servos, impacts and cameras together.

A :class:`Lab` offers two faces:

- ``lab.port`` (:class:`LabPort`): the robot's view, exactly :class:`juggler.interface.RobotPort`
  (camera frames, encoders, servo references, the passage of time);
- ``lab.truth`` (:class:`juggler.world.ground_truth.GroundTruth`): simulator ground truth, for
  evaluation only.

Behind them, one topic per module: ``lab.physics`` (:mod:`juggler.world.physics`) owns the
MuJoCo model and answers every geometric query; ``lab.surface``
(:mod:`juggler.world.paddle_surface`) draws each impact and shapes the contact;
``lab.impacts`` (:mod:`juggler.world.impacts`) logs the hits; ``lab.sensors``
(:mod:`juggler.world.sensors`) exposes the cameras and queues their frames. The lab itself
keeps the servo schedule, the solenoid and the hot loop that ties them together.

The hot loop's physics step is adaptive by default (``simulation.step_mode``): the world's
fine implicitfast step only while the ball touches the paddle or is within FINE_GAP_M of it
(wider at control periods over 1 ms), and one RK4 step per control tick (longer while the
servo references are held) in free flight. Measured on lab1989: a 0.84 s flight within
0.0001 mm of a converged reference (the fixed 0.2 ms step: 0.8 mm), the bounce's restitution
unchanged (-0.04 % averaged over the touch's phase), servo angles at the hit within 0.11 mrad
of the fixed step's; in ``juggler bench``'s long runs 2.8 % of the ticks are fine, and they
cost ~2.8x less CPU than with ``--set simulation.step_mode=fixed``.

Randomness: ``reset(seed)`` spawns independent generators (``numpy.random.SeedSequence``) for
the solenoid, the impacts and each camera's sensor noise, so the same seed gives the same
numbers bit for bit.

A session's clock: what drifts over a session (``arm.zero_offset_warmup_rad``) is a function
of the run's index in its session, the last element of the run seed's spawn key (0 for an
int seed or a root SeedSequence). Every experiment numbers its runs that way (run ``r`` of
``juggle``, ``practice`` and ``evaluate`` has ``spawn_key=(..., r)``), so the drift is
reproducible from the seed and the same for any ``--jobs`` and any order the runs are done
in; a clock the Lab kept across resets would depend on which process ran which runs.

Encoders (``arm.encoder_counts_per_rev``): the angles the robot reads are whole counts,
``q = q_step round((q_true - offset) / q_step)``, ``q_step = 2 pi / counts``; the rates are the
tachometers', unquantized. The joint servos close their loop on the true angle (MuJoCo's
actuators): the drives' own feedback, not the robot's reading.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from juggler import geometry
from juggler.interface import CameraFrame, EncoderReading, ServoSchedule
from juggler.seeding import SeedLike, spawned
from juggler.world.camera import TrueCamera
from juggler.world.ground_truth import GroundTruth
from juggler.world.impacts import Impact, ImpactRecorder, TruthLog
from juggler.world.paddle_surface import PaddleSurface
from juggler.world.params import WHOLE_NUMBER_TOLERANCE, WorldParams
from juggler.world.physics import CONTACT_INTEGRATOR, STEP_RATE_LIMIT, Physics
from juggler.world.sensors import CameraRig

__all__ = ["BALL_LOST_HEIGHT_M", "NEAR_PADDLE_M", "Impact", "Lab", "LabPort", "TruthLog"]

BALL_LOST_HEIGHT_M = -0.6
"""Below this height (paddle coordinates) the ball has fallen past the paddle: it is lost."""
ENERGY_CEILING_M = 50.0
"""A ball centre above this height (m) is taken as physics that gained energy: a stiff contact
spanning too few steps does that without a MuJoCo warning (an audit's world threw the ball
546 m up). The robot aims at apexes of about 1 m; one hit of the fastest swing its 8 rad/s
joints allow, at the highest restitution a world may have (0.95), sends a ball dropped from
the highest release (3 m) to about 20 m. A heuristic, not a proof: a learner that aimed ever
higher, hit after hit, could in principle pump a ball past it."""
NEAR_PADDLE_M = 0.3
"""Below this ball-centre height the lab keeps the ball's state every tick (for impacts) and
shapes the contact under it. It must exceed the ball centre's height at any first touch:
measured at most 0.097 m (lab1989, 50 contacts in 20 runs without learning: a tilted paddle
met off-centre; 0.032 m, one radius, in the ideal world). 0.3 m leaves three times that, and
a ball falling from a 1 m apex crosses it only ~0.06 s before the touch, so the per-tick
bookkeeping stays off for most of each flight."""
FINE_GAP_M = 0.03
"""In the adaptive step, the ball is stepped finely once its surface is closer than this to the
paddle's contact plane (and while it touches), at a control period of FINE_GAP_PERIOD_S or
less; a longer period widens the gap in proportion (:func:`fine_gap_m`). One flight tick
(1 ms) closes at most ~10 mm: a falling ball at 6 m/s, the paddle rising at up to ~3 m/s, and
the paddle's pose as MuJoCo last computed it a step old. 30 mm keeps every touch at least two
ticks inside the fine zone, where contacts are stepped exactly as in the fixed-step world."""
FINE_GAP_PERIOD_S = 0.001
"""The control period FINE_GAP_M is sized for (s)."""


def fine_gap_m(control_period_s: float) -> float:
    """The adaptive step's fine-zone gap (m): FINE_GAP_M, times ``control_period_s /
    FINE_GAP_PERIOD_S`` for a period longer than that. A flight tick's closing distance grows
    with its length, and a flight tick looks for no contact: at 10 ms ticks a fixed 30 mm let
    the ball pass into the paddle unseen within one tick (3 drops of 10 lost, and a bounce
    with e = 0.98 at 8 ms)."""
    return FINE_GAP_M * max(1.0, control_period_s / FINE_GAP_PERIOD_S)


HELD_STEP_MAX_S = 0.008
"""Longest flight step of the adaptive step while the servo references are held. The stiffest
motion then is joint 2's servo (kp 400 N m/rad, kv 8 N m s/rad on ~0.04 kg m^2: both
eigenvalues near -100 1/s), so lambda dt = -0.8, well inside RK4's stability limit (-2.8) and
accurate on the decaying transient; the ball's flight is smooth (RK4 at 21 ms was still under
0.0001 mm off over 0.84 s). A world with stiffer servos gets shorter held steps, |λ| dt <=
``physics.STEP_RATE_LIMIT`` (``Physics.servo_rate_per_s``), and the fixed step throughout
where even one flight step a tick would pass it (a joint-2 velocity gain of 40 or 100 N m
s/rad made the held joint drift by 11 and 72 mrad, against 0.1 mrad with the fixed step)."""
SERVO_CONTROLS = 9
"""Controls per tick: position reference, velocity reference and feed-forward torque (in this
order, see ``juggler.world.model``) for each of the three joints."""


SATURATION_TOLERANCE = 1e-9
"""Relative margin under the torque limit at which a clamped motor force counts as saturated
(MuJoCo's clamp gives the limit itself, up to rounding)."""


class Lab:
    """The simulated juggling lab, configured by :class:`WorldParams`."""

    def __init__(self, params: WorldParams) -> None:
        self.params = params
        self.cameras = [TrueCamera(name, params.cameras, params.ball_radius_m)
                        for name in geometry.CAMERAS]
        self.physics = Physics(params, self.cameras)
        self.steps_per_tick = round(params.simulation.control_period_s
                                    / params.simulation.timestep_s)
        """Fine physics steps per control tick (every tick of a fixed-step world)."""
        # Servos too stiff for one flight step a tick: every tick fine (the fixed step).
        self.adaptive = (params.simulation.step_mode == "adaptive"
                         and self.physics.servo_rate_per_s * params.simulation.control_period_s
                         <= STEP_RATE_LIMIT)
        self._fine_gap_m = fine_gap_m(params.simulation.control_period_s)
        # Held steps no longer than the servos allow: |λ| dt within STEP_RATE_LIMIT.
        held_s = min(HELD_STEP_MAX_S, STEP_RATE_LIMIT / max(self.physics.servo_rate_per_s,
                                                            1e-12))
        self._held_step_max_ticks = max(1, math.floor(
            held_s / params.simulation.control_period_s + WHOLE_NUMBER_TOLERANCE))
        self.control_period_s = params.simulation.control_period_s
        self._cold_zero_offset_rad = np.asarray(params.arm.joint_zero_offset_rad, dtype=float)
        self.zero_offset_rad = self._cold_zero_offset_rad
        """This run's joint zero offsets, true angle minus encoder reading (rad)."""
        counts = params.arm.encoder_counts_per_rev
        self._encoder_step_rad = 2.0 * math.pi / counts if counts else 0.0
        # MuJoCo clamps each joint's summed actuator force to the motor's limit: a force that
        # close to it is a saturated motor.
        self._saturation_nm = (np.asarray(params.arm.torque_limit_nm, dtype=float)
                               * (1.0 - SATURATION_TOLERANCE))
        self._saturation_by_dof = tuple(zip(self.physics.arm_dof.tolist(),
                                            self._saturation_nm.tolist(), strict=True))
        """(joint's dof, its saturation torque) for the hot loop's check, as floats."""
        self.surface = PaddleSurface(self.physics, params.paddle)
        self.impacts = ImpactRecorder(self.physics, self.control_period_s)
        self.sensors = CameraRig(self.cameras, params.cameras, self.physics,
                                 self.control_period_s)
        self.port = LabPort(self)
        self.truth = GroundTruth(self)
        self.reset(0)

    # Read-only views for code that indexes MuJoCo's arrays itself (tests, scripts); the lab's
    # own code asks ``self.physics``.
    @property
    def model(self) -> mujoco.MjModel:
        return self.physics.model

    @property
    def data(self) -> mujoco.MjData:
        return self.physics.data

    # ------------------------------------------------------------------ reset
    def reset(self, seed: SeedLike, *,
              arm_positions_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Start a run: the arm at rest at ``arm_positions_rad`` (encoder angles) held by its
        servos with gravity compensation, and the ball just released by the solenoid."""
        seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self.session_run = int(seq.spawn_key[-1]) if seq.spawn_key else 0
        """The run's index in its session (module docstring), the clock of the drifts."""
        self.zero_offset_rad = self.zero_offset_at(self.session_run)
        # Not seq.spawn(3): that would change the caller's seed (module juggler.seeding).
        release_seq, impact_seq, camera_seq = spawned(seq, 3)
        physics = self.physics
        m, d, p = physics.model, physics.data, self.params
        release_rng = np.random.default_rng(release_seq)
        physics.use_fine_step()
        mujoco.mj_resetData(m, d)
        q_true = np.asarray(arm_positions_rad, dtype=float) + self.zero_offset_rad
        d.qpos[physics.arm_qpos] = q_true
        release = np.array([*(np.asarray(p.release.position_m)
                              + release_rng.normal(0.0, p.release.position_std_m, 2)),
                            p.release.height_m])
        b = physics.ball_qpos
        d.qpos[b:b + 3] = release
        d.qpos[b + 3:b + 7] = (1.0, 0.0, 0.0, 0.0)
        d.qvel[physics.ball_dof:physics.ball_dof + 3] = release_rng.normal(
            0.0, p.release.velocity_std_mps, 3)
        mujoco.mj_forward(m, d)
        # Park the arm: hold the pose with the true gravity torque as feed-forward.
        hold = np.zeros(SERVO_CONTROLS)
        hold[0:3] = q_true
        hold[6:9] = d.qfrc_bias[physics.arm_dof]
        d.ctrl[:] = hold
        self._ctrl_rows = hold[None, :]
        self._schedule_start = 0
        self.tick = 0
        # The ball starts high above the paddle: the first tick may be a flight tick.
        self._flight_tick = self.adaptive
        self.fine_ticks = 0
        """Ticks stepped finely since the reset (all of them in a fixed-step world)."""
        self.saturated_ticks = 0
        """Swing ticks on which a joint's motor was at its torque limit since the reset."""
        self.impacts.reset(release)
        self.sensors.reset(camera_seq)
        self.surface.reset(impact_seq)

    def zero_offset_at(self, run: int) -> np.ndarray:
        """Joint zero offsets (3,), rad, of run ``run`` of a session, the motors warming:
        offset + warmup (1 - exp(-run / warmup_runs)) (the cold offsets if there is none)."""
        arm = self.params.arm
        if not any(arm.zero_offset_warmup_rad):
            return self._cold_zero_offset_rad
        warmed = 1.0 - math.exp(-run / arm.zero_offset_warmup_runs)
        return self._cold_zero_offset_rad + warmed * np.asarray(arm.zero_offset_warmup_rad)

    # ------------------------------------------------------------------ time
    @property
    def time_s(self) -> float:
        return self.tick * self.control_period_s

    def set_schedule(self, schedule: ServoSchedule) -> None:
        n = len(schedule.positions_rad)
        for name in ("positions_rad", "velocities_radps", "torques_nm"):
            shape = np.shape(getattr(schedule, name))
            if shape != (n, 3):
                raise ValueError(f"ServoSchedule.{name} must have shape ({n}, 3), got {shape}")
        if n == 0:
            raise ValueError("ServoSchedule must have at least one row")
        rows = np.empty((n, SERVO_CONTROLS))
        rows[:, 0:3] = np.asarray(schedule.positions_rad) + self.zero_offset_rad
        rows[:, 3:6] = schedule.velocities_radps
        rows[:, 6:9] = schedule.torques_nm
        self._ctrl_rows = rows
        self._schedule_start = int(schedule.start_tick)
        if self._schedule_start <= self.tick:
            k = min(self.tick - self._schedule_start, n - 1)
            self.physics.data.ctrl[:] = rows[k]

    def run_ticks(self, n_ticks: int, *, cameras: bool = True) -> None:
        """The hot loop: servo references, physics, contact events, camera exposures.

        The adaptive step (``simulation.step_mode = "adaptive"``): a tick is a *fine* tick,
        ``steps_per_tick`` implicitfast steps of ``simulation.timestep_s``, while the ball
        touches the paddle or its gap to the contact plane is below :func:`fine_gap_m`
        (:meth:`Physics.ball_gap_m`), and otherwise a *flight* tick, one step of one control
        period with ``simulation.flight_integrator``. While the servo references are held
        (before a schedule starts or after its last row) and the ball is above NEAR_PADDLE_M,
        one flight step spans up to HELD_STEP_MAX_S of ticks, never past the next camera
        exposure, the next scheduled row or the end of this call. Every step ends on a
        control tick, so servo references change, cameras expose and contacts are seen on
        the same ticks as with the fixed step. The mode of the next step is chosen from the
        state at the end of this one; the fine step is restored on return, so that code
        stepping the model itself meets the model as built.

        Kept lean on purpose (locals, no allocation on ordinary ticks): its overhead over bare
        ``mj_step`` is what ``juggler bench`` measures. The contact test is
        :meth:`Physics.ball_touches_paddle` inlined, a method call a tick being measurable.
        """
        physics, impacts, surface, sensors = self.physics, self.impacts, self.surface, self.sensors
        m, d = physics.model, physics.data
        opt = m.opt
        step = mujoco.mj_step
        nstep = self.steps_per_tick
        adaptive = self.adaptive
        flight = self._flight_tick
        fine_dt, fine_integrator = physics.fine_timestep_s, CONTACT_INTEGRATOR
        flight_dt, flight_integrator = physics.flight_timestep_s, physics.flight_integrator
        fine_flags, flight_flags = physics.fine_disableflags, physics.flight_disableflags
        held_max = self._held_step_max_ticks
        gap_of = physics.ball_gap_m
        fine_gap = self._fine_gap_m
        fine_ticks = 0
        if flight:
            physics.use_flight_step()
        rows, start = self._ctrl_rows, self._schedule_start
        n_rows = len(rows)
        ctrl, qpos, qvel = d.ctrl, d.qpos, d.qvel
        # Joint forces by index, scalars: a numpy expression here would allocate every tick.
        force = d.qfrc_actuator.item  # a Python float by index: no numpy scalar made
        (j1, s1), (j2, s2), (j3, s3) = self._saturation_by_dof
        saturated = 0
        z_index = physics.ball_qpos + 2
        vz_index = physics.ball_dof + 2
        near = NEAR_PADDLE_M
        capture = sensors.next_capture_tick if cameras else math.inf
        shaped = surface.shaped
        apex = impacts.apex_m
        in_contact = impacts.in_contact
        height = qpos.item  # the ball's height as a Python float: cheaper to compare
        tick = self.tick
        end = tick + n_ticks
        z = height(z_index)
        while tick < end:
            k = tick - start
            swinging = 0 <= k < n_rows
            if swinging:
                ctrl[:] = rows[k]
            if not flight:
                step(m, d, nstep)
                fine_ticks += 1
                tick += 1
            elif held_max > 1 and z >= near and (k >= n_rows - 1 or k < -1):
                # The references are held: one step to the next event.
                span = min(held_max, end - tick, capture - tick, -k if k < 0 else held_max)
                if span > 1:
                    vz_before = qvel[vz_index]
                    opt.timestep = span * flight_dt
                    step(m, d)
                    opt.timestep = flight_dt
                    vz = qvel[vz_index]
                    if vz_before > 0.0 >= vz:
                        # The apex passed within the step: carry the ball back to it along
                        # its parabola, z + vz^2 / (2 g) (drag is negligible over vz ~ g dt).
                        top = qpos[z_index] + vz * vz / (2.0 * geometry.GRAVITY_MPS2)
                        if top > apex:
                            apex = top
                else:  # an exposure or a row is due at the next tick
                    step(m, d)
                    span = 1
                tick += span
            else:
                step(m, d)
                tick += 1
            if swinging and (abs(force(j1)) >= s1 or abs(force(j2)) >= s2
                             or abs(force(j3)) >= s3):
                saturated += 1  # a motor at its torque limit: the swing is not the plan
            z = height(z_index)
            if z > apex:
                apex = z
            # A flight step detects no contacts (ncon is 0), and is never taken in contact.
            if not flight and (d.ncon > 0) != in_contact:
                impacts.apex_m = apex
                if in_contact:
                    impacts.left(tick)
                    surface.draw()  # the next impact's restitution and tilt
                else:
                    impacts.touched(tick, restitution=surface.restitution,
                                    tilt_rad=surface.tilt_rad)
                in_contact, apex = impacts.in_contact, impacts.apex_m
                next_flight = False
            elif z < near and not in_contact:
                # Near the paddle keep the last free-flight state: a contact is first seen a
                # tick after it began, when the ball has already slowed.
                impacts.keep_free_flight(tick)
                next_flight = adaptive and gap_of() > fine_gap
                # A ball rising clear of the fine zone cannot touch within the next tick; the
                # contact is shaped again once it comes down (the fixed step shapes always).
                if shaped and (not next_flight or qvel[vz_index] < 0.0):
                    surface.shape_under_ball()
            else:
                next_flight = adaptive and not in_contact
            if next_flight != flight:
                flight = next_flight
                if flight:
                    opt.timestep, opt.integrator = flight_dt, flight_integrator
                    opt.disableflags = flight_flags
                else:
                    opt.timestep, opt.integrator = fine_dt, fine_integrator
                    opt.disableflags = fine_flags
            if tick >= capture:
                sensors.expose(tick)
                capture = sensors.next_capture_tick
        if flight:  # a fine last tick left the options fine already
            physics.use_fine_step()
        self._flight_tick = flight
        self.fine_ticks += fine_ticks
        self.saturated_ticks += saturated
        self.tick = tick
        impacts.apex_m = apex
        if qpos[z_index] < BALL_LOST_HEIGHT_M:
            impacts.log.ball_lost = True

    # ------------------------------------------------------------------ sensors
    def take_delivered(self) -> list[CameraFrame]:
        """Frames whose delivery time has come, in order, removed from the queue."""
        return self.sensors.take_delivered(self.tick)

    def next_delivery_tick(self) -> int:
        return self.sensors.next_delivery_tick(self.tick)

    def read_encoders(self) -> EncoderReading:
        physics = self.physics
        angles = physics.joint_positions_rad() - self.zero_offset_rad
        if self._encoder_step_rad:
            angles = self._encoder_step_rad * np.round(angles / self._encoder_step_rad)
        return EncoderReading(angles, physics.joint_velocities_radps())

    def faults(self) -> dict[str, int]:
        """What went wrong in the physics since the reset (ground truth, for evaluation):
        MuJoCo's own warnings (``instability``: bad accelerations, after which MuJoCo resets
        the state, plus 1 if the ball rose above ``ENERGY_CEILING_M``: a contact that gained
        energy, as one spanning too few physics steps does, which MuJoCo does not warn of;
        ``nan``: a position or velocity that is not finite; ``contact_full``: a full contact
        or constraint buffer) and swing ticks with a motor at its torque limit."""
        d = self.physics.data
        w = mujoco.mjtWarning
        count = [int(d.warning[i].number) for i in range(len(d.warning))]
        not_finite = not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)))
        apexes = [i.apex_after_m for i in self.impacts.log.impacts if i.apex_after_m is not None]
        gained = max([self.impacts.apex_m, *apexes]) > ENERGY_CEILING_M
        return {"nan": count[w.mjWARN_BADQPOS] + count[w.mjWARN_BADQVEL] + int(not_finite),
                "instability": count[w.mjWARN_BADQACC] + int(gained),
                "contact_full": count[w.mjWARN_CONTACTFULL] + count[w.mjWARN_CNSTRFULL],
                "torque_saturation_ticks": self.saturated_ticks}

    def close(self) -> None:
        self.sensors.close()


class LabPort:
    """The robot's side of the lab (:class:`juggler.interface.RobotPort`): frames, encoders,
    servo references and time; nothing else."""

    __slots__ = ("_lab",)

    def __init__(self, lab: Lab) -> None:
        self._lab = lab

    @property
    def control_period_s(self) -> float:
        return self._lab.control_period_s

    @property
    def tick(self) -> int:
        return self._lab.tick

    def read_encoders(self) -> EncoderReading:
        return self._lab.read_encoders()

    def schedule(self, schedule: ServoSchedule) -> None:
        self._lab.set_schedule(schedule)

    def advance(self, n_ticks: int) -> list[CameraFrame]:
        if n_ticks < 0:
            raise ValueError(f"n_ticks must be >= 0, got {n_ticks}")
        self._lab.run_ticks(n_ticks)
        return self._lab.take_delivered()

    def advance_until_frame(self, max_ticks: int) -> list[CameraFrame]:
        lab = self._lab
        n = min(max(lab.next_delivery_tick() - lab.tick, 0), max_ticks)
        lab.run_ticks(n)
        return lab.take_delivered()
