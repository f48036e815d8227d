"""The learner contract, checked on every registered learner (derived from ``LEARNERS``, so a
new learner is covered by adding it to the registry), and learners named by import path."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from juggler.learning import (
    LEARNERS,
    ContractError,
    HitRecord,
    HitState,
    Learner,
    LearnerSpecError,
    NotFittedError,
    TooFewRecordsError,
    describe_learner,
    learner_class,
    learner_from_description,
    make_learner,
    parse_params,
)

TARGET = (0.0, 0.0, 1.0)


def _records(n: int = 40) -> list[HitRecord]:
    """Hits 1, 2, 1, 2, ... spread over the paddle with a smooth error."""
    rng = np.random.default_rng(3)
    records = []
    for k, (x, y) in enumerate(rng.uniform(-0.2, 0.2, size=(n, 2))):
        state = HitState(1 + k % 2, (x, y), (0.0, 0.0, -5.0))
        result = (0.1 + 0.2 * x, -0.1 + 0.3 * y, 1.1 + 0.2 * x * y)
        records.append(HitRecord(state, TARGET, TARGET, result))
    return records


@pytest.fixture(params=sorted(LEARNERS))
def name(request) -> str:
    return request.param


def test_contract_every_learner_builds_without_parameters(name: str) -> None:
    learner = make_learner(name)
    assert isinstance(learner, LEARNERS[name]) and isinstance(learner, Learner)
    assert learner.name == name


def test_contract_update_fit_reset_return_self(name: str) -> None:
    learner = make_learner(name)
    records = _records()
    assert learner.update(records[0]) is learner
    assert learner.fit(records) is learner
    assert learner.reset() is learner


def test_contract_fit_minimum_is_what_fit_accepts(name: str) -> None:
    """``fit`` takes ``fit_minimum`` records (one of each hit index at least) and refuses
    fewer with TooFewRecordsError, a ValueError; 0 means any number, none included."""
    learner = make_learner(name)
    n = learner.fit_minimum
    assert isinstance(n, int) and n >= 0
    records = _records()
    assert learner.fit(records[:max(n, 2)]) is learner
    if n > 0:
        with pytest.raises(TooFewRecordsError, match=f"at least {n}"):
            learner.fit(records[:n - 1])
        assert issubclass(TooFewRecordsError, ValueError)
    else:
        assert learner.fit([]) is learner


def test_contract_fit_minimum_of_the_polynomial_and_what_wraps_it() -> None:
    assert make_learner("polynomial").fit_minimum == 6
    assert make_learner("polynomial", min_records=9).fit_minimum == 9
    assert make_learner("sweetspot", base="polynomial").fit_minimum == 6


def test_contract_proposes_a_finite_aim_or_says_not_fitted(name: str) -> None:
    """Before data: an aim of shape (3,) or NotFittedError; after fitting on 40 hits: an aim
    for every state, and ``is_fitted``."""
    learner = make_learner(name)
    state = HitState(1, (0.05, -0.05), (0.0, 0.0, -5.0))
    try:
        aim = learner.propose_aim(TARGET, state)
        assert learner.is_fitted
    except NotFittedError:
        assert not learner.is_fitted
    else:
        assert aim.shape == (3,) and np.all(np.isfinite(aim))
    learner.fit(_records())
    assert learner.is_fitted
    for hit in (1, 2, 7):
        aim = learner.propose_aim(TARGET, HitState(hit, (0.05, -0.05), (0.0, 0.0, -5.0)))
        assert aim.shape == (3,) and np.all(np.isfinite(aim))


def test_contract_fit_forgets_then_learns(name: str) -> None:
    """``fit(records)`` on a used learner equals ``fit(records)`` on a fresh one."""
    records = _records()
    used = make_learner(name).fit(_records(12)[::-1])
    fresh = make_learner(name)
    used.fit(records)
    fresh.fit(records)
    state = HitState(2, (0.1, 0.1), (0.0, 0.0, -4.0))
    np.testing.assert_array_equal(used.propose_aim(TARGET, state),
                                  fresh.propose_aim(TARGET, state))


def test_contract_description_is_json_and_rebuilds_the_learner(name: str) -> None:
    learner = make_learner(name)
    description = describe_learner(learner)
    assert json.loads(json.dumps(description)) == description
    rebuilt = learner_from_description(description)
    assert type(rebuilt) is type(learner)
    assert describe_learner(rebuilt) == description


def test_by_hit_index_takes_learner_names() -> None:
    learner = make_learner("by_hit_index", **parse_params(["first=constant",
                                                            "rest=polynomial"]))
    assert describe_learner(learner) == {
        "learner": "by_hit_index",
        "params": {"first": describe_learner(make_learner("constant")),
                   "rest": describe_learner(make_learner("polynomial"))}}


def test_parse_params_reads_toml_values_and_bare_words() -> None:
    assert parse_params(["min_records=10", "rate=0.5", "flag=true", "v=[0.1, 0, 0]",
                         "first=constant"]) == {
        "min_records": 10, "rate": 0.5, "flag": True, "v": [0.1, 0, 0], "first": "constant"}
    with pytest.raises(LearnerSpecError, match="expected KEY=VALUE"):
        parse_params(["min_records"])
    with pytest.raises(LearnerSpecError, match="given twice"):
        parse_params(["a=1", "a=2"])


def test_bad_parameter_value_is_one_clear_error() -> None:
    with pytest.raises(LearnerSpecError, match="Learner 'polynomial': .*min_records"):
        make_learner("polynomial", min_records=2)


USER_LEARNER = textwrap.dedent('''
    import numpy as np
    from juggler.learning import Learner

    class RunningCorrection(Learner):
        name = "running_correction"
        def __init__(self, rate=0.5):
            self.rate = rate
            self.reset()
        def reset(self):
            self.delta_ = np.zeros(3)
            return self
        def update(self, record):
            self.delta_ += self.rate * (np.subtract(record.result, record.target))
            return self
        is_fitted = True
        def propose_aim(self, target, state):
            return np.asarray(target, dtype=float) - self.delta_

    class NotALearner:
        pass

    class KeepsNoRate(RunningCorrection):
        def __init__(self, rate=0.5):
            self.reset()

    class TakesAnything(RunningCorrection):
        def __init__(self, **options):
            self.options = options
            self.rate = options.get("rate", 0.5)
            self.reset()
        def get_params(self):
            return dict(self.options)

    class ForgetsItsOptions(RunningCorrection):
        def __init__(self, **options):
            self.rate = options.get("rate", 0.5)
            self.reset()

    class NoTarget(RunningCorrection):
        def propose_aim(self, state):
            return np.zeros(3)

    class UpdateTakesTwo(RunningCorrection):
        def update(self, record, extra):
            return self

    class Locked(RunningCorrection):
        def __init__(self, rate=0.5):
            import threading
            self.rate = rate
            self.lock_ = threading.Lock()
            self.reset()

    class ShiftsTheTarget(RunningCorrection):
        def propose_aim(self, target, state):
            target -= 0.01
            return target

    class Explorer(RunningCorrection):
        def propose_aim(self, target, state):
            return np.asarray(target, dtype=float) + self.rng.normal(0.0, 0.01, 3)
''')


def test_user_learner_from_a_file_and_a_module(tmp_path, monkeypatch) -> None:
    path = tmp_path / "my_learner.py"
    path.write_text(USER_LEARNER)
    learner = make_learner(f"{path}:RunningCorrection", rate=0.25)
    learner.update(_records(1)[0])
    assert learner.propose_aim(TARGET, _records(1)[0].state).shape == (3,)
    description = describe_learner(learner)
    assert description == {"learner": f"{path}:RunningCorrection", "params": {"rate": 0.25}}
    assert type(learner_from_description(description)).__name__ == "RunningCorrection"
    monkeypatch.syspath_prepend(str(tmp_path))
    by_module = make_learner("my_learner:RunningCorrection")
    assert describe_learner(by_module)["learner"] == "my_learner:RunningCorrection"


def test_user_learner_errors_name_the_problem(tmp_path) -> None:
    path = tmp_path / "my_learner.py"
    path.write_text(USER_LEARNER)
    with pytest.raises(LearnerSpecError, match="Unknown learner 'bogus'. Valid names: 'none'"):
        learner_class("bogus")
    with pytest.raises(LearnerSpecError, match="no file"):
        learner_class(f"{tmp_path}/missing.py:X")
    with pytest.raises(LearnerSpecError, match="has no class 'Missing'"):
        learner_class(f"{path}:Missing")
    with pytest.raises(LearnerSpecError, match="np in .* is a module, not a class"):
        learner_class(f"{path}:np")
    with pytest.raises(LearnerSpecError, match="does not follow the learner contract"):
        learner_class(f"{path}:NotALearner")
    with pytest.raises(LearnerSpecError, match="cannot import no_such_module_here"):
        learner_class("no_such_module_here:X")


def test_user_learner_that_keeps_no_parameter_is_refused_when_built(tmp_path) -> None:
    """Its runs would be recorded with its parameters: refused at once by name, not with a
    TypeError after the runs; a learner taking **options takes any parameter."""
    path = tmp_path / "my_learner.py"
    path.write_text(USER_LEARNER)
    with pytest.raises(LearnerSpecError, match="KeepsNoRate keeps no attribute rate"):
        make_learner(f"{path}:KeepsNoRate")
    anything = make_learner(f"{path}:TakesAnything", rate=0.1, flavour="x")
    assert anything.get_params() == {"rate": 0.1, "flavour": "x"}
    with pytest.raises(LearnerSpecError, match="takes no parameter flavour. It takes: rate"):
        make_learner(f"{path}:RunningCorrection", flavour="x")


def test_contract_malformed_names_and_descriptions_are_spec_errors() -> None:
    """Stored sessions are rebuilt through learner_from_description: anything that is not
    describe_learner's output is refused by name, not with a KeyError from inside."""
    for bad in ({}, {"learner": "rls", "params": None}, "rls", None):
        with pytest.raises(LearnerSpecError, match="A learner description is"):
            learner_from_description(bad)
    for bad in (None, LEARNERS["none"]):
        with pytest.raises(LearnerSpecError, match="A learner is named by a string"):
            make_learner(bad)


def test_parse_params_refuses_python_spellings() -> None:
    """Read as text, ``False`` would be a true string and ``.5`` no number: refused, naming
    TOML's spellings; a bare word is still a string."""
    assert parse_params(["x=true_ish", "y=my.py:Class"]) == {"x": "true_ish", "y": "my.py:Class"}
    # Lowercase none is the no-learning learner's name (by_hit_index's first=none): text.
    assert parse_params(["first=none", "base=none"]) == {"first": "none", "base": "none"}
    for text in ("False", "TRUE", "None", "NONE", "nOne", ".5", "5.", "(0.1, 0, 0)",
                 "[.1, 0, 0]"):
        with pytest.raises(LearnerSpecError, match=r"not a TOML value \(write booleans as "
                                                    "true or false"):
            parse_params([f"x={text}"])


def test_user_learner_that_cannot_be_called_or_copied_is_refused_when_named(tmp_path) -> None:
    """A method juggler cannot call as it does, a learner that cannot be copied (every run
    starts from a copy) and parameters taken by **options that get_params does not give back
    (a stored session could not rebuild it) are refused in one line when the learner is
    named, not by a traceback from inside a run."""
    path = tmp_path / "my_learner.py"
    path.write_text(USER_LEARNER)
    with pytest.raises(LearnerSpecError, match=r"NoTarget.propose_aim\(self, state\) cannot "
                                                r"be called as propose_aim\(target, state\)"):
        learner_class(f"{path}:NoTarget")
    with pytest.raises(LearnerSpecError, match=r"update\(self, record, extra\) cannot be "
                                                r"called as update\(record\)"):
        learner_class(f"{path}:UpdateTakesTwo")
    with pytest.raises(LearnerSpecError, match=r"Locked' cannot be copied \(TypeError: cannot "
                                                r"pickle '_thread.lock' object\): every run"):
        make_learner(f"{path}:Locked")
    with pytest.raises(LearnerSpecError, match=r"takes flavour through \*\*options but its "
                                                r"get_params\(\) does not return them"):
        make_learner(f"{path}:ForgetsItsOptions", flavour="x")
    assert make_learner(f"{path}:ForgetsItsOptions").get_params() == {}


def test_a_learner_gets_a_read_only_target(tmp_path) -> None:
    """Changing the target in place would change the run's task for every later hit."""
    from juggler.experiments.runner import choose_aim

    path = tmp_path / "my_learner.py"
    path.write_text(USER_LEARNER)
    target = np.array(TARGET)
    with pytest.raises(ContractError, match=r"ShiftsTheTarget broke the contract: "
                       r"propose_aim changed the target in place \(numpy: .*read-only"):
        choose_aim(make_learner(f"{path}:ShiftsTheTarget"), target, _records(1)[0].state)
    assert target.tolist() == list(TARGET)


def test_a_learner_draws_from_its_runs_generator(tmp_path) -> None:
    """``Learner.rng``: default_rng(0) before any run; set from the run's seed by the runner
    (the same draws for the same run seed, others for another); ByHitIndex hands each part a
    child of its own."""
    from juggler.experiments.runner import seed_learner

    path = tmp_path / "my_learner.py"
    path.write_text(USER_LEARNER)
    explorer = make_learner(f"{path}:Explorer")
    assert explorer.rng.random() == np.random.default_rng(0).random()
    state = _records(1)[0].state
    draws = []
    for key in ((3,), (3,), (4,)):
        seed_learner(explorer, np.random.SeedSequence(7, spawn_key=key))
        draws.append(explorer.propose_aim(TARGET, state).tolist())
    assert draws[0] == draws[1] != draws[2]
    seed_learner(explorer, np.random.SeedSequence(7, spawn_key=(3,)))
    expected = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(3, 3)))
    assert explorer.rng.random() == expected.random()
    both = make_learner("by_hit_index", first=make_learner(f"{path}:Explorer"),
                        rest=make_learner(f"{path}:Explorer"))
    seed_learner(both, np.random.SeedSequence(1))
    assert both.first.rng.random() != both.rest.rng.random()


def test_a_learner_that_cannot_be_found_again_says_where_to_put_it() -> None:
    """A class from a script (__main__) or a module not on the path: the refusal says what
    to do, as evaluate meets it for a stored session."""
    with pytest.raises(LearnerSpecError, match=r"defined in the script that practised "
                                                r"\(__main__\).*file.py:Class"):
        learner_class("__main__:InlineLearnerNotHere")
    with pytest.raises(LearnerSpecError, match="cannot import no_such_module_here: "
                                                "ModuleNotFoundError.*PYTHONPATH"):
        learner_class("no_such_module_here:X")
