"""What ``juggler learners`` tells a user about each learner, and two contract details a
user of the registry relies on: a scheduled learner's practice minimum, and the automatic
choice of state variables leaving out those that never varied."""

from __future__ import annotations

import inspect
import json

import numpy as np
from click.testing import CliRunner

from juggler.cli import main
from juggler.learning import HitRecord, HitState, make_learner
from juggler.learning import features as F
from juggler.learning.registry import LEARNERS, learner_catalogue, parameter_help

TARGET = (0.0, 0.0, 1.0)


def test_every_learner_parameter_has_its_meaning_in_the_catalogue() -> None:
    """Each constructor parameter of every registered learner has a text from its class's
    numpydoc ``Parameters`` section (a parameter added undocumented fails here)."""
    for entry in learner_catalogue():
        signature = inspect.signature(LEARNERS[entry["name"]].__init__)
        names = [n for n in signature.parameters if n != "self"]
        assert list(entry["parameter_help"]) == names == list(entry["parameters"])
        for name, text in entry["parameter_help"].items():
            assert len(text) > 10, (entry["name"], name, text)
    newton = next(e for e in learner_catalogue() if e["name"] == "newton")
    assert "(0, 1]" in newton["parameter_help"]["damping"]
    assert "arXiv:2606.16978" in newton["source"]


def test_parameter_help_reads_a_numpydoc_section_and_stops_at_the_next() -> None:
    doc = ("Summary.\n\nParameters\n----------\nalpha : float\n    First line,\n    second"
           " line.\nbeta\n    Beta's text.\n\nAttributes\n----------\ngamma_\n    Not a"
           " parameter.\n")
    assert parameter_help(doc) == {"alpha": "First line, second line.", "beta": "Beta's text."}
    assert parameter_help("No sections here.") == {}


def test_cli_learners_name_shows_one_learner_with_its_parameters() -> None:
    runner = CliRunner()
    text = runner.invoke(main, ["learners", "rls"])
    assert text.exit_code == 0, text.output
    assert "forgetting" in text.output and "1 never forgets" in text.output
    one = runner.invoke(main, ["learners", "rls", "--json"])
    entry = json.loads(one.stdout)
    assert entry["name"] == "rls" and entry["parameters"]["forgetting"] == 0.98
    # The docstrings' ``literal`` markup is left out of the JSON too, as from the table.
    every = runner.invoke(main, ["learners", "--json"]).stdout
    assert "``" not in every and "``" not in one.stdout
    bad = runner.invoke(main, ["learners", "rsl"])
    assert bad.exit_code == 2
    assert bad.output.strip().startswith("juggler: error: no registered learner 'rsl'")
    assert "rls" in bad.output


def test_by_hit_index_needs_the_practice_of_both_its_learners() -> None:
    both = make_learner("by_hit_index", first="constant", rest="polynomial")
    assert both.fit_minimum == 6  # the constant takes any number, the polynomial 6
    shared = make_learner("polynomial")
    assert make_learner("by_hit_index", first=shared, rest=shared).fit_minimum == 6
    twice = make_learner("by_hit_index", first="polynomial", rest="polynomial")
    assert twice.fit_minimum == 12  # two learners, each fitted to its own share


def _records(n: int, *, first: bool) -> list[HitRecord]:
    """Hits whose needed correction is pure noise, all later hits (``first`` never varies)
    unless ``first``; the other state variables vary."""
    rng = np.random.default_rng(7)
    records = []
    for i in range(n):
        x, y = rng.uniform(-0.15, 0.15, size=2)
        velocity = (rng.normal(0, 0.3), rng.normal(0, 0.3), rng.normal(-4.6, 0.3))
        index = 1 if (first and i % 3 == 0) else 2
        result = np.array(TARGET) + rng.normal(0.0, 0.02, size=3)
        records.append(HitRecord(HitState(index, (x, y), velocity), TARGET, TARGET,
                                 tuple(result)))
    return records


def test_varying_leaves_out_a_variable_that_never_varied() -> None:
    z, _ = F.training_data(_records(20, first=False))
    assert F.varying(z) == ["x", "y", "vx", "vy", "vz"]
    z, _ = F.training_data(_records(20, first=True))
    assert F.varying(z) == list(F.CANDIDATES)
    same = F.training_data([_records(1, first=False)[0]] * 5)[0]
    assert F.varying(same) == []


def test_auto_features_never_choose_a_variable_that_never_varied() -> None:
    """Forty hits from one state, one result: there is nothing to choose. Before constant
    variables were left out, ``rls``'s ridge made x, vx, y and vz look useful to its
    cross-validation and ``gp`` chose ``first``."""
    state = HitState(2, (0.05, -0.03), (0.1, 0.0, -4.5))
    records = [HitRecord(state, TARGET, TARGET, (0.03, -0.02, 1.05))] * 40
    for name, params in (("rls", {"select_at": 30}), ("lwr", {}), ("gp", {})):
        learner = make_learner(name, **params).fit(records)
        assert learner.selected_features_ == [], (name, learner.selected_features_)
        np.testing.assert_allclose(learner.propose_aim(TARGET, state), (-0.03, 0.02, 0.95),
                                   atol=2e-3)


def test_cli_learners_shows_a_users_learner_from_its_file(tmp_path) -> None:
    """``juggler learners file.py:Class``: its parameters, their meaning from its docstring,
    and where it is, as for a registered one."""
    (tmp_path / "mine.py").write_text(
        "import numpy as np\n"
        "from juggler.learning import Learner\n"
        "class Mine(Learner):\n"
        '    """My learner.\n\n    Parameters\n    ----------\n    rate\n'
        '        Step size, 0-1.\n    """\n'
        "    is_fitted = True\n"
        "    def __init__(self, rate=0.3):\n"
        "        self.rate = rate\n"
        "    def reset(self): return self\n"
        "    def update(self, record): return self\n"
        "    def propose_aim(self, target, state): return np.asarray(target, float)\n")
    spec = f"{tmp_path / 'mine.py'}:Mine"
    one = CliRunner().invoke(main, ["learners", spec, "--json"])
    assert one.exit_code == 0, one.output
    assert json.loads(one.stdout) == {
        "name": spec, "class": spec, "parameters": {"rate": 0.3},
        "parameter_help": {"rate": "Step size, 0-1."}, "summary": "My learner.",
        "source": "yours"}
    text = CliRunner().invoke(main, ["learners", spec])
    assert "Step size, 0-1." in text.output and f"--learner {spec} --param" in text.output
    # A class with no docstring of its own has no summary, not its base class's.
    (tmp_path / "bare.py").write_text(
        "from juggler.learning import Learner\n"
        "class Bare(Learner):\n"
        "    is_fitted = True\n"
        "    def reset(self): return self\n"
        "    def update(self, record): return self\n"
        "    def propose_aim(self, target, state): return target\n")
    bare = CliRunner().invoke(main, ["learners", f"{tmp_path / 'bare.py'}:Bare", "--json"])
    assert bare.exit_code == 0, bare.output
    assert json.loads(bare.stdout)["summary"] == ""
    missing = CliRunner().invoke(main, ["learners", f"{tmp_path}/none.py:Mine"])
    assert missing.exit_code == 2 and "no file" in missing.output
