"""Stability of iterative learning: a linear toy problem where convergence is provable, the step
rule, the Jacobian estimate, and a short run on the ideal world."""

from __future__ import annotations

import numpy as np
import pytest

from juggler.learning import (
    ConstantCorrectionLearner,
    HitRecord,
    HitState,
    NewtonCorrectionLearner,
    RecursiveLeastSquaresLearner,
)
from juggler.learning.registry import make_learner
from juggler.learning.stability import (
    DETERMINED_FACTOR,
    ITERATIVE,
    estimate_jacobian,
    iteration_matrix,
    learner_gain,
    session_rho,
    session_stability,
    spectral_radius,
    stability_report,
    stable_damping,
)

TARGET = np.array([0.0, 0.0, 1.0])
STATE = HitState(2, (0.0, 0.0), (0.0, 0.0, -4.4))
J_TRUE = np.array([[1.3, 0.2, 0.0], [-0.1, 0.8, 0.05], [0.0, 0.1, 1.1]])
OFFSET = np.array([0.12, -0.2, 0.15])


def _toy_hit(learner, state: HitState = STATE) -> HitRecord:
    """result = J_true aim + b: a linear world without noise."""
    aim = learner.propose_aim(TARGET, state)
    result = J_TRUE @ aim + OFFSET
    return HitRecord(state, tuple(TARGET), tuple(aim), tuple(result))


def _errors(learner, iterations: int) -> np.ndarray:
    errors = []
    for _ in range(iterations):
        record = _toy_hit(learner)
        errors.append(record.error)
        learner.update(record)
    return np.array(errors)


@pytest.mark.parametrize("alpha", [1.0, 0.6, 0.3])
def test_stability_newton_with_the_true_jacobian_converges_at_rate_one_minus_alpha(
        monkeypatch, alpha: float) -> None:
    """With ``J_m = J_true``: ``e_{n+1} = (1 - α) e_n`` exactly, and ρ(I - J G) = |1 - α|."""
    monkeypatch.setattr("juggler.learning.newton._model_jacobian",
                        lambda trials, fallback, **_: J_TRUE)
    learner = NewtonCorrectionLearner(damping=alpha)
    errors = _errors(learner, 6)
    norms = np.linalg.norm(errors, axis=1)
    if alpha == 1.0:
        assert norms[1] < 1e-12  # one Newton step on a linear problem
    else:
        np.testing.assert_allclose(norms[1:] / norms[:-1], 1.0 - alpha, rtol=1e-9)
    rho = spectral_radius(iteration_matrix(learner_gain(learner, STATE), J_TRUE))
    assert rho == pytest.approx(abs(1.0 - alpha), abs=1e-12)


def test_stability_constant_correction_rate_is_the_spectral_radius_of_i_minus_j() -> None:
    """The paper's eq. 6 (G = I): errors shrink as (I - J_true)^n, rate ρ(I - J_true)."""
    learner = ConstantCorrectionLearner()
    errors = _errors(learner, 25)
    m = iteration_matrix(learner_gain(learner), J_TRUE)
    np.testing.assert_allclose(errors[1:], errors[:-1] @ m.T, atol=1e-12)
    rho = spectral_radius(m)
    assert 0.2 < rho < 1.0
    observed = (np.linalg.norm(errors[-1]) / np.linalg.norm(errors[-11])) ** (1 / 10)
    assert observed == pytest.approx(rho, rel=0.05)


def test_stability_constant_correction_diverges_when_rho_exceeds_one() -> None:
    j = 2.5 * np.eye(3)  # overshoots: 1 - 2.5 = -1.5
    learner = ConstantCorrectionLearner()
    errors = []
    for _ in range(6):
        aim = learner.propose_aim(TARGET, STATE)
        record = HitRecord(STATE, tuple(TARGET), tuple(aim), tuple(j @ aim + OFFSET))
        errors.append(np.linalg.norm(record.error))
        learner.update(record)
    assert spectral_radius(iteration_matrix(np.eye(3), j)) == pytest.approx(1.5)
    assert errors[-1] > 5 * errors[0]


def test_stability_step_rule_meets_the_bound_where_eq6_diverges() -> None:
    """ρ(I - J) = 1.5 for J = 2.5 I; the rule's α gives ρ <= ρ_max, and the damped
    Newton learner with that α converges on the toy problem."""
    j = 2.5 * np.eye(3)
    choice = stable_damping(j, rho_max=0.5)
    assert choice.meets_bound and choice.rho <= 0.5
    # Smallest α with |1 - 2.5 α| <= 0.5: α = 0.2.
    assert choice.damping == pytest.approx(0.2, abs=1e-3)
    learner = NewtonCorrectionLearner(damping=choice.damping, jacobian="identity")
    norms = []
    for _ in range(8):
        aim = learner.propose_aim(TARGET, STATE)
        record = HitRecord(STATE, tuple(TARGET), tuple(aim), tuple(j @ aim + OFFSET))
        norms.append(np.linalg.norm(record.error))
        learner.update(record)
    np.testing.assert_allclose(np.array(norms[1:]) / norms[:-1], choice.rho, rtol=1e-3)


def test_stability_step_rule_reports_an_unreachable_bound() -> None:
    # Eigenvalues 0.1 and 3 of J: no α <= 1 contracts both by 0.5.
    choice = stable_damping(np.diag([0.1, 3.0, 1.0]), rho_max=0.5)
    assert not choice.meets_bound and choice.rho < 1.0
    with pytest.raises(ValueError, match="'rho_max' parameter must be in \\(0, 1\\)"):
        stable_damping(np.eye(3), rho_max=1.5)


def test_stability_jacobian_estimate_recovers_the_toy_jacobian() -> None:
    rng = np.random.default_rng(0)
    records = []
    for _ in range(40):
        x, y = rng.uniform(-0.2, 0.2, size=2)
        state = HitState(2, (x, y), (0.0, 0.0, -4.4))
        aim = TARGET + rng.normal(0.0, 0.05, size=3)
        result = J_TRUE @ aim + OFFSET + np.array([0.3 * x, -0.2 * y, 0.1 * x])
        records.append(HitRecord(state, tuple(TARGET), tuple(aim), tuple(result)))
    plain = estimate_jacobian(records, prior_weight=0.0)
    np.testing.assert_allclose(plain.matrix, J_TRUE, atol=1e-9)
    shrunk = estimate_jacobian(records)
    assert np.abs(shrunk.matrix - J_TRUE).max() < 0.1
    # Aims that never vary: the data say nothing, so the prior decides.
    still = [HitRecord(r.state, r.target, tuple(TARGET), r.result) for r in records]
    np.testing.assert_allclose(estimate_jacobian(still).matrix, np.eye(3), atol=1e-9)
    with pytest.raises(ValueError, match=r"do not determine J \(the aims do not vary along"):
        estimate_jacobian(still, prior_weight=0.0)
    # Aims that vary, but fewer records than the state's terms can tell them from.
    with pytest.raises(ValueError, match=r"the aims vary, but 5 state terms can explain"):
        estimate_jacobian(records[:6], prior_weight=0.0)
    without_state = estimate_jacobian(records[:6], prior_weight=0.0, state_terms=False)
    assert without_state.matrix.shape == (3, 3)


def test_stability_newton_rho_max_adapts_the_damping(monkeypatch) -> None:
    """With ``rho_max`` the Newton learner sets its α from the J it estimates from its records
    (aims varied by the learning itself): the estimated ρ(I - α J_est J_m⁻¹) <= rho_max."""
    learner = NewtonCorrectionLearner(jacobian="identity", rho_max=0.5,
                                      per_hit_index=False)
    rng = np.random.default_rng(1)
    for _ in range(30):
        aim = learner.propose_aim(TARGET, STATE) + rng.normal(0.0, 0.02, size=3)
        result = 2.5 * aim + OFFSET
        learner.update(HitRecord(STATE, tuple(TARGET), tuple(aim), tuple(result)))
    # The estimate is shrunk a little toward the J the learner uses (the identity), so α comes
    # out a little above the exact 0.2; the true ρ stays within the bound. These records do
    # not yet determine J by stability's criterion (it is partly the prior's), and the
    # damping is adapted all the same: a fixed α of 1 would diverge here (ρ = 1.5).
    assert not estimate_jacobian(learner.records_[0], prior=np.eye(3)).determined
    assert 0.2 <= learner.dampings_[0] <= 0.25
    report = stability_report(learner, learner.records_[0], jacobian=2.5 * np.eye(3))
    assert report.rho <= 0.5


def test_stability_rls_gain_is_a_share_of_the_needed_change() -> None:
    learner = RecursiveLeastSquaresLearner(features=["x", "y"], forgetting=0.95)
    g0 = learner.gain_at(STATE)
    assert 0.0 < g0 < 1.0
    for _ in range(50):
        learner.update(_toy_hit(learner))
    g = learner.gain_at(STATE)
    # Forgetting keeps the gain from vanishing: P settles at 1 - λ along the visited
    # direction, so g = (1 - λ) / (λ + 1 - λ) = 1 - λ.
    assert g == pytest.approx(0.05, rel=0.1)  # 50 hits: P nearly settled
    gain = learner_gain(learner, STATE)
    np.testing.assert_allclose(gain, g * np.eye(3))
    assert learner_gain(object()) is None


def test_rls_covariance_stays_bounded_in_a_direction_no_hit_excites() -> None:
    """Hits all at one contact y: the y feature is never excited, and without the wind-up
    guard P would grow by 1/λ a hit there (0.98^-400 ~ 3200 times its prior); the guard keeps
    every eigenvalue within WINDUP_LIMIT / δ, and the excited directions still learn."""
    from juggler.learning.rls import WINDUP_LIMIT

    learner = RecursiveLeastSquaresLearner(features=["x", "y"], forgetting=0.98, ridge=1.0)
    rng = np.random.default_rng(0)
    for _ in range(400):
        state = HitState(2, (float(rng.uniform(-0.1, 0.1)), 0.0), (0.0, 0.0, -4.4))
        learner.update(_toy_hit(learner, state))
    values = np.linalg.eigvalsh(learner.covariance_)
    assert values.max() <= WINDUP_LIMIT / learner.ridge * (1.0 + 1e-9)
    assert values.max() > 0.5 * WINDUP_LIMIT  # the guard was needed: it is at its limit
    assert np.abs(_toy_hit(learner, STATE).error).max() < 0.01


WORLD = "ideal"


def test_stability_ideal_world_short_run_does_not_determine_rho(lab) -> None:
    """On the ideal world, a few hits juggled with online Newton learning: its aims barely
    move (the world is what the models assume), so they cannot tell J from the identity
    prior, and no ρ is given for any iterative learner (it would be the prior's: 0 for
    the constant correction, whatever the world)."""
    from juggler.experiments.runner import run_episode

    learner = NewtonCorrectionLearner(damping=0.5)
    run = run_episode(lab, learner, seed=3, max_hits=6, online_learning=True)
    records = run.records(from_hit=1)
    assert len(records) >= 4
    estimate = estimate_jacobian(records)
    assert not estimate.determined
    assert estimate.aim_information_m2 < DETERMINED_FACTOR * estimate.prior_weight_m2
    reports = session_stability(records, [make_learner(name) for name in ITERATIVE])
    assert len(reports) == 3  # one per iterative learner (constant, newton, rls)
    assert len({r.learner for r in reports}) == 3, [r.learner for r in reports]
    for report in reports:
        assert report.rho is None and report.determined is False, report
    report = stability_report(learner, records)
    assert report.converges is None and report.to_dict()["determined"] is False
    assert report.to_dict()["n_records"] == len(records)
    assert session_rho(learner, records) is None
    # The robot's model chain agrees with the ideal world's: the J it predicts is near I.
    np.testing.assert_allclose(learner.jacobians_[1], np.eye(3), atol=0.1)


def _synthetic_records(aims: np.ndarray, jacobian: np.ndarray, *, seed: int) -> list:
    """One record per aim, result = J aim + 1 cm noise, contacts scattered on the face."""
    rng = np.random.default_rng(seed)
    return [HitRecord(HitState(2, tuple(rng.uniform(-0.1, 0.1, 2)), (0.0, 0.0, -4.4)),
                      tuple(TARGET), tuple(aim), tuple(jacobian @ aim + rng.normal(0.0, 0.01, 3)))
            for aim in aims]


def test_stability_rho_only_where_the_aims_determine_j() -> None:
    """Aims spread in every direction (10 cm, 60 records): J is the data's (within 5 % of the
    true 2.3 I) and ρ(I - J) of the constant correction is the true 1.3, does not converge.
    The same J with aims on a line through the target (two iterations' worth): undetermined,
    and no ρ (from the prior it would read 0.88 and 'converges')."""
    true_j = 2.3 * np.eye(3)
    rng = np.random.default_rng(7)
    spread = _synthetic_records(np.array(TARGET) + rng.normal(0.0, 0.1, (60, 3)), true_j,
                                seed=1)
    estimate = estimate_jacobian(spread)
    assert estimate.determined
    np.testing.assert_allclose(estimate.matrix, true_j, atol=0.12)
    constant = make_learner("constant")
    assert session_rho(constant, spread) == pytest.approx(1.3, abs=0.12)
    line = np.array(TARGET) + np.outer(np.repeat([0.0, 1.0], 30), [0.1, -0.2, -0.1])
    on_a_line = _synthetic_records(line, true_j, seed=2)
    assert not estimate_jacobian(on_a_line).determined
    assert estimate_jacobian(on_a_line).aim_information_m2 < 1e-12
    assert session_rho(constant, on_a_line) is None


def test_stability_gain_is_each_learners_own_and_only_the_iterations_have_one() -> None:
    """``learner_gain`` asks the learner (``Learner.iteration_gain``): the iterative learners
    answer with a 3 x 3 gain, every other registered learner (and by_hit_index over two
    learners without one) with None."""
    from juggler.learning import LEARNERS, ByHitIndex

    for name in LEARNERS:
        gain = learner_gain(make_learner(name), STATE)
        if name in ITERATIVE:
            assert gain is not None and gain.shape == (3, 3), name
            assert np.all(np.isfinite(gain)), name
        else:
            assert gain is None, name
    np.testing.assert_array_equal(learner_gain(make_learner("constant")), np.eye(3))
    newton = ByHitIndex(first=make_learner("polynomial"), rest=NewtonCorrectionLearner(damping=0.4))
    assert learner_gain(newton, HitState(1, (0.0, 0.0), (0.0, 0.0, -5.4))) is None
    np.testing.assert_allclose(learner_gain(newton, STATE), 0.4 * np.eye(3))


def test_stability_a_learners_bad_gain_is_a_contract_error_naming_it() -> None:
    """A learner of one's own whose iteration_gain returns no 3 x 3 finite matrix is told so
    by name, not met by numpy's broadcasting error deep in the spectral radius."""
    from juggler.learning.base import ContractError

    for bad in ([1.0, 2.0, 3.0], np.full((3, 3), np.nan), "fast"):
        learner = ConstantCorrectionLearner()
        learner.iteration_gain = lambda state, bad=bad: bad
        with pytest.raises(ContractError, match="ConstantCorrectionLearner broke the contract: "
                                                "its gain .iteration_gain's return."):
            learner_gain(learner)


def test_compare_convergence_lines_count_only_the_sessions_with_a_rho() -> None:
    """compare.md's convergence section: per learner and world, the range of ρ over the
    sessions that have one, and how many are below 1; a learner with none is left out."""
    from juggler.experiments.compare import CompareEntry, convergence_lines

    def entry(learner: str, seed: int, rho: float | None) -> CompareEntry:
        return CompareEntry(learner=learner, world="lab1989", seed=seed, practice_hits=60,
                            practice_runs=3, run_hits=(5,), max_hits=10, mean_hits=5.0,
                            median_hits=5.0, ci95=None, capped_runs=0, store="s.db", rho=rho)

    entries = [entry("constant", 0, 0.24), entry("constant", 1, 1.3), entry("constant", 2, None),
               entry("polynomial", 0, None)]
    assert convergence_lines(entries) == [
        "constant on lab1989: ρ(I - J G) 0.24-1.30 over 2 sessions, 1 below 1"]


@pytest.mark.parametrize(("call", "named"), [
    (lambda: stable_damping(np.eye(3), np.zeros((3, 3))), "'model_jacobian' argument must be an "
     "invertible"),
    (lambda: stable_damping(np.full((3, 3), np.nan)), "'jacobian' argument must be a 3 x 3"),
    (lambda: stable_damping(np.eye(2)), r"shape \(2, 2\)"),
    (lambda: stable_damping(np.eye(3), rho_max="0.5"), "'rho_max' parameter"),
    (lambda: estimate_jacobian([HitRecord(STATE, tuple(TARGET), tuple(TARGET), tuple(TARGET))],
                               prior=np.eye(2)), r"(?s)'prior' argument .*shape \(2, 2\)"),
])
def test_stability_helpers_name_a_bad_argument(call, named) -> None:
    with pytest.raises(ValueError, match=named):
        call()


def test_stability_negative_prior_weight_is_refused() -> None:
    records = [HitRecord(STATE, tuple(TARGET), tuple(TARGET), tuple(TARGET))]
    with pytest.raises(ValueError, match="'prior_weight' parameter"):
        estimate_jacobian(records, prior_weight=-1.0)
