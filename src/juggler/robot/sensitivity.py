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
only when ``|v_in| = |v_out|`` (see :mod:`juggler.robot.restitution`), and joint 3's rotation
gives the paddle a tangential velocity. The Jacobian ``J = ∂result/∂aim`` of this chain, by
central finite differences, is what a Newton-type task-level learner divides its error by.

Only the robot's nominal models and its :class:`~juggler.robot.config.RobotConfig` are used,
never the world. The contact is taken at the flat-plane landing point ``(x, y, r)`` of the
state (the controller's re-finding of the contact on the posed paddle is left out: it moves
the contact by millimetres).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from juggler.geometry import GRAVITY_MPS2
from juggler.learning.records import HitState
from juggler.robot.config import RobotConfig
from juggler.robot.inverse_ballistics import InverseBallistics
from juggler.robot.kinematics import Kinematics
from juggler.robot.restitution import RestitutionModel
from juggler.validation import finite_vector, positive_float_parameter

__all__ = ["model_jacobian", "predicted_result"]

DEFAULT_STEP_M = 1e-3
"""Finite-difference step on each aim component (m): far above rounding, far below the
curvature of the chain (its second derivatives are of order 1 / m)."""


def predicted_result(aim: ArrayLike, state: HitState, *,
                     config: RobotConfig | None = None) -> np.ndarray:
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

    Raises
    ------
    ValueError
        If the models have no answer (an apex not above the paddle, a ball not falling).
    """
    cfg = config or RobotConfig()
    r = cfg.ball_radius_m
    a = finite_vector("aim", aim, 3)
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
    v_res = restitution.outgoing_velocity(v_in, motion.normal, paddle_velocity)
    vz = float(v_res[2])
    if not vz > 0.0:
        raise ValueError(f"the predicted outgoing ball does not rise (vz = {vz!r} m/s)")
    g = GRAVITY_MPS2
    flight_s = (vz + math.sqrt(vz * vz + 2.0 * g * (contact[2] - r))) / g
    return np.array([contact[0] + v_res[0] * flight_s, contact[1] + v_res[1] * flight_s,
                     contact[2] + vz * vz / (2.0 * g)])


def model_jacobian(aim: ArrayLike, state: HitState, *, config: RobotConfig | None = None,
                   step_m: float = DEFAULT_STEP_M) -> np.ndarray:
    """``J[i, j] = ∂result_i / ∂aim_j`` of :func:`predicted_result`, shape (3, 3) (m/m).

    Central differences: ``J[:, j] = (f(aim + h e_j) - f(aim - h e_j)) / (2 h)``, error
    ``O(h²)``.
    """
    h = positive_float_parameter("step_m", step_m)
    a = finite_vector("aim", aim, 3)
    jacobian = np.empty((3, 3))
    for j in range(3):
        dh = np.zeros(3)
        dh[j] = h
        jacobian[:, j] = (predicted_result(a + dh, state, config=config)
                          - predicted_result(a - dh, state, config=config)) / (2.0 * h)
    return jacobian
