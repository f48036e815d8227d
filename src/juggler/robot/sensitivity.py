"""Sensitivity of a hit's result to its aim, predicted by the robot's own nominal models.

The robot turns an aim into a swing through inverse ballistics, restitution (the bisector
normal) and kinematics. Running the *same* nominal models forwards from that swing predicts
the result the robot expects:

    v_out   = InverseBallistics(p_c, aim)                      desired outgoing velocity
    n, s    = Restitution.paddle_motion(v_in, v_out)           bisector normal, normal speed
    q3'     = s / ((e_x x (p_s - A)) . n)                       kinematics, p_s = p_c - r n
    u       = q3' e_x x (p_s - A)                                paddle surface velocity
    v_res   = u + (v_in - u) - (1 + e) ((v_in - u) . n) n      frictionless impact law
    result  = (x_c + vx T, y_c + vy T, z_c + vz² / (2 g))      drag-free flight, T: z back to r

The chain is not the identity: the bisector normal reproduces the desired tangential velocity
only when ``|v_in| = |v_out|`` (see :mod:`juggler.robot.restitution`). (The paddle's own
tangential velocity from joint 3's rotation cancels out of the frictionless impact law:
``u + (v_in - u)`` leaves only its normal part in ``v_res``.) The Jacobian
``J = ∂result/∂aim`` of this chain, by central finite differences, is what a Newton-type
task-level learner divides its error by.

Only the robot's nominal models and its :class:`~juggler.robot.config.RobotConfig` are used,
never the world. The contact is taken at the flat-plane landing point ``(x, y, r)`` of the
state (the controller's re-finding of the contact on the posed paddle is left out: it moves
the contact by under a millimetre in x and y, and ~15 mm up, the raised paddle meeting the
ball ~3 ms early).

The world's ball may be livelier or deader than the robot's estimate ``e`` (lab1989's is 0.80
against the robot's nominal 0.72, ``geometry.RESTITUTION``; the paper gives no value): the
paddle speed is planned with ``e``, but the ball leaves with its own.
:func:`identify_restitution` finds, from the robot's own records (aims, states and the results
its cameras measured), the coefficient ``e_w`` under which this chain predicts the measured
apex heights; ``predicted_result(..., response_restitution=e_w)`` and ``model_jacobian(...,
response_restitution=e_w)`` then plan with ``e`` and answer with ``e_w``. Along the normal
``n`` the ball leaves at ``v_out' = (1 + e_w) s - e_w v_in`` for the planned paddle speed ``s =
(v_out + e v_in) / (1 + e)``, the components signed along ``n`` (``v_in < 0``, as
:mod:`juggler.robot.restitution` writes them): ``v_out' = k v_out + (k e - e_w) v_in`` with
``k = (1 + e_w) / (1 + e)``. The apex gains more than the factor ``k² ≈ 1.095`` alone: the
second term, the share of the incoming speed the livelier ball returns, adds as much again.
On lab1989 (0.80 against 0.72) ``∂apex / ∂aim_z`` is 1.14-1.17 against the nominal J's 1
(aims 0.7-1.0 m, incoming 4.4-5.4 m/s; ``model_jacobian(..., response_restitution=0.80)``):
a step taken with the nominal J overshoots its apex by about 15 %.

The chain takes the arm as infinitely heavy, as the paper's restitution model does. A real
arm recoils under the ball: along the normal at the contact it has the effective mass
``M = I3 / ℓ²`` (joint 3's nominal inertia ``I3``, its lever ``ℓ = (e_x x (p_s - A)) . n``), and
a ball of mass ``m`` meeting a free body of mass ``M`` leaves with the relative speed of
the coefficient

    e' = (e - r) / (1 + r),        r = m / M = m ℓ² / I3

(momentum and the impact law along the normal). The arm is not free, though: joint 3's
servo resists the recoil while the ball is on the paddle. Its velocity gain ``kv`` is a
damper ``kv / ℓ²`` along the normal; over a contact of duration ``T`` whose push is
symmetric in time, the recoil speed ``u(t)`` averages half its final value ``P / M``, so the
damper takes back ``(kv / ℓ²) (P / M) T / 2`` of the impulse ``P`` and the arm recoils as a
mass ``M / (1 - δ)``:

    r = (m ℓ² / I3) (1 - δ),       δ = kv T / (2 I3)

(the position gain's share over ``T``, ``kp T² / (6 I3)`` for a recoil speed rising steadily
over the contact, is second order: 3 % of δ with the design's ``kp = 3000 N m/rad``). With
the design's ``kv = 200 N m s/rad``, ``T = 5.7 ms`` and ``I3 = 3.29 kg m²``, ``1 - δ = 0.83``:
MuJoCo's own drops of a 70 g ball on the ideal world's still paddle lose 0.83 of the
free body's restitution at every lever from 0.60 to 0.90 m (``tests/test_learning_beyond.py``).
``predicted_result(..., ball_mass_kg=m)`` answers with ``e'``: the farther the contact from
joint 3's axis, the deader the bounce.

The chain's flight is drag-free, as the paper's models are. ``drag_per_m = k`` adds the
ball's quadratic air drag ``a = -k |v| v`` (``juggler.geometry.BALL_DRAG_PER_M`` for the
nominal ball) to first order in ``k``, along the drag-free path ``v0(t) = v + g t``:

    δv(t) = -k ∫_0^t |v0(u)| v0(u) du,        δp(t) = -k ∫_0^t (t - u) |v0(u)| v0(u) du
    apex  = z0(t_a) + δz(t_a),  t_a = vz / g   (the apex time's shift is second order)
    T     = T0 - δz(T0) / vz0(T0),  (x, y) = (x0, y0)(T0) + (vx, vy) (T - T0) + (δx, δy)(T0)

by 16-point Gauss-Legendre quadrature. Drag takes ~1.5 % off a 1 m apex, and it grows with
the square of the height, so a chain without it, its restitution identified at one aim, sees
too steep an apex (measured on lab1989: the Newton first hit's first step left its apex
+0.45 σ, ~4 mm, high on average over seeds 0-29; +0.16 σ with the drag). The first-order
result is within 0.3 mm of a converged integration for a 1 m apex
(``tests/test_learning_beyond.py``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from juggler.geometry import GRAVITY_MPS2
from juggler.learning.records import HitRecord, HitState
from juggler.robot.config import RobotConfig
from juggler.robot.inverse_ballistics import InverseBallistics
from juggler.robot.kinematics import Kinematics
from juggler.robot.restitution import RestitutionModel
from juggler.validation import finite_vector, positive_float_parameter

__all__ = ["identify_restitution", "model_jacobian", "predicted_result", "recoiled_restitution"]

DEFAULT_STEP_M = 1e-3
"""Finite-difference step on each aim component (m): far above rounding, far below the
curvature of the chain (its second derivatives are of order 1 / m)."""
RESTITUTION_BOUNDS = (0.05, 1.0)
"""Range searched by :func:`identify_restitution` (a coefficient of restitution)."""
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(16)
"""Gauss-Legendre quadrature on [-1, 1] for the drag integrals (module docstring)."""


def _drag_changes(velocity_mps: np.ndarray, drag_per_m: float,
                  time_s: float) -> tuple[np.ndarray, np.ndarray]:
    """First-order changes ``(δv, δp)`` (m/s, m) that drag ``-k |v| v`` makes by ``time_s``
    along the drag-free path ``v0(u) = v + g u`` (module docstring)."""
    u = 0.5 * time_s * (_NODES + 1.0)
    w = 0.5 * time_s * _WEIGHTS
    path = velocity_mps[None, :] + np.outer(u, (0.0, 0.0, -GRAVITY_MPS2))
    acceleration = -drag_per_m * np.linalg.norm(path, axis=1)[:, None] * path
    return w @ acceleration, (w * (time_s - u)) @ acceleration


def _flight_result(contact_m: np.ndarray, velocity_mps: np.ndarray, landing_height_m: float,
                   drag_per_m: float) -> np.ndarray:
    """``(x, y, apex_z)`` of a flight from ``contact_m`` at ``velocity_mps`` (rising), landing
    when the centre is back at ``landing_height_m``: drag-free, or with drag to first order."""
    g = GRAVITY_MPS2
    vz = float(velocity_mps[2])
    flight_s = (vz + math.sqrt(vz * vz + 2.0 * g * (contact_m[2] - landing_height_m))) / g
    apex_z = contact_m[2] + vz * vz / (2.0 * g)
    if drag_per_m == 0.0:
        return np.array([contact_m[0] + velocity_mps[0] * flight_s,
                         contact_m[1] + velocity_mps[1] * flight_s, apex_z])
    apex_z += _drag_changes(velocity_mps, drag_per_m, vz / g)[1][2]
    _, shift = _drag_changes(velocity_mps, drag_per_m, flight_s)
    flight_s -= shift[2] / (vz - g * flight_s)
    return np.array([contact_m[0] + velocity_mps[0] * flight_s + shift[0],
                     contact_m[1] + velocity_mps[1] * flight_s + shift[1], apex_z])


def recoiled_restitution(restitution: float, *, ball_mass_kg: float, lever_m: float,
                         inertia_kgm2: float, servo_kv_nms_per_rad: float = 0.0,
                         contact_s: float = 0.0) -> float:
    """The coefficient ``e' = (e - r) / (1 + r)``, ``r = (m ℓ² / I) (1 - kv T / (2 I))``
    (module docstring) with which a ball of ``ball_mass_kg`` leaves a paddle point of lever
    ``lever_m`` (m/rad) on a joint of inertia ``inertia_kgm2`` (kg m²) held by a servo of
    velocity gain ``servo_kv_nms_per_rad`` (N m s/rad) through a contact of ``contact_s``
    (s); no servo (``kv = 0``) is the free body, and ``m = 0`` gives ``e``."""
    inertia_kgm2 = positive_float_parameter("inertia_kgm2", inertia_kgm2)
    for name, value in (("ball_mass_kg", ball_mass_kg),
                        ("servo_kv_nms_per_rad", servo_kv_nms_per_rad), ("contact_s", contact_s)):
        positive_float_parameter(name, value, zero_allowed=True)
    if not math.isfinite(lever_m):
        raise ValueError(f"The 'lever_m' parameter must be a finite float. Got {lever_m!r} "
                         "instead.")
    held = max(1.0 - servo_kv_nms_per_rad * contact_s / (2.0 * inertia_kgm2), 0.0)
    ratio = ball_mass_kg * lever_m * lever_m / inertia_kgm2 * held
    return (restitution - ratio) / (1.0 + ratio)


def predicted_result(aim: ArrayLike, state: HitState, *,
                     config: RobotConfig | None = None,
                     response_restitution: float | None = None,
                     ball_mass_kg: float = 0.0, drag_per_m: float = 0.0) -> np.ndarray:
    """Result ``(x_m, y_m, apex_z_m)`` the nominal models predict for ``aim`` in ``state``.

    Parameters
    ----------
    aim
        ``(x_m, y_m, apex_z_m)`` handed to inverse ballistics (m).
    state
        The robot's estimate of the hit: contact point ``(x, y)`` (m) and incoming velocity
        (m/s, falling).
    config
        The robot's nominal configuration; the design values when None.
    response_restitution
        Coefficient of restitution the ball answers with (the impact law's ``e``); the
        plan always uses ``config.restitution_estimate``. None: the same as the plan's.
    ball_mass_kg
        Mass of the ball under which the arm recoils (kg): the ball answers with the
        recoiled coefficient of :func:`recoiled_restitution` at the contact's joint-3 lever,
        joint 3 held by its servo (``config.joint_servo_kv_nms_per_rad``) through the
        contact (``config.ball_contact_s``). 0: the rigid arm of the paper's models.
    drag_per_m
        ``k`` of the ball's quadratic air drag (1/m), taken to first order in the flight
        after the hit (module docstring); 0: the drag-free flight of the paper's models.

    Raises
    ------
    ValueError
        If the models have no answer (an apex not above the paddle, a ball not falling).
    """
    cfg = config or RobotConfig()
    r = cfg.ball_radius_m
    a = finite_vector("aim", aim, 3)
    positive_float_parameter("ball_mass_kg", ball_mass_kg, zero_allowed=True)
    positive_float_parameter("drag_per_m", drag_per_m, zero_allowed=True)
    if response_restitution is not None:
        positive_float_parameter("response_restitution", response_restitution)
    contact = np.array([state.contact_xy_m[0], state.contact_xy_m[1], r])
    v_in = np.asarray(state.incoming_velocity_mps, dtype=float)
    inverse = InverseBallistics(landing_height_m=r)
    restitution = RestitutionModel(coefficient=cfg.restitution_estimate)
    kinematics = Kinematics(link_length_m=cfg.link_length_m)
    v_out = inverse.outgoing_velocity(contact, a).velocity_mps
    motion = restitution.paddle_motion(v_in, v_out)
    surface = contact - r * motion.normal
    rate = kinematics.joint3_rate(surface, motion.normal, motion.normal_speed_mps)
    paddle_velocity = kinematics.surface_velocity(surface, rate)
    if response_restitution is not None:
        restitution = RestitutionModel(coefficient=response_restitution)
    if ball_mass_kg > 0.0:
        restitution = RestitutionModel(coefficient=recoiled_restitution(
            restitution.coefficient, ball_mass_kg=ball_mass_kg,
            lever_m=kinematics.joint3_lever_m(surface, motion.normal),
            inertia_kgm2=cfg.joint_inertia_kgm2[2],
            servo_kv_nms_per_rad=cfg.joint_servo_kv_nms_per_rad[2],
            contact_s=cfg.ball_contact_s))
    v_res = restitution.outgoing_velocity(v_in, motion.normal, paddle_velocity)
    vz = float(v_res[2])
    if not vz > 0.0:
        raise ValueError(f"the predicted outgoing ball does not rise (vz = {vz!r} m/s)")
    return _flight_result(contact, v_res, r, drag_per_m)


def model_jacobian(aim: ArrayLike, state: HitState, *, config: RobotConfig | None = None,
                   step_m: float = DEFAULT_STEP_M,
                   response_restitution: float | None = None,
                   drag_per_m: float = 0.0) -> np.ndarray:
    """``J[i, j] = ∂result_i / ∂aim_j`` of :func:`predicted_result`, shape (3, 3) (m/m).

    Central differences: ``J[:, j] = (f(aim + h e_j) - f(aim - h e_j)) / (2 h)``, error
    ``O(h²)``. ``response_restitution`` and ``drag_per_m`` as in :func:`predicted_result`.
    """
    h = positive_float_parameter("step_m", step_m)
    a = finite_vector("aim", aim, 3)
    jacobian = np.empty((3, 3))
    for j in range(3):
        dh = np.zeros(3)
        dh[j] = h
        jacobian[:, j] = (
            predicted_result(a + dh, state, config=config,
                             response_restitution=response_restitution, drag_per_m=drag_per_m)
            - predicted_result(a - dh, state, config=config,
                               response_restitution=response_restitution,
                               drag_per_m=drag_per_m)) / (2.0 * h)
    return jacobian


def identify_restitution(records: Sequence[HitRecord], *,
                         config: RobotConfig | None = None,
                         drag_per_m: float = 0.0) -> float | None:
    """The ball's effective coefficient of restitution, from the robot's own records:

        e_w = argmin_e  sum_k (apex_k(e) - z_k)²,   e in RESTITUTION_BOUNDS

    with ``apex_k(e)`` the apex :func:`predicted_result` gives for record ``k``'s aim and
    state when the ball answers with ``e``, and ``z_k`` the apex the robot measured. It is an
    *effective* coefficient: it also absorbs what the drag-free chain leaves out of the apex
    (the paddle's own imperfections, and air drag unless ``drag_per_m`` gives the chain its
    own, as in :func:`predicted_result`). None when no record has an answer.
    """
    usable = []
    for record in records:
        try:
            predicted_result(record.aim, record.state, config=config, drag_per_m=drag_per_m)
        except ValueError:
            continue
        usable.append(record)
    if not usable:
        return None

    def cost(e: float) -> float:
        total = 0.0
        for record in usable:
            try:
                apex = predicted_result(record.aim, record.state, config=config,
                                        response_restitution=e, drag_per_m=drag_per_m)[2]
            except ValueError:  # a ball that would not rise: far from the measured apex
                apex = 0.0
            total += (apex - float(record.result[2])) ** 2
        return total

    # Imported here: scipy.optimize is slow to import, and only this function needs it.
    from scipy.optimize import minimize_scalar

    found = minimize_scalar(cost, bounds=RESTITUTION_BOUNDS, method="bounded",
                            options={"xatol": 1e-5})
    return float(found.x)
