"""The learners beyond the paper (newton, lwr, rls, gp), their choice of state variables, the
robot's sensitivity model and the learner catalogue; each checked against a reference or a
problem with a known answer."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from juggler.learning import (
    LEARNERS,
    ConstantCorrectionLearner,
    GaussianProcessLearner,
    HitRecord,
    HitState,
    LocallyWeightedRegressionLearner,
    NewtonCorrectionLearner,
    RecursiveLeastSquaresLearner,
    learner_catalogue,
    make_learner,
)
from juggler.learning import features as F
from juggler.learning.lwr import BANDWIDTHS, local_linear
from juggler.learning.rls import weighted_ridge_loo
from juggler.robot.sensitivity import model_jacobian, predicted_result

TARGET = (0.0, 0.0, 1.0)
G = 9.81


def _surface(x: float, y: float) -> np.ndarray:
    """A needed correction that depends on the contact point only, not quadratic in it."""
    return np.array([0.1 + 0.3 * math.sin(8.0 * x), -0.05 + 0.4 * y * y * 10, 0.1 * x])


def _records(n: int, *, noise_m: float = 0.0, seed: int = 0) -> list[HitRecord]:
    """Hits at random states, aimed at the target, with ``result - aim = _surface(x, y)``."""
    rng = np.random.default_rng(seed)
    records = []
    for _ in range(n):
        x, y = rng.uniform(-0.19, 0.19, size=2)  # on the paddle's face
        v = (rng.normal(0, 0.3), rng.normal(0, 0.3), rng.normal(-4.6, 0.4))
        state = HitState(2, (x, y), v)
        result = np.array(TARGET) + _surface(x, y) + rng.normal(0.0, noise_m, size=3)
        records.append(HitRecord(state, TARGET, TARGET, tuple(result)))
    return records


# ---------------------------------------------------------------------- sensitivity
def test_sensitivity_model_chain_is_identity_when_speeds_match() -> None:
    """Falling from the apex it is sent back to, ``|v_in| = |v_out|``: the bisector normal is
    exact, the chain predicts result = aim and J = I (to the joint-3 rotation's share)."""
    vz = -math.sqrt(2 * G * (1.0 - 0.032))
    state = HitState(2, (0.0, 0.0), (0.0, 0.0, vz))
    np.testing.assert_allclose(predicted_result(TARGET, state), TARGET, atol=1e-3)
    np.testing.assert_allclose(model_jacobian(TARGET, state), np.eye(3), atol=0.05)


def test_sensitivity_first_hit_overshoots_sideways() -> None:
    """From the 1.5 m drop the ball comes in faster than it leaves: the frictionless law keeps
    the tangential velocity the bisector over-tilts for, so x and y overshoot: J_xx > 1."""
    state = HitState(1, (0.0, 0.0), (0.0, 0.0, -math.sqrt(2 * G * 1.47)))
    jacobian = model_jacobian(TARGET, state)
    assert 1.05 < jacobian[0, 0] < 1.3 and 1.05 < jacobian[1, 1] < 1.3
    assert jacobian[2, 2] == pytest.approx(1.0, abs=0.02)


def test_the_arm_recoils_more_under_a_heavier_ball_and_farther_from_joint_3() -> None:
    """The recoil's coefficient against a hand computation, and the chain's answer: no mass,
    the rigid arm to the bit; a 70 g ball, a lower apex, the lower the longer joint 3's lever
    (the contact 0.1 m farther out, +y, than in)."""
    from juggler.robot.sensitivity import recoiled_restitution

    # free: r = 0.07 * 0.75**2 / 3.29 = 0.011968..., e' = (0.8 - r) / (1 + r)
    r = 0.07 * 0.75 ** 2 / 3.29
    assert recoiled_restitution(0.8, ball_mass_kg=0.07, lever_m=0.75, inertia_kgm2=3.29) == \
        pytest.approx((0.8 - r) / (1.0 + r), rel=1e-12)
    assert recoiled_restitution(0.8, ball_mass_kg=0.0, lever_m=0.75, inertia_kgm2=3.29) == 0.8
    # held by joint 3's servo: r (1 - kv T / (2 I)) = r (1 - 200 * 0.0057 / 6.58) = 0.8267 r
    held = r * (1.0 - 200.0 * 0.0057 / (2.0 * 3.29))
    assert recoiled_restitution(0.8, ball_mass_kg=0.07, lever_m=0.75, inertia_kgm2=3.29,
                                servo_kv_nms_per_rad=200.0, contact_s=0.0057) == \
        pytest.approx((0.8 - held) / (1.0 + held), rel=1e-12)
    vz = -math.sqrt(2 * G * (1.0 - 0.032))
    apexes = {}
    for y in (-0.1, 0.0, 0.1):
        state = HitState(2, (0.0, y), (0.0, 0.0, vz))
        rigid = predicted_result(TARGET, state)
        np.testing.assert_array_equal(predicted_result(TARGET, state, ball_mass_kg=0.0), rigid)
        apexes[y] = predicted_result(TARGET, state, ball_mass_kg=0.07)[2] - rigid[2]
    assert apexes[0.1] < apexes[0.0] < apexes[-0.1] < 0.0
    # At the centre: falling at 4.36 m/s and sent back up as fast, the paddle is planned at
    # s = 4.36 (1 - 0.72) / 1.72 = 0.71 m/s; with the design's servo r = 0.00989 and
    # e' = (0.72 - r) / (1 + r) = 0.7031, the ball leaves at s + e' (s + 4.36) = 4.28 m/s, not
    # 4.36: its apex (4.28 / 4.36)² = 0.961 times the 0.97 m above the contact, 3.8 cm lower.
    assert -apexes[0.0] == pytest.approx(0.0376, abs=0.0005)


def test_mujoco_arm_recoils_as_the_servo_held_model_says() -> None:
    """Drops on the ideal world's still paddle (the design realised), a 70 g ball against a
    1 g one, at joint-3 levers from 0.60 to 0.90 m: the restitution the heavy ball loses is
    the servo-held model's to 3 % (measured: 0.83 of the free body's at every lever, the
    model's 1 - δ = 0.827), and the free body's recoil is 20 % too large."""
    from juggler.experiments.drop import drop_test
    from juggler.robot.config import RobotConfig
    from juggler.robot.kinematics import Kinematics
    from juggler.robot.sensitivity import recoiled_restitution
    from juggler.world.params import load_world

    cfg = RobotConfig()
    kinematics = Kinematics(link_length_m=cfg.link_length_m)
    world = load_world("ideal")
    for y in (-0.15, 0.0, 0.15):
        e = {}
        for mass in (0.001, 0.07):
            drops = drop_test(world.with_value("ball.mass_kg", mass)
                              .with_value("release.position_m", (0.0, y)), drops=1, seed=0)
            e[mass] = float(drops.restitution[0])
        lever = kinematics.joint3_lever_m(np.array([0.0, y, 0.0]), np.array([0.0, 0.0, 1.0]))
        free, held = (recoiled_restitution(e[0.001], ball_mass_kg=0.07, lever_m=lever,
                                           inertia_kgm2=cfg.joint_inertia_kgm2[2],
                                           servo_kv_nms_per_rad=kv,
                                           contact_s=cfg.ball_contact_s)
                      for kv in (0.0, cfg.joint_servo_kv_nms_per_rad[2]))
        lost = e[0.001] - e[0.07]
        assert lost == pytest.approx(e[0.001] - held, rel=0.03)
        assert e[0.001] - free > 1.15 * lost


def test_identified_restitution_recovers_the_ball_of_a_chain_world() -> None:
    """Records made by the chain itself with a livelier ball (e_w = 0.80 against the plan's
    0.72), at scattered states and aims: the identification finds 0.80. With 0.72 the apex
    is predicted low: falling at 5.3 m/s, sent up at ~4.3 m/s, the paddle is planned at
    s = (4.3 - 0.72 * 5.3) / 1.72 = 0.28 m/s, and the ball leaves at 1.8 s + 0.8 * 5.3 =
    4.75 m/s: 1.10 times faster, its apex 1.2 times higher."""
    from juggler.robot.sensitivity import identify_restitution

    rng = np.random.default_rng(3)
    records = []
    for _ in range(6):
        state = HitState(1, tuple(rng.uniform(-0.1, 0.1, 2)),
                         (rng.normal(0, 0.2), rng.normal(0, 0.2), -5.3 + rng.normal(0, 0.1)))
        aim = np.array(TARGET) + rng.normal(0.0, 0.05, 3)
        result = predicted_result(aim, state, response_restitution=0.80)
        records.append(HitRecord(state, TARGET, tuple(aim), tuple(result)))
    assert identify_restitution(records) == pytest.approx(0.80, abs=1e-4)
    nominal = predicted_result(records[0].aim, records[0].state)
    assert records[0].result[2] / nominal[2] == pytest.approx(1.2, abs=0.03)
    assert identify_restitution([]) is None


def test_the_chain_flies_with_air_drag_to_first_order() -> None:
    """The first-order drag flight against a converged integration of ``a = g - k |v| v``
    (the nominal ball's k): a ~1 m apex and its landing within 0.5 mm, where drag itself moves
    them by 15 mm and 8 mm; no drag is the drag-free closed form to the bit."""
    from scipy.integrate import solve_ivp

    from juggler.geometry import BALL_DRAG_PER_M as k
    from juggler.robot.sensitivity import _flight_result

    r = 0.032
    contact, v = np.array([0.02, -0.03, r]), np.array([0.3, -0.4, 4.4])

    def motion(_t, y):
        return [*y[3:], *(np.array([0.0, 0.0, -G]) - k * np.linalg.norm(y[3:]) * y[3:])]

    def apex(_t, y):
        return y[5]

    def landing(_t, y):
        return y[2] - r
    landing.terminal, landing.direction = True, -1
    flight = solve_ivp(motion, (0.0, 2.0), [*contact, *v], rtol=1e-11, atol=1e-12,
                       events=[apex, landing], dense_output=True)
    t_apex, t_landing = flight.t_events[0][0], flight.t_events[1][0]
    converged = np.array([*flight.sol(t_landing)[:2], flight.sol(t_apex)[2]])
    with_drag = _flight_result(contact, v, r, k)
    drag_free = _flight_result(contact, v, r, 0.0)
    np.testing.assert_allclose(with_drag, converged, atol=5e-4)
    assert drag_free[2] - converged[2] > 0.014
    assert np.linalg.norm(drag_free[:2] - converged[:2]) > 0.008
    t = 2.0 * v[2] / G
    np.testing.assert_array_equal(
        drag_free, [contact[0] + v[0] * t, contact[1] + v[1] * t, r + v[2] ** 2 / (2.0 * G)])


def test_newton_with_drag_in_its_chain_lands_the_apex_where_drag_takes_it() -> None:
    """The first hit of a chain world whose ball is livelier (0.80) and feels the nominal
    drag: the aim at the target sends it ~19 cm too high. Identified without drag, the chain
    takes the ball for a little deader (0.792: the drag it does not see) and for as steep at a
    lower apex, where drag takes less: one step leaves the apex 3.3 mm high, as lab1989's
    first hit was left +0.45 σ (~4 mm). With the drag in the chain it finds 0.80 and the step
    is off by its curvature only (measured -1.1 mm)."""
    from juggler.geometry import BALL_DRAG_PER_M as k

    state = HitState(1, (0.02, -0.03), (0.0, 0.0, -math.sqrt(2 * G * 1.47)))

    def hit(learner):
        aim = learner.propose_aim(TARGET, state)
        result = predicted_result(aim, state, response_restitution=0.80, drag_per_m=k)
        return HitRecord(state, TARGET, tuple(aim), tuple(result))

    left = {}
    for drag in (0.0, k):
        learner = NewtonCorrectionLearner(jacobian="identified", per_hit_index=False,
                                          drag_per_m=drag)
        first = hit(learner)
        assert first.error[2] == pytest.approx(0.19, abs=0.01)
        learner.update(first)
        left[drag] = hit(learner).error[2]
        if drag:
            assert learner.restitutions_[0] == pytest.approx(0.80, abs=1e-4)
        else:
            assert learner.restitutions_[0] < 0.795
    assert left[0.0] > 0.0025
    assert abs(left[k]) < 0.0015
    with pytest.raises(ValueError, match="'drag_per_m' parameter must be a finite float >= 0"):
        NewtonCorrectionLearner(drag_per_m=-0.01)


def test_newton_identified_converges_in_one_step_on_a_chain_world() -> None:
    """On the chain with a livelier ball, one step of the identified J lands on the target
    to second order; the plain model J overshoots the apex by about 9 %."""
    state = HitState(1, (0.02, -0.03), (0.0, 0.0, -math.sqrt(2 * G * 1.47)))

    def hit(learner):
        aim = learner.propose_aim(TARGET, state)
        result = predicted_result(aim, state, response_restitution=0.80) + [0.2, -0.25, 0]
        return HitRecord(state, TARGET, tuple(aim), tuple(result))

    after = {}
    for kind in ("identified", "model"):
        learner = NewtonCorrectionLearner(jacobian=kind, per_hit_index=False)
        first = hit(learner)  # error about (0.19, -0.24, 0.21) m
        learner.update(first)
        after[kind] = np.abs(hit(learner).error)
        if kind == "identified":
            assert learner.restitutions_[0] == pytest.approx(0.80, abs=1e-4)
    # measured: identified (0.013, 0.016, 0.002) m, what is left is the chain's curvature
    # over a 0.3 m step; model (0.047, 0.059, 0.035) m
    assert np.all(after["identified"] < 0.08 * np.abs(first.error))
    assert np.all(after["model"] > 3 * after["identified"])
    assert after["model"][2] > 10 * after["identified"][2]


# ---------------------------------------------------------------------- newton
def _linear_world(j: np.ndarray, b: np.ndarray):
    def hit(learner, state):
        aim = learner.propose_aim(TARGET, state)
        return HitRecord(state, TARGET, tuple(aim), tuple(j @ aim + b))
    return hit


def test_newton_identity_full_step_is_the_papers_equation_6() -> None:
    """Each learner hitting with its own aims, the same noisy offsets: the same corrections."""
    newton = NewtonCorrectionLearner(jacobian="identity", per_hit_index=False)
    constant = ConstantCorrectionLearner()
    offsets = np.random.default_rng(6).normal(0.0, 0.1, size=(20, 3))
    state = HitState(2, (0.0, 0.0), (0.0, 0.0, -4.4))
    for b in offsets:
        for learner in (newton, constant):
            aim = learner.propose_aim(TARGET, state)
            learner.update(HitRecord(state, TARGET, tuple(aim), tuple(aim + b)))
        np.testing.assert_allclose(newton.correction_, constant.correction_, atol=1e-12)


def test_newton_groups_first_hit_and_the_rest() -> None:
    learner = NewtonCorrectionLearner(jacobian="identity")
    first = HitState(1, (0.0, 0.0), (0.0, 0.0, -5.4))
    later = HitState(3, (0.0, 0.0), (0.0, 0.0, -4.4))
    learner.update(HitRecord(first, TARGET, TARGET, (0.2, 0.0, 1.0)))
    learner.update(HitRecord(later, TARGET, TARGET, (0.0, -0.1, 1.0)))
    np.testing.assert_allclose(learner.propose_aim(TARGET, first), (-0.2, 0.0, 1.0))
    np.testing.assert_allclose(learner.propose_aim(TARGET, later), (0.0, 0.1, 1.0))


def test_newton_rim_hit_is_a_trial_of_its_iteration_but_not_learned_from() -> None:
    """Three trials an iteration, one of them over the paddle's edge: the iteration ends with
    its third trial and steps from the two on the face (their mean error), and the next
    iteration may average a different number of trials (the protocol's second-hit stage
    switches from single trials to averages)."""
    learner = NewtonCorrectionLearner(jacobian="identity", per_hit_index=False,
                                      trials_per_iteration=3)
    face = HitState(2, (0.0, 0.0), (0.0, 0.0, -4.4))
    rim = HitState(2, (0.25, 0.0), (0.0, 0.0, -4.4))  # beyond the 0.23 m half side
    assert F.on_face(HitRecord(face, TARGET, TARGET, TARGET))
    assert not F.on_face(HitRecord(rim, TARGET, TARGET, TARGET))
    learner.update(HitRecord(face, TARGET, TARGET, (0.1, 0.0, 1.0)))
    learner.update(HitRecord(rim, TARGET, TARGET, (0.9, 0.9, 0.2)))
    assert learner.iterations_[0] == 0
    learner.update(HitRecord(face, TARGET, TARGET, (0.3, 0.0, 1.0)))
    assert learner.iterations_[0] == 1
    np.testing.assert_allclose(learner.correction_, (0.2, 0.0, 0.0), atol=1e-12)
    learner.set_trials_per_iteration(1)  # nothing of the iteration is left over
    # An iteration of rim hits only ends without a step.
    learner.set_trials_per_iteration(2)
    learner.update(HitRecord(rim, TARGET, TARGET, (0.9, 0.9, 0.2)))
    learner.update(HitRecord(rim, TARGET, TARGET, (0.9, 0.9, 0.2)))
    assert learner.iterations_[0] == 1
    learner.set_trials_per_iteration(1)


def test_newton_broyden_learns_the_jacobian_of_a_linear_world() -> None:
    """Broyden from the model's J on ``result = J aim + b``: the error falls far faster than
    under eq. 6, whose rate ρ(I - J) is 0.5 here."""
    j = np.diag([1.5, 0.6, 1.2])
    j[0, 1] = 0.2
    b = np.array([0.1, -0.2, 0.1])
    state = HitState(2, (0.0, 0.0), (0.0, 0.0, -4.4))
    hit = _linear_world(j, b)
    for kind, final in (("broyden", 1e-3), ("identity", None)):
        learner = NewtonCorrectionLearner(jacobian=kind)
        errors = []
        for _ in range(8):
            record = hit(learner, state)
            errors.append(np.linalg.norm(record.error))
            learner.update(record)
        if final is not None:
            assert errors[-1] < final
            broyden = errors[-1]
    assert errors[-1] > 10 * broyden


def test_newton_fixed_jacobian_converges_in_one_step_on_its_linear_world() -> None:
    j = [[1.6, 0.0, 0.0], [0.1, 1.2, 0.0], [0.0, 0.0, 1.0]]
    hit = _linear_world(np.array(j), np.array([0.2, -0.3, 0.1]))
    learner = make_learner("newton", jacobian=j)
    state = HitState(1, (0.0, 0.0), (0.0, 0.0, -5.4))
    learner.update(hit(learner, state))
    assert np.linalg.norm(hit(learner, state).error) < 1e-12


def test_newton_trust_region_bounds_the_step() -> None:
    learner = NewtonCorrectionLearner(jacobian="identity", max_step_m=0.05)
    state = HitState(2, (0.0, 0.0), (0.0, 0.0, -4.4))
    learner.update(HitRecord(state, TARGET, TARGET, (0.3, -0.4, 1.0)))
    assert np.linalg.norm(learner.corrections_[1]) == pytest.approx(0.05)


def test_newton_parameters_are_checked() -> None:
    with pytest.raises(ValueError, match="'damping' parameter must be in \\(0, 1\\]"):
        NewtonCorrectionLearner(damping=1.5)
    with pytest.raises(ValueError, match="'jacobian' parameter must be one of"):
        NewtonCorrectionLearner(jacobian="exact")
    with pytest.raises(ValueError, match="well-conditioned 3 x 3 matrix"):
        NewtonCorrectionLearner(jacobian=[[1.0, 0.0], [0.0, 1.0]])


# ---------------------------------------------------------------------- features
def test_features_forward_selection_finds_the_variables_that_matter() -> None:
    """The correction depends on x and y only; the velocities are noise to it."""
    records = _records(80, noise_m=0.01)
    for learner in (LocallyWeightedRegressionLearner(), RecursiveLeastSquaresLearner(
            select_at=80), GaussianProcessLearner()):
        learner.fit(records)
        assert set(learner.selected_features_) >= {"x", "y"}, type(learner).__name__
        assert not {"vx", "vy", "first"} & set(learner.selected_features_)
        assert 0.0 < learner.cv_error_ < 0.01


def test_features_are_checked() -> None:
    assert F.check_features(["x", "vz"], "lwr") == ["x", "vz"]
    with pytest.raises(ValueError, match="'features' parameter of lwr must be 'auto'"):
        F.check_features(["x", "speed"], "lwr")
    assert F.check_features(("x", "vz"), "lwr") == ["x", "vz"]
    # None was a TypeError from inside; a set has no fixed order from one process to the next.
    for bad in (None, {"x", "vz"}, 3, [1, 2]):
        with pytest.raises(ValueError, match="'features' parameter of lwr must be 'auto'"):
            F.check_features(bad, "lwr")
    z = F.state_matrix([HitState(1, (0.1, -0.2), (0.3, 0.0, -5.0))])
    np.testing.assert_allclose(z, [[1.0, -2.0, 1.0, 0.0, -1.0, 1.0]])
    assert F.quadratic_terms(np.ones((4, 2)), ["x", "first"]).shape == (4, 5)


# ---------------------------------------------------------------------- lwr
def test_lwr_closed_form_leave_one_out_matches_refitting_without_each_hit() -> None:
    rng = np.random.default_rng(2)
    z = rng.normal(size=(25, 2))
    v = np.column_stack([np.sin(z[:, 0]), z[:, 1] ** 2]) + rng.normal(0, 0.05, size=(25, 2))
    fast = local_linear(z, v, z, 0.8, leave_one_out=True)
    slow = np.array([v[i] - local_linear(np.delete(z, i, 0), np.delete(v, i, 0), z[[i]],
                                         0.8)[0] for i in range(25)])
    np.testing.assert_allclose(fast, slow, rtol=1e-6, atol=1e-9)


def test_lwr_beats_a_constant_on_a_curved_surface() -> None:
    learner = LocallyWeightedRegressionLearner(features=["x", "y"]).fit(_records(150))
    test = _records(30, seed=9)
    errors = [learner.propose_aim(TARGET, r.state) - (np.array(TARGET) - _surface(
        *r.state.contact_xy_m)) for r in test]
    spread = np.std([_surface(*r.state.contact_xy_m) for r in test], axis=0)
    assert np.all(np.sqrt(np.mean(np.square(errors), axis=0)) < 0.25 * spread)
    assert set(learner.bandwidths_) <= set(BANDWIDTHS)


def test_lwr_update_equals_fit_at_retuning_points() -> None:
    """Retuned at 10, 13, 17 and 22 hits (growth by a quarter); remembering in between."""
    records = _records(24)
    online = LocallyWeightedRegressionLearner()
    for record in records[:22]:
        online.update(record)
    assert online.tuned_at_ == 22
    batch = LocallyWeightedRegressionLearner().fit(records[:22])
    state = records[23].state
    np.testing.assert_allclose(online.propose_aim(TARGET, state),
                               batch.propose_aim(TARGET, state))
    online.update(records[22])
    assert online.tuned_at_ == 22 and online.n_samples_ == 23


# ---------------------------------------------------------------------- rls
def test_rls_recursion_equals_the_forgetting_ridge_solution() -> None:
    """Θ_n = argmin Σ λ^{n-k} |v_k - Θᵀ φ_k|² + λⁿ δ |Θ|² (no wind-up here: every
    direction is excited)."""
    records = _records(40, noise_m=0.02)
    lam, delta = 0.95, 1.0
    learner = RecursiveLeastSquaresLearner(forgetting=lam, ridge=delta, features=["x", "y"],
                                           select_at=1000).fit(records)
    z, v = F.training_data(records)
    phi = F.quadratic_terms(z[:, :2], ["x", "y"])
    w = lam ** np.arange(39, -1, -1, dtype=float)
    a = phi.T @ (w[:, None] * phi) + lam**40 * delta * np.eye(phi.shape[1])
    theta = np.linalg.solve(a, phi.T @ (w[:, None] * v))
    np.testing.assert_allclose(learner.coefficients_, theta, rtol=1e-6, atol=1e-9)


def test_rls_closed_form_leave_one_out_matches_refitting() -> None:
    rng = np.random.default_rng(4)
    phi = np.column_stack([np.ones(20), rng.normal(size=(20, 2))])
    v = phi @ rng.normal(size=(3, 3)) + rng.normal(0, 0.1, size=(20, 3))
    w = 0.9 ** np.arange(19, -1, -1, dtype=float)
    fast, shares = weighted_ridge_loo(phi, v, w, 0.5)
    residuals = []
    for i in range(20):
        keep = np.arange(20) != i
        a = phi[keep].T @ (w[keep, None] * phi[keep]) + 0.5 * np.eye(3)
        theta = np.linalg.solve(a, phi[keep].T @ (w[keep, None] * v[keep]))
        residuals.append(v[i] - phi[i] @ theta)
    slow = float(np.sum(w[:, None] * np.square(residuals)) / np.sum(w))
    assert fast == pytest.approx(slow, rel=1e-9)
    # Each record's share is its weighted left-out error over the mean weight.
    np.testing.assert_allclose(shares, w * np.sum(np.square(residuals), axis=1) / np.mean(w),
                               rtol=1e-9)
    assert np.mean(shares) == pytest.approx(fast, rel=1e-12)


def test_rls_tracks_a_drifting_offset() -> None:
    """The needed correction jumps by 10 cm after 60 hits; with forgetting the learner follows
    within 60 more, without it it lags."""
    rng = np.random.default_rng(5)
    remaining = {}
    for lam in (0.95, 1.0):
        learner = RecursiveLeastSquaresLearner(forgetting=lam, features=["x"], select_at=1000)
        for k in range(120):
            state = HitState(2, (rng.uniform(-0.2, 0.2), 0.0), (0.0, 0.0, -4.4))
            offset = 0.1 if k >= 60 else 0.0
            aim = learner.propose_aim(TARGET, state)
            result = aim + np.array([offset + 0.2 * state.contact_xy_m[0], 0.0, 0.0])
            learner.update(HitRecord(state, TARGET, tuple(aim), tuple(result)))
        remaining[lam] = abs(learner.correction_at(HitState(2, (0.0, 0.0), (0, 0, -4.4)))[0]
                             - 0.1)
    assert remaining[0.95] < 0.005 < remaining[1.0]


# ---------------------------------------------------------------------- gp
def test_gp_falls_back_to_the_constant_correction_far_from_its_data() -> None:
    records = _records(60, noise_m=0.01)
    learner = GaussianProcessLearner(features=["x", "y"]).fit(records)
    near = records[0].state
    mean, latent, prior = learner.predict(near)
    assert np.all(latent < 0.5 * prior)
    np.testing.assert_allclose(learner.correction_at(near), mean)
    np.testing.assert_allclose(mean, _surface(*near.contact_xy_m), atol=0.05)
    far = HitState(2, (3.0, -3.0), (0.0, 0.0, -4.6))
    np.testing.assert_allclose(learner.correction_at(far), learner.means_, atol=1e-6)


# ---------------------------------------------------------------------- catalogue
def test_catalogue_lists_every_learner_with_plain_defaults_and_a_source() -> None:
    catalogue = learner_catalogue()
    assert [entry["name"] for entry in catalogue] == list(LEARNERS)
    assert json.loads(json.dumps(catalogue)) == catalogue
    for entry in catalogue:
        assert entry["summary"] and entry["source"], entry["name"]
        learner = make_learner(entry["name"], **{k: v for k, v in entry["parameters"].items()
                                                 if v is not None})
        assert type(learner) is LEARNERS[entry["name"]]
    newton = next(entry for entry in catalogue if entry["name"] == "newton")
    assert newton["parameters"]["jacobian"] == "model"


@pytest.mark.parametrize("name", ["newton", "lwr", "rls", "gp"])
def test_rim_hits_are_not_learned_from(name: str) -> None:
    """A ball predicted over the paddle's edge hits the rim: its result says nothing about the
    face, so the learner ignores the record."""
    records = _records(30)
    rim = HitRecord(HitState(2, (0.0, 0.22), (0.0, 0.0, -4.6)), TARGET, TARGET,
                    (1.5, -0.8, 0.4))
    clean = make_learner(name).fit(records)
    dirty = make_learner(name).fit(records[:15] + [rim] + records[15:])
    state = records[0].state
    np.testing.assert_array_equal(clean.propose_aim(TARGET, state),
                                  dirty.propose_aim(TARGET, state))


@pytest.mark.parametrize("name", ["lwr", "gp", "sweetspot"])
def test_memory_learners_fit_is_their_updates_to_the_bit(name: str) -> None:
    """``evaluate``, ``compare`` and ``curve`` rebuild a session's learner with ``fit``: it
    must be the learner that practised. lwr's and gp's ``fit`` tuned once on all the records,
    where their updates had tuned on the schedule's last count and refreshed since (gp on 12
    records: other state variables, aims up to 31 mm apart)."""
    from juggler.learning import make_learner
    from juggler.learning.memory import last_tuning

    # 10, then each 25 % more: 13, 17, 22, 28, 35, 44, 55, 69
    assert [last_tuning(n, 10) for n in (9, 10, 12, 13, 16, 17, 70)] == [0, 10, 10, 13, 13,
                                                                         17, 69]
    probes = [HitState(2, (x, y), (0.05, -0.1, -4.6))
              for x, y in np.random.default_rng(9).uniform(-0.15, 0.15, (12, 2))]
    for n in (12, 30):
        records = _records(n, noise_m=0.005, seed=n)
        fitted = make_learner(name).fit(records)
        updated = make_learner(name)
        for record in records:
            updated.update(record)
        assert getattr(fitted, "tuned_at_", None) == getattr(updated, "tuned_at_", None)
        np.testing.assert_array_equal(
            [fitted.propose_aim(TARGET, s) for s in probes],
            [updated.propose_aim(TARGET, s) for s in probes])


def test_sweetspot_hands_its_base_a_child_of_its_generator() -> None:
    """As ByHitIndex does: a base that draws random numbers drew default_rng(0)'s in every
    run of every seed."""
    from juggler.learning import make_learner

    learner = make_learner("sweetspot", base="rls")
    learner.rng = np.random.default_rng(np.random.SeedSequence(5))
    (child,) = np.random.default_rng(np.random.SeedSequence(5)).spawn(1)
    assert learner.base.rng.random() == child.random()
    assert learner.base.rng.random() != np.random.default_rng(0).random()


def test_lwr_reset_forgets_the_last_fit_memory() -> None:
    from juggler.learning import make_learner

    learner = make_learner("lwr").fit(_records(30, noise_m=0.005))
    assert learner.memory_z_ is not None
    learner.reset()
    assert learner.memory_z_ is None and learner.memory_v_ is None and not learner.is_fitted


def test_forward_selection_wants_a_gain_beyond_chance(monkeypatch) -> None:
    """A candidate whose mean gain passes the 3 % tolerance but lies within twice its
    standard error over the records is not taken in; a consistent gain is."""
    n = 40
    base = np.full(n, 1.0)
    steady = base * 0.5                                  # every record gains 0.5
    noisy = base - 0.05 + 0.5 * (-1.0) ** np.arange(n)   # mean gain 0.05, spread 0.5
    table = {(): base, ("x",): steady, ("vz",): noisy, ("x", "vz"): steady - (base - noisy)}

    def cv_error(names):
        shares = table[tuple(names)]
        return float(np.mean(shares)), shares

    assert F.forward_selection(cv_error, ["vz"]) == ([], pytest.approx(1.0))
    assert F.forward_selection(cv_error, ["x", "vz"])[0] == ["x"]
    # The same gain is taken in by the tolerance alone: the check can fail.
    monkeypatch.setattr(F, "FORWARD_STANDARD_ERRORS", 0.0)
    assert F.forward_selection(cv_error, ["vz"])[0] == ["vz"]


def test_each_records_share_of_the_cv_error_averages_to_it(monkeypatch) -> None:
    """What forward selection weighs a gain's standard error on: per record shares whose mean
    is the error the learner reports, for every variable set it tries."""
    seen = []
    select = F.forward_selection

    def spy(cv_error, candidates):
        def tried(names):
            error, shares = cv_error(names)
            seen.append((error, np.asarray(shares)))
            return error, shares
        return select(tried, candidates)

    monkeypatch.setattr(F, "forward_selection", spy)
    records = _records(40, noise_m=0.01)
    for learner in (LocallyWeightedRegressionLearner(), RecursiveLeastSquaresLearner(
            select_at=40), GaussianProcessLearner()):
        seen.clear()
        learner.fit(records)
        assert len(seen) > 6, type(learner).__name__   # the empty set, then candidates
        for error, shares in seen:
            assert shares.ndim == 1 and 30 <= shares.size <= len(records)
            assert np.mean(shares) == pytest.approx(error, rel=1e-12)


@pytest.mark.parametrize(("call", "named"), [
    (lambda s: predicted_result(TARGET, s, drag_per_m=-1.0), "drag_per_m"),
    (lambda s: predicted_result(TARGET, s, ball_mass_kg=math.nan), "ball_mass_kg"),
    (lambda s: predicted_result(TARGET, s, response_restitution=0.0), "response_restitution"),
    (lambda s: model_jacobian(TARGET, s, drag_per_m=-1.0), "drag_per_m"),
])
def test_the_model_chains_helpers_name_a_bad_argument(call, named) -> None:
    state = HitState(2, (0.0, 0.0), (0.0, 0.0, -4.4))
    with pytest.raises(ValueError, match=f"'{named}'"):
        call(state)


@pytest.mark.parametrize(("keywords", "named"), [
    ({"inertia_kgm2": 0.0}, "inertia_kgm2"), ({"ball_mass_kg": -0.07}, "ball_mass_kg"),
    ({"contact_s": math.inf}, "contact_s"), ({"lever_m": math.nan}, "lever_m"),
])
def test_the_recoil_names_a_bad_argument(keywords, named) -> None:
    from juggler.robot.sensitivity import recoiled_restitution

    arguments = {"ball_mass_kg": 0.07, "lever_m": 0.75, "inertia_kgm2": 3.29} | keywords
    with pytest.raises(ValueError, match=f"'{named}'"):
        recoiled_restitution(0.8, **arguments)
