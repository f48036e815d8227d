"""The platform's command line: any learner by name or import path, counts with their
uncertainty, the README's own learner, and output that cannot be written refused first."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import OFFSET_LEARNERS, assert_one_line_error, assert_run_lengths

import juggler.experiments.protocol as protocol_module
from juggler.cli import main
from juggler.experiments.runner import run_episode
from juggler.learning import LEARNERS
from juggler.learning.registry import LearnerSpecError, make_learner
from juggler.world.lab import Lab
from juggler.world.params import load_world

README = Path(__file__).resolve().parents[1] / "README.md"


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args))


def _one_line_error(result, message: str) -> str:
    """Assert one error line naming ``message``; return it."""
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("juggler: error: "), result.output
    assert message in lines[0], lines[0]
    return lines[0]


def test_cli_help_lists_every_command_with_a_whole_line() -> None:
    """`juggler --help` cut 14 of its 15 command lines with "...": their short helps now fit
    click's 80 columns."""
    text = _invoke("--help").output
    commands = text.split("Commands:", 1)[1].strip().splitlines()
    assert sorted(line.split()[0] for line in commands) == sorted(main.commands)
    assert not any(line.rstrip().endswith("...") for line in commands), commands


def test_cli_learner_help_lists_the_registry() -> None:
    text = " ".join(_invoke("juggle", "--help").output.split())
    for name in LEARNERS:
        assert name in text


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_cli_juggle_runs_every_registered_learner(name: str) -> None:
    result = _invoke("juggle", "--world", "lab1989", "--learner", name, "--runs", "2",
                     "--max-hits", "3", "--learn", "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["learner"] == name and summary["online_learning"] is True
    assert len(summary["runs"]) == 2
    assert summary["max_hits_per_run"] == 3
    assert_run_lengths(summary, [r["hits"] for r in summary["runs"]], 3)


def test_cli_juggle_param_reaches_the_learner() -> None:
    result = _invoke("juggle", "--learner", "polynomial", "--param", "min_records=9",
                     "--runs", "1", "--max-hits", "2", "--learn", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["learner_params"] == {"min_records": 9, "face_only": False}


def test_cli_juggle_reports_the_cap_and_the_interval() -> None:
    """The ideal world keeps the ball up: every run reaches the cap, and the table says so."""
    result = _invoke("juggle", "--world", "ideal", "--runs", "2", "--max-hits", "3")
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())  # rich wraps lines to the terminal's width
    # Equal runs have a bootstrap interval of no width: it is not given as one.
    assert "mean 3.00 (no CI: every run the same length), median 3" in text
    assert "2 of 2 runs reached the cap of 3 (a lower bound)" in text


def test_cli_learner_errors_are_one_line(tmp_path) -> None:
    _one_line_error(_invoke("juggle", "--learner", "bogus"),
                    "Unknown learner 'bogus'. Valid names: 'none'")
    _one_line_error(_invoke("juggle", "--learner", "polynomial", "--param", "alpha=1"),
                    "takes no parameter alpha")
    _one_line_error(_invoke("juggle", "--learner", "polynomial", "--param", "min_records=2"),
                    "min_records")
    _one_line_error(_invoke("juggle", "--learner", f"{tmp_path}/none.py:X"), "no file")


def _readme_learner() -> str:
    match = re.search(r"```python\n(# my_learner\.py.*?)```", README.read_text(), re.S)
    assert match, "README has no my_learner.py example"
    return match.group(1)


def test_cli_readme_learner_is_short_and_runs_from_the_command_line(tmp_path,
                                                                    monkeypatch) -> None:
    """The README's user-written learner (at most 15 lines) runs with --learner
    my_learner.py:Class from the folder it is in, and learns (its correction moves)."""
    code = _readme_learner()
    assert len(code.strip().splitlines()) <= 15
    (tmp_path / "my_learner.py").write_text(code)
    class_name = re.search(r"^class (\w+)", code, re.M).group(1)
    monkeypatch.chdir(tmp_path)
    args = ("juggle", "--world", "lab1989", "--runs", "3", "--max-hits", "5", "--json")
    for spec in (f"my_learner.py:{class_name}", f"my_learner:{class_name}"):
        result = _invoke(*args, "--learner", spec, "--learn")
        assert result.exit_code == 0, result.output
        summary = json.loads(result.stdout)
        assert summary["learner"] == spec and len(summary["runs"]) == 3
    # Its learning changes what the command line's runs measure: the same runs unlearned
    # (the correction left at 0, i.e. aiming at the target) differ.
    unlearned = _invoke(*args, "--learner", spec)
    assert unlearned.exit_code == 0, unlearned.output
    assert json.loads(unlearned.stdout)["runs"] != summary["runs"]
    # Its correction moves: after a run it is the rate times the sum of the measured errors.
    learner = make_learner(f"my_learner.py:{class_name}")
    assert np.all(learner.delta_ == 0.0)
    run = run_episode(Lab(load_world("lab1989")), learner, seed=0, max_hits=5,
                      online_learning=True)
    measured = [r for r in run.rows if r.executed and r.result is not None]
    assert measured
    expected = learner.rate * np.sum([np.subtract(r.result, r.target) for r in measured], axis=0)
    assert np.all(np.abs(learner.delta_) > 1e-3)
    np.testing.assert_allclose(learner.delta_, expected, rtol=1e-12, atol=0)


def test_cli_reproduce_refuses_an_unwritable_out_before_running(tmp_path,
                                                                 monkeypatch) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    started = []

    class NoProtocol:  # stands in for the protocol: records that it was started
        def __init__(self, *args, **kwargs) -> None:
            started.append(kwargs)
            raise RuntimeError("the protocol was started")

    monkeypatch.setattr(protocol_module, "Protocol", NoProtocol)
    _one_line_error(_invoke("reproduce", "--out", str(blocker / "report")), "cannot write")
    assert started == []  # refused before the protocol, not after
    assert blocker.is_file() and not (tmp_path / "report").exists()
    # The stand-in is where reproduce starts the protocol: a writable --out gets to it.
    reached = _invoke("reproduce", "--out", str(tmp_path / "writable"))
    assert len(started) == 1 and isinstance(reached.exception, RuntimeError), reached.output


def test_cli_video_with_a_store_refuses_another_world(tmp_path) -> None:
    _one_line_error(_invoke("video", "--world", "ideal", "--store", str(tmp_path / "s.db")),
                    "--store brings its own world and learner: drop --world")
    _one_line_error(_invoke("video", "--store", str(tmp_path / "missing.db")), "no such file")


def test_cli_view_without_a_display_says_so_in_one_line(monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    _one_line_error(_invoke("view", "--world", "ideal"), "no display: juggler view needs a screen")


def test_cli_learners_lists_the_registry_with_parameters_and_sources() -> None:
    result = _invoke("learners", "--json")
    assert result.exit_code == 0, result.output
    catalogue = json.loads(result.stdout)
    assert [entry["name"] for entry in catalogue] == list(LEARNERS)
    for entry in catalogue:
        assert entry["source"] and entry["summary"], entry["name"]
        assert isinstance(entry["parameters"], dict)
    newton = next(e for e in catalogue if e["name"] == "newton")
    assert newton["parameters"]["jacobian"] == "model"


def test_cli_bad_values_are_refused_in_one_line_before_any_work(tmp_path) -> None:
    """A negative seed, a malformed scheduler address, a repeated learner, budget or --set
    key, an empty or folder world: each refused by name, before anything is run or
    written."""
    out = tmp_path / "out"
    for command in ("juggle", "drop", "floor", "practice", "reproduce", "budget"):
        extra = ["--store", str(tmp_path / "s.db"), "--hits", "3"] if command == "practice" else []
        if command in ("reproduce", "budget"):
            extra = ["--out", str(out)]
        _one_line_error(_invoke(command, "--seed", "-1", *extra),
                        "'--seed': -1 is not in the range x>=0")
        # a count is an integer, not click's "integer range"
        line = _one_line_error(_invoke(command, "--seed", "1.5", *extra),
                               "'--seed': '1.5' is not a valid integer.")
        assert "range" not in line
    assert not out.exists() and not (tmp_path / "s.db").exists()
    for address in ("", "notaurl", "tcp://localhost"):
        _one_line_error(_invoke("juggle", "--scheduler", address, "--runs", "1"),
                        f"--scheduler {address!r}: not a Dask scheduler address")
    curve = ["curve", "--seeds", "0-0", "--runs", "1", "--max-hits", "3", "--out", str(out)]
    _one_line_error(_invoke(*curve, "--learners", "none,none", "--budgets", "3"),
                    "'none' given twice")
    _one_line_error(_invoke(*curve, "--learners", "none", "--budgets", "3,3"),
                    "each budget once")
    _one_line_error(_invoke("drop", "--set", "ball.mass_kg=0.07", "--set", "ball.mass_kg=0.06"),
                    "--set ball.mass_kg given twice")
    _one_line_error(_invoke("drop", "--world", ""), "world '': empty")
    (tmp_path / "w.toml").mkdir()
    _one_line_error(_invoke("drop", "--world", str(tmp_path / "w.toml")), "is a folder")
    _one_line_error(_invoke("video", "--out", ""), "--out '': expected a video file name")
    _one_line_error(_invoke("compare", "--learners", "none", "--seeds", "0-2,9-7"),
                    "--seeds '0-2,9-7': the range 9-7 runs backwards; expected low-high, "
                    "e.g. 7-9")
    _one_line_error(_invoke("compare", "--learners", "none", "--seeds", "0--2"),
                    "--seeds '0--2': expected seeds >= 0")  # not "e.g. -2-0"
    _one_line_error(_invoke("drop", "--height", "nan"), "--height nan: expected a finite")
    _one_line_error(_invoke("juggle", "--scheduler", "tcp://127.0.0.1:99999"),
                    "not a Dask scheduler address (port 99999 is not in 1-65535)")
    for name in ("a", "b"):
        (tmp_path / f"{name}.toml").write_text('name = "w"\nbase = "lab1989"\n')
    _one_line_error(_invoke("compare", "--learners", "none", "--worlds",
                            f"{tmp_path / 'a.toml'},{tmp_path / 'b.toml'}"),
                    "each world once (named 'w' more than once")
    assert not out.exists()


def test_cli_too_little_practice_for_a_learners_fit_is_refused(tmp_path, monkeypatch) -> None:
    """The polynomial fits six coefficients: compare and curve refuse fewer practice hits up
    front; a store with fewer hits gets one line (and how to go on) from evaluate."""
    out = tmp_path / "out"
    _one_line_error(_invoke("compare", "--learners", "none,polynomial", "--practice-hits", "5",
                            "--seeds", "0-0", "--out", str(out)),
                    "--practice-hits 5: learner 'polynomial' needs at least 6 practice hits "
                    "to fit, got 5")
    _one_line_error(_invoke("curve", "--learners", "polynomial", "--budgets", "3,10",
                            "--seeds", "0-0", "--out", str(out)),
                    "--budgets 3,10: learner 'polynomial' needs at least 6")
    assert not out.exists()
    store = tmp_path / "p3.db"
    practised = _invoke("practice", "--world", "lab1989", "--learner", "polynomial",
                        "--hits", "3", "--store", str(store), "--json")
    assert practised.exit_code == 0, practised.output
    _one_line_error(_invoke("evaluate", "--store", str(store), "--runs", "1", "--jobs", "1"),
                    "needs at least 6 records")
    # A class of the user's with the contract's methods alone (no fit_minimum) is let through.
    (tmp_path / "duck.py").write_text(
        "import numpy as np\n"
        "class Duck:\n"
        "    is_fitted = True\n"
        "    def propose_aim(self, target, state): return np.asarray(target, float)\n"
        "    def update(self, record): return self\n"
        "    def reset(self): return self\n"
        "    def fit(self, records): return self\n")
    monkeypatch.chdir(tmp_path)
    ran = _invoke("compare", "--learners", "duck.py:Duck", "--practice-hits", "1",
                  "--seeds", "0-0", "--runs", "1", "--max-hits", "2", "--no-floor",
                  "--jobs", "1", "--out", str(out), "--json")
    assert ran.exit_code == 0, ran.output


def test_cli_other_seeds_take_ranges() -> None:
    from juggler.cli import InputError, _seed_list

    assert _seed_list("1-3,7", 0) == [1, 2, 3, 7]
    assert _seed_list("", 0) == []
    with pytest.raises(InputError, match="not the main --seed 2"):
        _seed_list("1-3", 2)
    with pytest.raises(InputError, match="--other-seeds '3-1'"):
        _seed_list("3-1", 0)


def test_cli_compare_takes_set_for_every_world(tmp_path) -> None:
    result = _invoke("compare", "--learners", "none", "--worlds", "ideal,lab1989",
                     "--set", "ball.mass_kg=0.06", "--seeds", "0-0", "--practice-hits", "1",
                     "--runs", "1", "--max-hits", "2", "--no-floor", "--jobs", "1",
                     "--out", str(tmp_path / "out"), "--json")
    assert result.exit_code == 0, result.output
    worlds = [entry["world"] for entry in json.loads(result.stdout)["results"]]
    assert worlds == ["ideal (ball.mass_kg=0.06)", "lab1989 (ball.mass_kg=0.06)"]


def test_cli_a_learner_breaking_the_contract_is_one_line(tmp_path, monkeypatch) -> None:
    (tmp_path / "bad.py").write_text(
        "import numpy as np\n"
        "from juggler.learning import Learner\n"
        "class Short(Learner):\n"
        "    is_fitted = True\n"
        "    def propose_aim(self, target, state): return np.asarray(target)[:2]\n"
        "    def update(self, record): return self\n"
        "    def reset(self): return self\n")
    monkeypatch.chdir(tmp_path)
    _one_line_error(_invoke("juggle", "--learner", "bad.py:Short", "--runs", "1",
                            "--max-hits", "3", "--jobs", "1"),
                    "learner Short broke the contract: its aim (propose_aim's return) must be "
                    "3 finite numbers")


def test_cli_compare_labels_one_learner_twice_with_other_params(tmp_path) -> None:
    """``--learners polynomial,face=polynomial --param face.face_only=true``: two entries of
    one learner, told apart by label, each with its own parameters, each practised into its
    own store; a parameter for no label, or a repeated label, is refused in one line."""
    args = ["compare", "--learners", "polynomial,face=polynomial", "--worlds", "lab1989",
            "--seeds", "0", "--practice-hits", "30", "--runs", "2", "--max-hits", "5",
            "--no-floor", "--jobs", "1", "--out", str(tmp_path / "out"), "--json"]
    result = _invoke(*args, "--param", "face.face_only=true")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    import juggler
    assert summary["software"] == juggler.software_versions()  # beside the numbers
    assert json.loads((tmp_path / "out" / "compare.json").read_text())["software"] == (
        summary["software"])
    params = {entry["label"]: entry["params"] for entry in summary["learners"]}
    assert params == {"polynomial": {"min_records": 6, "face_only": False},
                      "face": {"min_records": 6, "face_only": True}}
    assert [entry["learner"] for entry in summary["results"]] == ["polynomial", "face"]
    # The cap by the name every output gives it, beside the entries' older max_hits.
    assert [(e["max_hits_per_run"], e["max_hits"]) for e in summary["results"]] == [(5, 5)] * 2
    assert len(list((tmp_path / "out" / "stores").glob("*.db"))) == 2
    _one_line_error(_invoke(*args, "--param", "poly.face_only=true"),
                    "no learner labelled 'poly' in --learners (labels: polynomial, face)")
    _one_line_error(_invoke(*args[:2], "face=polynomial,face=rls"), "'face' given twice")


def test_cli_a_world_file_may_begin_with_a_byte_order_mark(tmp_path) -> None:
    """Some editors write one; TOML's parser took it for a statement."""
    world = tmp_path / "bom.toml"
    world.write_bytes("\ufeffbase = 'lab1989'\n[cameras]\nlatency_s = 0.03\n".encode())
    result = _invoke("params", "--world", str(world), "--json")
    assert result.exit_code == 0, result.output
    row = next(r for r in json.loads(result.stdout) if r["key"] == "cameras.latency_s")
    assert (row["world"], row["value"]) == ("bom", 0.03)  # the world, named after its file


@pytest.mark.parametrize("command", [
    ["compare", "--practice-hits", "8", "--no-floor"], ["curve", "--budgets", "8"]])
def test_cli_sweep_refuses_labels_that_would_share_a_store(command, tmp_path) -> None:
    """x/y and x_y make one store file name: the second session met the first's store and
    was refused as another setting's, blaming the (new) --out folder, after the first had
    practised."""
    out = tmp_path / "out"
    result = _invoke(*command, "--learners", "x/y=polynomial,x_y=constant", "--seeds", "0",
                     "--runs", "1", "--max-hits", "2", "--jobs", "1", "--out", str(out))
    _one_line_error(result, "--learners: the learner labels 'x/y' and 'x_y' would share one "
                    "store file (x_y--...db): rename one")
    assert not list(tmp_path.rglob("*.db"))


BUGGY_LEARNER = (
    "import numpy as np\n"
    "from juggler.learning import Learner\n"
    "class Buggy(Learner):\n"
    "    is_fitted = True\n"
    "    def propose_aim(self, target, state):\n"
    "        if state.hit_index > 1:\n"
    "            raise ZeroDivisionError('the bug in my learner')\n"
    "        return np.asarray(target, dtype=float)\n"
    "    def update(self, record): return self\n"
    "    def reset(self): return self\n")


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_cli_a_user_learners_own_bug_shows_its_frames_not_juggler_s(tmp_path, monkeypatch,
                                                                     jobs: str) -> None:
    """A user learner that raises: the error names the learner and the exception, and the
    traceback shown starts in the user's file (in this process) or at its code sent to a
    worker (--jobs 2); juggler's frames, the same for every learner, are left out. Exit
    status 1: the user's code failed, not the input."""
    (tmp_path / "buggy.py").write_text(BUGGY_LEARNER)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("JUGGLER_TRACEBACK", raising=False)
    result = _invoke("juggle", "--world", "ideal", "--learner", "buggy.py:Buggy", "--runs", "2",
                     "--max-hits", "3", "--jobs", jobs)
    assert result.exit_code == 1, (result.output, result.exception)
    assert isinstance(result.exception, SystemExit)
    lines = result.stderr.strip().splitlines()
    assert lines[0] == ("juggler: error: learner 'buggy.py:Buggy' raised ZeroDivisionError: "
                        "the bug in my learner"), lines
    assert "juggler/experiments" not in result.stderr  # none of juggler's frames
    if jobs == "1":
        assert "buggy.py\", line 7, in propose_aim" in result.stderr
        assert "raise ZeroDivisionError('the bug in my learner')" in result.stderr
    else:  # code sent by value has no file to quote the line from
        assert "<dynamic-code>\", line 7, in propose_aim" in result.stderr


def test_cli_a_learner_failing_in_practice_says_what_its_store_keeps(tmp_path,
                                                                     monkeypatch) -> None:
    """The store keeps the failing code's hits; the mended learner cannot resume it (a store
    records its learner's file), so the report says what to do instead of leaving the next
    practice to find the store taken."""
    (tmp_path / "buggy.py").write_text(BUGGY_LEARNER)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("JUGGLER_TRACEBACK", raising=False)
    result = _invoke("practice", "--world", "ideal", "--learner", "buggy.py:Buggy", "--hits",
                     "5", "--store", "s.db")
    assert result.exit_code == 1, (result.output, result.exception)
    assert result.stderr.strip().splitlines()[-1] == (
        "The store s.db keeps the hits practised so far by this code; the mended learner "
        "cannot resume it (a store records its learner's file): practise into another "
        "--store, or delete it.")
    result = _invoke("juggle", "--world", "ideal", "--learner", "buggy.py:Buggy", "--runs", "1",
                     "--max-hits", "3", "--jobs", "1")
    assert result.exit_code == 1 and "store" not in result.stderr  # juggle keeps none


def test_cli_juggler_s_own_errors_keep_their_traceback(tmp_path, monkeypatch) -> None:
    """With a user learner loaded, an error that passes through none of its frames is not
    blamed on it; and JUGGLER_TRACEBACK=1 shows a learner's fault with the whole traceback."""
    from juggler.learning.registry import learner_fault

    (tmp_path / "buggy.py").write_text(BUGGY_LEARNER)
    monkeypatch.chdir(tmp_path)
    make_learner("buggy.py:Buggy")
    try:
        raise KeyError("juggler's own")
    except KeyError as exc:
        assert learner_fault(exc) is None
    monkeypatch.setenv("JUGGLER_TRACEBACK", "1")
    result = _invoke("juggle", "--world", "ideal", "--learner", "buggy.py:Buggy", "--runs", "1",
                     "--max-hits", "3", "--jobs", "1")
    assert isinstance(result.exception, ZeroDivisionError)


def test_cli_a_nested_learner_s_bad_name_names_its_parameter() -> None:
    _one_line_error(_invoke("juggle", "--learner", "by_hit_index", "--param", "first=bogus"),
                    "Learner 'by_hit_index', parameter first: Unknown learner 'bogus'")


def test_a_learner_without_its_parameters_as_attributes_says_so(tmp_path, monkeypatch) -> None:
    """get_params reads each constructor parameter back by name (``*args``/``**kwargs``
    are none); a parameter not kept is named when the learner is built, not an
    AttributeError from inside after its runs."""
    (tmp_path / "forgetful.py").write_text(
        BUGGY_LEARNER + "class Plain(Buggy):\n    pass\n"
        "class Forgetful(Buggy):\n"
        "    def __init__(self, rate=0.5):\n        self._rate = rate\n")
    monkeypatch.chdir(tmp_path)
    assert make_learner("forgetful.py:Plain").get_params() == {}
    with pytest.raises(LearnerSpecError, match="Forgetful keeps no attribute rate for its "
                                               "constructor parameter"):
        make_learner("forgetful.py:Forgetful")
    assert_one_line_error(_invoke("juggle", "--learner", "forgetful.py:Forgetful", "--learn",
                                  "--runs", "1", "--max-hits", "2"),
                          "Forgetful keeps no attribute rate")


def test_cli_a_sweeps_learner_short_of_records_says_which_and_what_to_raise(tmp_path) -> None:
    """The face-only polynomial counts only hits on the paddle's face: 10 practice hits pass
    the check before the sweep (its fit_minimum is 6) and leave it 5 on seed 1. compare and
    curve then name the learner, world, seed and budget, and the option to raise (the advice
    was practice --resume, which does not fit a sweep)."""
    common = ["--param", "face.face_only=true", "--seeds", "1", "--runs", "1", "--max-hits",
              "3", "--jobs", "1"]
    _one_line_error(_invoke("compare", "--learners", "face=polynomial", "--worlds", "lab1989",
                            "--practice-hits", "10", "--no-floor", *common,
                            "--out", str(tmp_path / "c")),
                    "Got 5. (learner 'face' in lab1989, seed 1, after 10 practice hits: give "
                    "a larger --practice-hits.)")
    _one_line_error(_invoke("curve", "--learners", "face=polynomial", "--world", "lab1989",
                            "--budgets", "10", *common, "--out", str(tmp_path / "k")),
                    "Got 5. (learner 'face' in lab1989, seed 1, after 10 practice hits: give "
                    "a larger --budgets.)")


def test_cli_a_learner_left_unfitted_by_its_practice_is_refused(tmp_path) -> None:
    """gp waits for 10 records before it proposes: after 5 practice hits it would aim at the
    target on every hit, and its results were no learning's under its name. compare, curve
    and evaluate now say so in one line."""
    args = ["--seeds", "0", "--runs", "1", "--max-hits", "3", "--jobs", "1"]
    message = ("learner 'gp' is not fitted on 5 learned hits (it learns from hits on the "
               "paddle's face only, 4 of them here, and needs min_records = 10): it would aim "
               "at the target")
    _one_line_error(_invoke("compare", "--learners", "gp", "--worlds", "lab1989",
                            "--practice-hits", "5", "--no-floor", *args,
                            "--out", str(tmp_path / "c")), message)
    _one_line_error(_invoke("curve", "--learners", "gp", "--world", "lab1989", "--budgets", "5",
                            *args, "--out", str(tmp_path / "k")), message)
    [store] = (tmp_path / "c" / "stores").glob("gp--*.db")
    _one_line_error(_invoke("evaluate", "--store", str(store), "--runs", "1"), message)
    # practice itself says so, and its JSON has it.
    practised = _invoke("practice", "--learner", "gp", "--hits", "5", "--store",
                        str(tmp_path / "p.db"), "--json")
    assert json.loads(practised.stdout)["fitted"] is False
    practised = _invoke("practice", "--learner", "gp", "--hits", "25", "--resume", "--store",
                        str(tmp_path / "p.db"), "--json")
    assert json.loads(practised.stdout)["fitted"] is True


@pytest.mark.parametrize("command", [
    ["compare", "--learners", "none"], ["curve", "--learners", "none"], ["reproduce"],
    ["budget"]])
def test_cli_an_empty_out_is_refused_not_the_working_folder(command: list[str]) -> None:
    """``--out ''`` was the working folder: compare started its whole default sweep there."""
    _one_line_error(_invoke(*command, "--out", ""), "--out '': expected a folder name")


def test_cli_options_that_cannot_take_effect_are_refused(tmp_path) -> None:
    """--beyond-runs without --beyond did nothing; --height beside --set release.height_m
    was silently the one, and the world's name said the other. --height is now a setting of
    the world, so its name says the height run. A bad --scheduler is refused before the
    --out folder is made."""
    out = tmp_path / "never"
    _one_line_error(_invoke("reproduce", "--beyond-runs", "3", "--out", str(out)),
                    "--beyond-runs needs --beyond")
    _one_line_error(_invoke("reproduce", "--beyond-max-hits", "30", "--out", str(out)),
                    "--beyond-max-hits needs --beyond")
    _one_line_error(_invoke("drop", "--height", "1.0", "--set", "release.height_m=2.0"),
                    "--height and --set release.height_m exclude each other")
    result = _invoke("drop", "--world", "ideal", "--drops", "2", "--jobs", "1", "--height",
                     "1.0", "--json")
    summary = json.loads(result.stdout)
    assert summary["world"] == "ideal (release.height_m=1.0)" and summary["height_m"] == 1.0
    assert summary["world_hash"] == load_world("ideal").with_value(
        "release.height_m", 1.0).parameter_hash()
    for command in (["reproduce"], ["compare", "--learners", "none"],
                    ["curve", "--learners", "none"], ["budget"]):
        _one_line_error(_invoke(*command, "--jobs", "1", "--scheduler", "tcp://a:1", "--out",
                                str(out)), "exclude each other")
    assert not out.exists()


def test_cli_bare_juggler_prints_its_help_without_an_error() -> None:
    result = _invoke()
    assert result.exit_code == 0 and "error" not in result.output
    assert result.stdout.startswith("Usage: ") and "reproduce" in result.stdout


@pytest.mark.parametrize("args", [
    ("juggle", "--learner", "gp", "--runs", "1"),
    ("juggle", "--learner", "sweetspot", "--runs", "1"),
    ("curve", "--learners", "polynomial,gp", "--world", "ideal", "--seeds", "0",
     "--budgets", "20", "--runs", "1", "--out", "{tmp}/curve"),
    ("compare", "--learners", "sweetspot", "--worlds", "ideal", "--seeds", "0",
     "--practice-hits", "20", "--runs", "1", "--out", "{tmp}/compare"),
])
def test_a_learner_whose_extra_is_missing_is_refused_before_any_work(args, tmp_path,
                                                                      monkeypatch) -> None:
    """Without scikit-learn, gp (and sweetspot on it) failed at its first fit: in a sweep that
    was minutes in, in a worker, with a traceback. It is refused when the command starts, in
    one line naming the extra, and no --out folder is made."""
    import importlib.util

    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "sklearn" else real_find_spec(name, *a))
    result = _invoke(*(a.format(tmp=tmp_path) for a in args))
    _one_line_error(result, "needs scikit-learn: pip install 'juggler[gp]'")
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("command", [("juggle",), ("video", "--out", "x.gif")])
def test_a_learner_that_needs_fitting_without_learn_is_refused(command, tmp_path,
                                                               monkeypatch) -> None:
    """Without --learn, polynomial (or gp, rls, ...) never fits: the runs were no learning's,
    recorded under the learner's name."""
    monkeypatch.chdir(tmp_path)
    _one_line_error(_invoke(*command, "--learner", "polynomial"),
                    "learner 'polynomial' is not fitted: without --learn it would aim at the "
                    "target on every hit, as no learning does; add --learn")
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(("learner", "start"), [
    (["constant"], True), (["newton"], True), (["rls"], False), (["by_hit_index"], False),
])
def test_a_learner_that_learned_nothing_without_learn_is_refused(learner, start) -> None:
    """constant, newton and rls can always propose (is_fitted), but fresh and frozen their
    correction is zero: the runs were no learning's under their name, and were accepted."""
    result = _invoke("juggle", "--runs", "1", "--max-hits", "2", "--jobs", "1",
                     "--learner", *learner)
    line = _one_line_error(result, f"learner '{learner[0]}' has learned nothing and starts "
                           "from no correction: without --learn it would aim at the target")
    assert ("--param initial_correction=" in line) == start


@pytest.mark.parametrize("learner", [
    ["none"], ["constant", "--param", "initial_correction=[0.01,0.0,0.0]"],
    ["newton", "--param", "initial_correction=[0.0,0.01,0.0]"],
])
def test_a_learner_with_something_to_aim_by_runs_frozen(learner) -> None:
    """No learning by name, and a correction given as a starting point, are run frozen."""
    result = _invoke("juggle", "--runs", "1", "--max-hits", "1", "--jobs", "1", "--json",
                     "--learner", *learner)
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["learner"] == learner[0]


def test_aims_at_target_follows_what_was_learned() -> None:
    """The learners' own answer: zero correction until a record teaches them, and a learner
    without the (optional) attribute answers by is_fitted."""
    from juggler.learning.base import aims_at_target
    from juggler.learning.constant import ConstantCorrectionLearner
    from juggler.learning.polynomial import PolynomialStateLearner
    from juggler.learning.rls import RecursiveLeastSquaresLearner

    assert aims_at_target(ConstantCorrectionLearner())
    assert not aims_at_target(ConstantCorrectionLearner(initial_correction=[0.0, 0.0, 0.01]))
    assert aims_at_target(PolynomialStateLearner())
    assert aims_at_target(RecursiveLeastSquaresLearner())

    class Bare:  # a duck-typed user learner: the contract's required parts only
        is_fitted = True

    assert not aims_at_target(Bare())

def test_cli_learners_text_is_plain_and_says_when_there_are_no_parameters() -> None:
    """`learners none` printed an empty table; summaries showed the docstrings' ``quotes``."""
    text = _invoke("learners", "none").stdout
    assert "parameters: none" in text and "┏" not in text
    assert "``" not in text and "aim = target" in text
    assert "``" not in _invoke("learners").stdout


def test_cli_learners_name_writes_values_as_param_reads_them() -> None:
    """The table showed JSON's null beside meanings in Python's None and True; --param reads
    TOML, which has true but no null (an unset parameter is left out)."""
    text = _invoke("learners", "newton").stdout
    table, _, note = text.rpartition("unset: leave the parameter out")
    assert note, text
    assert "null" not in table and "None" not in table and "True" not in table
    assert "unset means zero" in table and "(true)" in table
    listing = _invoke("learners").stdout
    assert "initial_correction=unset" in listing and "null" not in listing
    # Machine output keeps JSON's null.
    assert json.loads(_invoke("learners", "newton", "--json").stdout)[
        "parameters"]["initial_correction"] is None


@pytest.mark.parametrize("args", [
    ("juggle", "--max-hits", "99999999999999999999"),
    ("practice", "--learner", "none", "--hits", "10000000000", "--store", "never.db"),
    ("soak", "--learner", "none", "--hits", "10000000000"),
    ("curve", "--learners", "constant", "--budgets", "10,2000000000"),
    ("compare", "--learners", "constant", "--practice-hits", "10000000000"),
    ("bench", "--repeats", "1000"),
])
def test_cli_a_hit_count_past_its_bound_is_refused_before_any_work(args, tmp_path,
                                                                     monkeypatch) -> None:
    """A typo of 10**20 hits ran until killed; now every hit count and cap has a bound
    (cli.MAX_HITS, a billion) and is refused in one line naming the option."""
    monkeypatch.chdir(tmp_path)
    option = next(a for a in args if a in ("--max-hits", "--hits", "--budgets",
                                           "--practice-hits", "--repeats"))
    assert_one_line_error(_invoke(*args), option)
    assert not (tmp_path / "never.db").exists()


def test_an_output_that_cannot_encode_greek_gets_escapes_not_a_traceback() -> None:
    """Under PYTHONIOENCODING=ascii (or a latin-1 locale) the Δ of a learner's help ended the
    command with a UnicodeEncodeError."""
    import os
    import subprocess
    import sys

    for encoding in ("ascii", "latin-1"):
        result = subprocess.run([sys.executable, "-m", "juggler", "learners", "newton"],
                                capture_output=True, text=True, encoding=encoding,
                                env={**os.environ, "PYTHONIOENCODING": encoding}, timeout=120)
        assert result.returncode == 0, result.stderr
        assert "Traceback" not in result.stderr
        assert r"\N{GREEK CAPITAL LETTER DELTA}aim" in result.stdout


def test_practice_short_of_its_goal_exits_1_and_its_log_counts_the_runs(tmp_path) -> None:
    """--max-runs stopping practice short of its goal exited 0; and a learner that learned
    no more froze the log's count of hits learned while run after run was juggled."""
    result = CliRunner().invoke(main, ["practice", "--world", "ideal", "--learner", "none",
                                       "--set", "cameras.frame_rate_hz=1", "--hits", "3",
                                       "--max-runs", "2", "--store", str(tmp_path / "s.db")])
    assert result.exit_code == 1, result.output
    assert "(NOT reached: 2 runs juggled, and --max-runs allows 2)" in " ".join(
        result.stdout.split())
    assert "practising: 0/3 hits learned (run 2 of at most 2)" in result.stderr


def test_jobs_far_beyond_the_cores_are_refused() -> None:
    """--jobs 99999999 started dozens of workers on 2 cores."""
    from juggler.cli import JOBS_PER_CORE
    from juggler.experiments.parallel import cpu_count

    most = max(8, JOBS_PER_CORE * cpu_count())
    for command in (["juggle"], ["drop"], ["soak", "--hits", "2"]):
        result = CliRunner().invoke(main, [*command, "--jobs", str(most + 1)])
        assert result.exit_code == 2 and result.stdout == ""
        assert result.stderr.strip() == (
            f"juggler: error: --jobs {most + 1}: this process may use {cpu_count()} cores, and "
            f"runs on more processes than cores only share them (no faster); at most {most} "
            f"are allowed (the default, one a core, is {cpu_count()}), or use --scheduler for "
            "a cluster")


def test_a_set_value_with_a_comment_is_refused() -> None:
    """TOML read '0.07 # c' as 0.07, and the world's name kept the comment."""
    result = CliRunner().invoke(main, ["drop", "--set", "ball.mass_kg=0.07 # c"])
    assert result.exit_code == 2
    assert result.stderr.strip() == ("juggler: error: --set ball.mass_kg=0.07 # c: a --set "
                                     "value takes no comment (#)")


def test_options_of_a_stored_learners_command_are_refused_before_it_is_fitted(tmp_path) -> None:
    """A bad --set or --fps came only after the seconds of fitting a stored learner."""
    store = tmp_path / "s.db"
    made = CliRunner().invoke(main, ["practice", "--world", "ideal", "--learner", "constant",
                                     "--hits", "3", "--store", str(store)])
    assert made.exit_code == 0, made.output
    for args, message in (
            (["soak", "--set", "ball.mass_kg=-1"], "--set ball.mass_kg=-1: [ball]"),
            (["video", "--fps", "7", "--out", str(tmp_path / "v.mp4")],
             "--fps must be the camera rate 30 Hz divided by a whole number"),
            (["video", "--out", str(tmp_path / "v.avi")], "video file must end in .mp4")):
        result = CliRunner().invoke(main, [*args, "--store", str(store)])
        assert result.exit_code == 2, result.output
        assert "fitting its learner" not in result.output
        assert result.stderr.strip().startswith(f"juggler: error: {message}"), result.stderr


@pytest.mark.parametrize(("command", "blocker", "kind"), [
    (["compare", "--learners", "none", "--seeds", "0", "--practice-hits", "1", "--runs", "1",
      "--max-hits", "2", "--no-floor"], "compare.csv", "folder"),
    (["compare", "--learners", "none", "--seeds", "0", "--practice-hits", "1", "--runs", "1",
      "--max-hits", "2", "--no-floor"], "stores", "file"),
    (["curve", "--learners", "polynomial", "--seeds", "0", "--budgets", "7", "--runs", "1",
      "--max-hits", "2"], "learning_curve.png", "folder"),
    (["budget", "--drops", "2", "--runs", "2", "--max-hits", "2"], "budget.md", "folder"),
    (["reproduce", "--drops", "2", "--runs", "1", "--max-hits", "2"], "results.json", "folder"),
])
def test_cli_something_in_the_way_of_an_output_is_refused_before_any_work(
        tmp_path, command, blocker, kind) -> None:
    """A folder where a result file goes (or a file where the stores go) crashed the command
    with a traceback when it wrote, after all its work: now one line, at once."""
    out = tmp_path / "out"
    out.mkdir()
    if kind == "folder":
        (out / blocker).mkdir()
    else:
        (out / blocker).write_text("mine")
    line = assert_one_line_error(CliRunner().invoke(main, [*command, "--jobs", "1", "--out",
                                                           str(out)]),
                                 f"--out {out}: {out / blocker} is a {kind}, where this "
                                 "command")
    assert "move it away or choose another folder" in line
    assert sorted(p.name for p in out.iterdir()) == [blocker]  # nothing written, no stores


def test_the_api_compare_refuses_a_folder_in_the_way_too(tmp_path) -> None:
    from juggler.experiments.compare import compare
    from juggler.experiments.outputs import OutputFolderError
    from juggler.learning import NoLearner

    (tmp_path / "compare.json").mkdir()
    with pytest.raises(OutputFolderError, match="compare.json is a folder"):
        compare([("none", NoLearner())], ["ideal"], seeds=[0], practice_hits=1, runs=1,
                max_hits=2, out_dir=tmp_path)


def test_cli_compare_says_when_a_session_learned_less_than_its_practice(tmp_path) -> None:
    """The table's title says 'practice 2 hits'; a learner whose every swing is refused
    learned none of them, which only the Markdown and CSV had said."""
    (tmp_path / "refuser.py").write_text(OFFSET_LEARNERS)
    result = CliRunner().invoke(main, [
        "compare", "--learners", f"{tmp_path / 'refuser.py'}:Refuser", "--worlds", "ideal",
        "--seeds", "0", "--practice-hits", "2", "--runs", "1", "--max-hits", "3",
        "--no-floor", "--jobs", "1", "--out", str(tmp_path / "out")], env={"COLUMNS": "400"})
    assert result.exit_code == 0, result.output
    text = " ".join(result.stdout.split())
    assert "note: 1 of 1 session learned fewer than the 2 practice hits asked for" in text
    assert "on ideal, seed 0: 0)" in text
