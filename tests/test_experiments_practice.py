"""Practice sessions and the experience store: every hit stored, resume after SIGKILL,
refusals, evaluation."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import EXPLORING_LEARNER, OFFSET_LEARNERS, assert_one_line_error, assert_run_lengths

import juggler
from juggler.cli import main
from juggler.experiments.practice import evaluate, practice
from juggler.experiments.store import (
    HIT_COLUMNS,
    ROBOT_COLUMNS,
    TRUTH_COLUMNS,
    ExperienceStore,
    StoreError,
)
from juggler.learning import describe_learner, make_learner
from juggler.world.params import load_world

HITS = 24
SEED = 5


@pytest.fixture(scope="module")
def lab1989():
    return load_world("lab1989")


@pytest.fixture(scope="module")
def uninterrupted(lab1989, tmp_path_factory) -> tuple[Path, dict]:
    path = tmp_path_factory.mktemp("practice") / "whole.db"
    summary = practice(lab1989, make_learner("polynomial"), hits=HITS, seed=SEED,
                       store_path=path)
    return path, summary.to_dict()


def _hits(path: Path) -> list[tuple]:
    with sqlite3.connect(path) as db:
        return db.execute("SELECT * FROM hits ORDER BY seq").fetchall()


def test_practice_learns_from_the_goal_and_stores_every_hit(uninterrupted) -> None:
    path, summary = uninterrupted
    assert summary["reached_goal"] and summary["hits_learned"] == HITS
    rows = _hits(path)
    assert summary["hits_stored"] == len(rows) >= HITS
    with sqlite3.connect(path) as db:
        learned, runs = db.execute("SELECT SUM(learned), COUNT(DISTINCT run) FROM hits"
                                   ).fetchone()
        assert learned == HITS and runs == summary["runs"] > 1  # relaunched after misses
        stored_runs = db.execute("SELECT run, hits FROM runs ORDER BY run").fetchall()
        session = dict(db.execute("SELECT key, value FROM session"))
    assert [h for _, h in stored_runs] == summary["run_hits"]
    # The statistics' runs: those that ended by a miss, the last (goal-stopped) one left out.
    complete = summary["run_hits"][:summary["complete_runs"]]
    assert summary["complete_runs"] == summary["runs"] - summary["capped_runs"] >= 1
    assert (summary["shortest_run_hits"], summary["longest_run_hits"]) == (min(complete),
                                                                           max(complete))
    assert json.loads(session["world"]) == "lab1989"
    assert json.loads(session["world_version"]) == load_world("lab1989").version
    assert json.loads(session["world_hash"]) == load_world("lab1989").parameter_hash()
    assert json.loads(session["learner"]) == describe_learner(make_learner("polynomial"))
    assert json.loads(session["seed"]) == SEED
    assert json.loads(session["juggler_version"]) == juggler.__version__
    # the polynomial needs 6 records before it proposes: until then it aims at the target
    assert 6 <= summary["aimed_at_target_hits"] < summary["hits_stored"]


def test_practice_is_deterministic(uninterrupted, lab1989, tmp_path) -> None:
    _, summary = uninterrupted
    again = practice(lab1989, make_learner("polynomial"), hits=HITS, seed=SEED,
                     store_path=tmp_path / "again.db").to_dict()
    assert again["records_sha256"] == summary["records_sha256"]
    other = practice(lab1989, make_learner("polynomial"), hits=HITS, seed=SEED + 1,
                     store_path=tmp_path / "other.db").to_dict()
    assert other["records_sha256"] != summary["records_sha256"]


def test_practice_resumes_after_sigkill_with_identical_records(uninterrupted,
                                                               tmp_path) -> None:
    """A real SIGKILL of a practising subprocess, mid-session; --resume then ends with
    records identical to the uninterrupted session's: no hit lost, none doubled."""
    whole_path, whole = uninterrupted
    path = tmp_path / "killed.db"
    command = [sys.executable, "-m", "juggler.cli", "practice", "--world", "lab1989",
               "--learner", "polynomial", "--hits", str(HITS), "--seed", str(SEED),
               "--store", str(path), "--json"]
    child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    stored = 0
    while time.monotonic() < deadline and child.poll() is None:
        if path.exists():
            try:
                with sqlite3.connect(path, timeout=1) as db:
                    stored = db.execute("SELECT COUNT(*) FROM hits").fetchone()[0]
            except sqlite3.OperationalError:
                stored = 0  # the schema is being written
        if stored >= 6:
            break
        time.sleep(0.02)
    assert child.poll() is None, "the session ended before it could be killed"
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    killed_rows = _hits(path)
    assert 6 <= len(killed_rows) < whole["hits_stored"]
    assert killed_rows == _hits(whole_path)[:len(killed_rows)]  # what was kept is right
    result = CliRunner().invoke(main, command[3:] + ["--resume"])
    assert result.exit_code == 0, result.output
    resumed = json.loads(result.stdout)
    assert resumed["resumed"] is True
    assert resumed["hits_stored"] == whole["hits_stored"]
    assert resumed["records_sha256"] == whole["records_sha256"]
    assert _hits(path) == _hits(whole_path)


def test_store_refuses_another_world_learner_seed_or_version(uninterrupted, lab1989,
                                                             tmp_path, monkeypatch) -> None:
    path, _ = uninterrupted
    copy = tmp_path / "copy.db"
    with sqlite3.connect(path) as source, sqlite3.connect(copy) as target:
        source.backup(target)
    cases = [
        (dict(params=load_world("ideal")), 'with world "lab1989", not "ideal"'),
        (dict(params=dataclasses.replace(lab1989, version=lab1989.version + 1)),
         f"with world_version {lab1989.version}, not {lab1989.version + 1}"),
        (dict(params=dataclasses.replace(lab1989, cameras=dataclasses.replace(
            lab1989.cameras, latency_s=0.02))),
         r"holds a session in another world: cameras.latency_s 0.017 -> 0.02$"),
        (dict(learner=make_learner("constant")),
         'with learner.learner "polynomial", not "constant"'),
        # Another parameter is named, not hidden in a cut JSON text of the whole learner.
        (dict(learner=make_learner("polynomial", min_records=9)),
         r"with learner.params.min_records \d+, not 9$"),
        (dict(seed=SEED + 1), "seed"),
    ]
    for change, pattern in cases:
        kwargs = dict(params=lab1989, learner=make_learner("polynomial"), seed=SEED) | change
        with pytest.raises(StoreError, match=pattern):
            practice(kwargs["params"], kwargs["learner"], hits=HITS, seed=kwargs["seed"],
                     store_path=copy, resume=True)
    monkeypatch.setattr(juggler, "__version__", "99.0")
    with pytest.raises(StoreError, match="juggler_version"):
        practice(lab1989, make_learner("polynomial"), hits=HITS, seed=SEED, store_path=copy,
                 resume=True)


def test_a_read_only_store_is_called_read_only_not_damaged(uninterrupted, lab1989,
                                                          tmp_path, monkeypatch) -> None:
    """SQLite's 'attempt to write a readonly database' was reported as a damaged file, with
    the advice to delete it; a store in a read-only folder as 'not a juggler store'."""
    import os

    path, _ = uninterrupted
    copy = tmp_path / "copy.db"
    with sqlite3.connect(path) as source, sqlite3.connect(copy) as target:
        source.backup(target)
    real_access = os.access
    for read_only in (copy, tmp_path):  # the file, then its folder
        monkeypatch.setattr(os, "access", lambda p, mode, ro=read_only: (
            False if Path(p) == ro and mode & os.W_OK else real_access(p, mode)))
        for call in (lambda: evaluate(copy, runs=1, max_hits=2, seed=0),
                     lambda: practice(lab1989, make_learner("polynomial"), hits=HITS + 1,
                                      seed=SEED, store_path=copy, resume=True)):
            with pytest.raises(StoreError, match="read-only, and a store is opened in SQLite's "
                                                 "WAL mode") as caught:
                call()
            assert "damaged" not in str(caught.value) and "delete" not in str(caught.value)


def test_a_store_removed_while_practice_writes_it_is_not_reported_stored(tmp_path,
                                                                        monkeypatch) -> None:
    """SQLite goes on writing a removed file; the summary said '300 hits' of a store that no
    longer existed, with exit 0."""
    import juggler.experiments.practice as practice_module

    path = tmp_path / "gone.db"
    real_run = practice_module._practice_run

    def run_then_remove(*args, **kwargs):
        outcome = real_run(*args, **kwargs)
        path.unlink(missing_ok=True)
        return outcome

    monkeypatch.setattr(practice_module, "_practice_run", run_then_remove)
    with pytest.raises(StoreError, match="was removed or replaced while this session wrote it"):
        practice(load_world("ideal"), make_learner("none"), hits=3, seed=SEED, store_path=path)


def test_practice_cli_errors_are_one_line(uninterrupted, tmp_path) -> None:
    path, _ = uninterrupted
    (tmp_path / "afile").write_text("")
    runner = CliRunner()
    base = ["practice", "--world", "lab1989", "--learner", "polynomial", "--hits", "3"]
    cases = [
        (["--store", str(path)], "already exists: continue its session with --resume"),
        (["--store", str(tmp_path / "no" / "such" / "s.db")], "does not exist"),
        (["--store", str(tmp_path / "afile" / "s.db")], "afile is a file, not a folder"),
        (["--store", ""], "store '': expected a file name"),
        (["--store", str(path), "--resume", "--seed", "9"], "holds a session with seed 5"),
        (["--store", str(tmp_path / "new.db"), "--param", "bogus=1"], "takes no parameter"),
    ]
    for extra, message in cases:
        result = runner.invoke(main, base + extra)
        assert result.exit_code == 2, result.output
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("juggler: error: "), result.output
        assert message in lines[0], lines[0]


def test_store_columns_keep_robot_and_truth_apart(uninterrupted) -> None:
    path, _ = uninterrupted
    assert all(not c.startswith("true_") for c in ROBOT_COLUMNS)
    assert all(c.startswith("true_") for c in TRUTH_COLUMNS)
    with ExperienceStore.open(path) as store:
        records = store.learned_records()
    assert len(records) == HITS  # rebuilt from the robot's columns alone


def test_evaluate_fits_the_stored_learner_and_reports_run_lengths(uninterrupted) -> None:
    path, _ = uninterrupted
    summary = evaluate(path, runs=4, max_hits=10, seed=1)
    assert summary["fitted_on_hits"] == HITS and summary["learner"]["learner"] == "polynomial"
    assert summary["practice_goal"] == HITS
    assert len(summary["runs"]) == 4
    assert_run_lengths(summary, [r["hits"] for r in summary["runs"]], 10)
    assert summary == evaluate(path, runs=4, max_hits=10, seed=1)  # deterministic
    result = CliRunner().invoke(main, ["evaluate", "--store", str(path), "--runs", "4",
                                       "--max-hits", "10", "--seed", "1", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["mean_hits"] == summary["mean_hits"]
    assert "state_variables" not in summary  # the polynomial's variables are the paper's


def test_evaluate_set_changes_the_stored_world_for_the_evaluation_only(uninterrupted,
                                                                        lab1989) -> None:
    """``evaluate --set``: the practised learner in its world changed after practice. The
    world's name and hash say so, the runs are those of that world (as juggle gives them with
    the same learner and seed), and a bad setting is refused in one line."""
    import copy

    from juggler.experiments.juggle import juggle
    from juggler.experiments.practice import fitted_learner
    from juggler.world.params import apply_settings

    path, _ = uninterrupted
    setting = "cameras.latency_s=0.02"
    summary = evaluate(path, runs=3, max_hits=10, seed=1, settings=[setting])
    changed = apply_settings(lab1989, [setting])
    assert summary["world"] == f"lab1989 ({setting})"
    assert summary["world_hash"] == changed.parameter_hash() != lab1989.parameter_hash()
    with ExperienceStore.open(path) as store:
        learner, _ = fitted_learner(store)
    runs = juggle(changed, lambda: copy.deepcopy(learner), runs=3, max_hits=10, seed=1)
    assert [run["hits"] for run in summary["runs"]] == [run.hits for run in runs]
    assert_one_line_error(CliRunner().invoke(main, ["evaluate", "--store", str(path), "--set",
                                                    "cameras.bogus=1"]),
                          "--set cameras.bogus=1", "unknown key 'bogus'")


def test_evaluate_reports_the_state_variables_a_regression_learner_chose(lab1989,
                                                                         tmp_path) -> None:
    """lwr with features=auto picks its variables by leave-one-out; evaluate reports them
    (measured on this seed: x and y, the paper's own choice) and their error."""
    from juggler.learning.features import CANDIDATES

    path = tmp_path / "lwr.db"
    practice(lab1989, make_learner("lwr"), hits=30, seed=SEED, store_path=path)
    chosen = evaluate(path, runs=1, max_hits=3, seed=1)["state_variables"]
    assert chosen["features"] == "auto"
    assert chosen["selected"] and set(chosen["selected"]) <= set(CANDIDATES)
    assert 0.0 < chosen["cv_error_m2"] < 1.0
    result = CliRunner().invoke(main, ["evaluate", "--store", str(path), "--runs", "1",
                                       "--max-hits", "3", "--seed", "1"])
    assert result.exit_code == 0, result.output
    assert "state variables (auto): " + ", ".join(chosen["selected"]) in result.output


def test_evaluate_reports_the_sweet_spot_and_the_base_learners_variables(lab1989,
                                                                         tmp_path) -> None:
    """sweetspot on lab1989: evaluate reports the shift it found beside its base learner's
    state variables; on lab1989 its peak is trusted after 40 hits (measured on this seed:
    a shift of -27 mm in x, the side ground truth puts the true centre on)."""
    path = tmp_path / "sweetspot.db"
    practice(lab1989, make_learner("sweetspot", base="rls"), hits=40, seed=SEED,
             store_path=path)
    summary = evaluate(path, runs=1, max_hits=3, seed=1)
    spot = summary["sweet_spot"]
    assert spot["centre_se_m"] is not None and spot["centre_se_m"] <= 0.01
    assert spot["shift_m"] == spot["centre_m"] and -0.05 < spot["shift_m"][0] < -0.01
    assert summary["state_variables"]["features"] == "auto"
    result = CliRunner().invoke(main, ["evaluate", "--store", str(path), "--runs", "1",
                                       "--max-hits", "3", "--seed", "1"])
    assert result.exit_code == 0, result.output
    assert "sweet spot: landing target moved by (" in result.output


def test_evaluate_reports_the_sessions_spectral_radius(uninterrupted, lab1989,
                                                      tmp_path) -> None:
    """evaluate reports ρ(I - J G) of the session, with J estimated from its records: None
    for the polynomial (a batch fit, no gain), each iterative learner's fitted to the same
    records where they determine J, and a constant session's own, which is that of constant
    fitted to its records. An rls session of 30 hits, whose aims follow the state, does not
    determine J: no ρ, and the command says why."""
    from juggler.learning.stability import ITERATIVE, estimate_jacobian, session_rho

    path, _ = uninterrupted
    stability = evaluate(path, runs=1, max_hits=3, seed=1)["stability"]
    with ExperienceStore.open(path) as store:
        records = store.learned_records()
    estimate = estimate_jacobian(records)
    assert stability["n_records"] == estimate.n_records <= HITS
    np.testing.assert_array_equal(stability["jacobian"], estimate.matrix)
    assert stability["rho"] is None and stability["converges"] is None
    assert stability["determined"] is estimate.determined
    assert stability["aim_information_m2"] == estimate.aim_information_m2
    assert list(stability["iterative"]) == list(ITERATIVE)
    for name, rho in stability["iterative"].items():
        assert rho == session_rho(make_learner(name).fit(records), records), name
    # practice reports the same of the learner as its session left it (here, as refitted).
    assert uninterrupted[1]["stability"] == stability
    constant_path = tmp_path / "constant.db"
    practised = practice(lab1989, make_learner("constant"), hits=60, seed=SEED,
                         store_path=constant_path)
    summary = evaluate(constant_path, runs=1, max_hits=3, seed=1)["stability"]
    assert summary["determined"] is True  # its aims jump hit by hit, in every direction
    assert summary["rho"] == summary["iterative"]["constant"] is not None
    assert practised.stability == summary
    assert summary["converges"] == (summary["rho"] < 1.0)
    result = CliRunner().invoke(main, ["evaluate", "--store", str(constant_path), "--runs",
                                       "1", "--max-hits", "3", "--seed", "1"])
    assert result.exit_code == 0, result.output
    assert f"this learner {summary['rho']:.2f} (" in " ".join(result.output.split())
    rls_path = tmp_path / "rls.db"
    practice(lab1989, make_learner("rls"), hits=30, seed=SEED, store_path=rls_path)
    summary = evaluate(rls_path, runs=1, max_hits=3, seed=1)["stability"]
    assert summary["determined"] is False
    assert summary["rho"] is None and set(summary["iterative"].values()) == {None}
    result = CliRunner().invoke(main, ["evaluate", "--store", str(rls_path), "--runs", "1",
                                       "--max-hits", "3", "--seed", "1"])
    assert "do not determine J" in " ".join(result.output.split())


def test_store_leaves_a_file_that_is_not_a_store_as_it_was(tmp_path) -> None:
    """Practice into an existing file that is no store, or opening it, says so and changes
    nothing: no SQLite header written, no WAL files beside it."""
    for content in (b"", b"some notes\n"):
        path = tmp_path / "notes.txt"
        path.write_bytes(content)
        with pytest.raises(StoreError, match="exists and is not a juggler store"):
            ExperienceStore.create(path, {"seed": 0})
        with pytest.raises(StoreError, match="not a juggler store .not an SQLite file"):
            ExperienceStore.open(path)
        assert path.read_bytes() == content
        assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
    foreign = tmp_path / "other.db"
    with sqlite3.connect(foreign) as db:
        db.execute("CREATE TABLE t (x)")
    with pytest.raises(StoreError, match="no session/hits/runs tables"):
        ExperienceStore.open(foreign)
    with sqlite3.connect(foreign) as db:  # still in its own journal mode, not switched to WAL
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "delete"
    # Another program's database in WAL mode: a read-only look makes -wal and -shm files,
    # which must not be left beside it.
    wal = tmp_path / "wal.db"
    db = sqlite3.connect(wal)
    db.execute("PRAGMA journal_mode=WAL")
    with db:
        db.execute("CREATE TABLE t (x)")
    db.close()
    before = sorted(p.name for p in tmp_path.iterdir())
    assert "wal.db-wal" not in before  # its last connection checkpointed and removed it
    for attempt in (ExperienceStore.open, lambda path: ExperienceStore.create(path, {})):
        with pytest.raises(StoreError, match="not a juggler store"):
            attempt(wal)
        assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.parametrize(("edit", "fragment"), [
    ("DELETE FROM session WHERE key = 'learner'", "its session has no learner"),
    ("DELETE FROM session WHERE key = 'world_params'", "its session has no world_params"),
    ("UPDATE session SET value = 'not json' WHERE key = 'learner'",
     "its session entry 'learner' is not JSON"),
    ("UPDATE session SET value = '{\"learner\": \"nosuch\", \"params\": {}}' "
     "WHERE key = 'learner'", "its learner cannot be rebuilt: Unknown learner 'nosuch'"),
    ("UPDATE session SET value = '5' WHERE key = 'world_params'",
     "its world_params is 5, not a table of world sections"),
    ("UPDATE hits SET aim_x_m = 'abc' WHERE seq = (SELECT min(seq) FROM hits WHERE learned)",
     "run 0 hit 1 is not a valid hit (HitRecord.aim must be 3 finite numbers"),
    ("UPDATE hits SET state_hit_index = NULL WHERE seq = (SELECT min(seq) FROM hits WHERE "
     "learned)", "run 0 hit 1 is not a valid hit (HitState.hit_index must be an int >= 1"),
    ("ALTER TABLE hits DROP COLUMN aim_x_m", "its hits table has no column aim_x_m"),
    ("UPDATE hits SET result_x_m = NULL WHERE seq = (SELECT min(seq) FROM hits WHERE "
     "learned)", "run 0 hit 1 is marked learned but has no measured result"),
    ("DELETE FROM hits WHERE run = 0 AND hit = 1", "run 0's"),
    ("UPDATE hits SET learned = 1 - learned WHERE run = 0 AND hit = 1",
     "run 0 counts"),
    ("UPDATE runs SET hits = 1000 WHERE run = 0",
     "run 0 counts 1000 successful hits but holds fewer"),
    ("UPDATE hits SET run = -1 WHERE run = 0",
     "run -1 has hits but is neither finished nor the one under way"),
    ("DELETE FROM runs WHERE run = 0", "its finished runs are not numbered 0 to"),
])
def test_a_store_changed_by_hand_is_refused_in_one_line(uninterrupted, tmp_path, edit: str,
                                                         fragment: str) -> None:
    """A store whose session lost an entry, holds one that is not JSON, or names a learner
    that cannot be rebuilt (its file moved), a hit whose columns make no record, or a hits
    table without one of its columns, is refused in one line by evaluate; these gave
    tracebacks (KeyError, JSONDecodeError, LearnerSpecError, ValueError, sqlite3's)."""
    import shutil

    path, _ = uninterrupted
    copy = tmp_path / "edited.db"
    shutil.copy(path, copy)
    with sqlite3.connect(copy) as db:
        db.execute(edit)
    db.close()
    assert_one_line_error(CliRunner().invoke(main, ["evaluate", "--store", str(copy),
                                                    "--runs", "1"]),
                          f"store {copy}: {fragment}")


@pytest.mark.parametrize("page", [1, 2, 3])
def test_a_damaged_store_is_refused_in_one_line_by_every_command_that_reads_it(
        uninterrupted, tmp_path, page: int) -> None:
    """Bytes overwritten inside one of the file's pages (the session's, an index's, the
    hits'): SQLite's own check at opening finds it, so evaluate, soak and a resumed practice
    each say so in one line, before any work; they gave sqlite3's traceback, and a damaged
    index went unnoticed until a write."""
    import shutil

    path, _ = uninterrupted
    copy = tmp_path / f"damaged{page}.db"
    shutil.copy(path, copy)
    size = copy.stat().st_size
    with sqlite3.connect(path) as db:
        page_size = db.execute("PRAGMA page_size").fetchone()[0]
    db.close()
    assert (page + 1) * page_size <= size
    with copy.open("r+b") as f:
        f.seek(page * page_size + 8)
        f.write(bytes(range(7, 207)))
    for args in (["evaluate", "--runs", "1"], ["soak", "--hits", "2"],
                 ["practice", "--world", "lab1989", "--learner", "polynomial", "--hits",
                  str(HITS + 2), "--seed", str(SEED), "--resume"]):
        line = assert_one_line_error(CliRunner().invoke(main, [*args, "--store", str(copy)]),
                                     f"store {copy}: ")
        assert "restore a copy or delete it" in line, line


def test_a_truncated_store_is_called_damaged_and_a_folder_a_folder(uninterrupted,
                                                                     tmp_path) -> None:
    """A store cut short (a copy interrupted) was called 'not a juggler store (database disk
    image is malformed)'; a folder given as a store 'no such file'."""
    path, _ = uninterrupted
    cut = tmp_path / "cut.db"
    cut.write_bytes(path.read_bytes()[:3000])
    with pytest.raises(StoreError, match=r"cut.db: SQLite says 'database disk image is "
                                         r"malformed' \(a damaged file"):
        ExperienceStore.open(cut)
    with pytest.raises(StoreError, match="is a folder: expected a store file"):
        ExperienceStore.open(tmp_path)


def test_resuming_with_a_smaller_goal_says_it_was_passed_and_practises_nothing(
        uninterrupted, tmp_path) -> None:
    import shutil

    path, _ = uninterrupted
    copy = tmp_path / "copy.db"
    shutil.copy(path, copy)
    before = _hits(copy)
    result = CliRunner().invoke(main, ["practice", "--world", "lab1989", "--learner",
                                       "polynomial", "--seed", str(SEED), "--hits", "10",
                                       "--resume", "--store", str(copy)],
                                env={"COLUMNS": "400"})
    assert result.exit_code == 0, result.output
    assert (f"learned from {HITS} of 10 hits (passed before this call: the store already "
            "held more; nothing practised)") in result.stdout
    assert _hits(copy) == before


def _interrupted_copy(path: Path, tmp_path: Path, keep_learned: int) -> Path:
    """A copy of a finished store as a session killed in its last run leaves it: that run's
    hits after its first ``keep_learned`` learned ones gone, and its end not written."""
    copy = tmp_path / "interrupted.db"
    with sqlite3.connect(path) as source, sqlite3.connect(copy) as target:
        source.backup(target)
    with sqlite3.connect(copy) as db:
        last = db.execute("SELECT MAX(run) FROM runs").fetchone()[0]
        kept = db.execute("SELECT seq FROM hits WHERE run = ? AND learned = 1 ORDER BY seq",
                          (last,)).fetchall()[keep_learned - 1][0]
        db.execute("DELETE FROM hits WHERE run = ? AND seq > ?", (last, kept))
        db.execute("DELETE FROM runs WHERE run = ?", (last,))
    db.close()
    return copy


def test_a_resumed_run_that_replays_otherwise_than_stored_is_refused(uninterrupted, lab1989,
                                                                     tmp_path) -> None:
    """Resuming juggles a killed session's last run again from its drop and checks each hit
    it already holds: one that comes out otherwise (here a stored result altered) is refused,
    naming run and hit, and the store keeps what it held; the same hit unaltered is not
    written twice (``add_hit`` is False)."""
    path, _ = uninterrupted
    copy = _interrupted_copy(path, tmp_path, keep_learned=1)
    with sqlite3.connect(copy) as db:
        run, hit = db.execute("SELECT run, MIN(hit) FROM hits WHERE run = (SELECT MAX(run) "
                              "FROM hits) AND result_x_m IS NOT NULL").fetchone()
        db.execute("UPDATE hits SET result_x_m = result_x_m + 0.001 WHERE run = ? AND hit = ?",
                   (run, hit))
    db.close()
    before = _hits(copy)
    with pytest.raises(StoreError, match=f"run {run} hit {hit} replayed differently from what "
                                         "was stored"):
        practice(lab1989, make_learner("polynomial"), hits=HITS + 5, seed=SEED,
                 store_path=copy, resume=True)
    assert _hits(copy) == before
    with ExperienceStore.open(path) as store:
        (first,) = [dict(zip(HIT_COLUMNS, row[1:], strict=True)) for row in _hits(path)[:1]]
        assert store.add_hit(first) is False
    assert _hits(path)[:1] == [(1, *first.values())]


def test_a_session_with_a_smaller_goal_is_the_start_of_one_with_a_larger(
        uninterrupted, lab1989, tmp_path) -> None:
    """What ``compare --practice-hits`` below a store's and ``curve``'s budgets rely on: the
    first n records of a session are those of a session with goal n. A practice run's cap
    used to be the hits still to learn, so a run with refused swings could end by it in the
    smaller session and go on in the larger."""
    path, whole = uninterrupted
    for goal in (7, HITS - 3):
        small = practice(lab1989, make_learner("polynomial"), hits=goal, seed=SEED,
                         store_path=tmp_path / f"small{goal}.db")
        assert small.reached_goal
        with ExperienceStore.open(path) as large, ExperienceStore.open(small.store) as fresh:
            assert large.learned_records()[:goal] == fresh.learned_records()


def test_more_practice_into_a_finished_store_equals_a_fresh_session(uninterrupted, lab1989,
                                                                    tmp_path) -> None:
    """A finished session's last run was stopped by its goal; practising on must juggle that
    run on, as a session with the larger goal did, not start a new run (the store's numbers
    then depended on its history: the audit's 30.0 against 22.3 mean hits)."""
    path, whole = uninterrupted
    store = tmp_path / "grown.db"
    practice(lab1989, make_learner("polynomial"), hits=HITS // 2, seed=SEED,
             store_path=store)
    grown = practice(lab1989, make_learner("polynomial"), hits=HITS, seed=SEED,
                     store_path=store, resume=True).to_dict()
    for key in ("records_sha256", "hits_stored", "runs", "run_hits", "aimed_at_target_hits",
                "mean_hits", "hits_learned"):
        assert grown[key] == whole[key], key
    assert _hits(store) == _hits(path)
    # A larger goal with no runs left (--max-runs) keeps the goal-stopped run as it was.
    capped = tmp_path / "capped.db"
    first = practice(lab1989, make_learner("polynomial"), hits=HITS // 2, seed=SEED,
                     store_path=capped)
    before = _hits(capped)
    again = practice(lab1989, make_learner("polynomial"), hits=HITS, seed=SEED,
                     store_path=capped, resume=True, max_runs=first.runs - 1)
    assert _hits(capped) == before and again.hits_learned == HITS // 2
    assert not again.reached_goal
    # Killed once its goal was reached, before its last run's end was written: practising
    # on juggles that run on, and no other.
    killed = tmp_path / "killed_at_the_goal.db"
    practice(lab1989, make_learner("polynomial"), hits=HITS // 2, seed=SEED,
             store_path=killed)
    with sqlite3.connect(killed) as db:
        db.execute("DELETE FROM runs WHERE run = (SELECT MAX(run) FROM runs)")
    db.close()
    grown = practice(lab1989, make_learner("polynomial"), hits=HITS, seed=SEED,
                     store_path=killed, resume=True).to_dict()
    assert grown["records_sha256"] == whole["records_sha256"]


def test_an_interrupted_store_resumed_with_a_smaller_goal_practises_nothing(
        tmp_path) -> None:
    """An interrupted store that holds more than a smaller goal, in its unfinished run:
    nothing is juggled and nothing rewritten, its goal included. The unfinished run used to
    be juggled again with the smaller goal's cap, and ended in 'replayed differently from
    what was stored' (compare and curve added 'its folder holds the stores of another
    setting')."""
    ideal = load_world("ideal")  # one run, never a miss: the goal is all in it
    whole = practice(ideal, make_learner("none"), hits=12, seed=SEED,
                     store_path=tmp_path / "whole.db")
    assert whole.runs == 1
    copy = _interrupted_copy(Path(whole.store), tmp_path, keep_learned=8)
    with ExperienceStore.open(copy) as store:
        assert store.runs() == [] and len(store.learned_records()) == 8
        before = (_hits(copy), store.session())
    summary = practice(ideal, make_learner("none"), hits=5, seed=SEED, store_path=copy,
                       resume=True)
    assert summary.hits_learned == 8 and summary.reached_goal and summary.fitted
    with ExperienceStore.open(copy) as store:
        assert (_hits(copy), store.session()) == before
    # evaluate says that the session fell short of its goal.
    result = CliRunner().invoke(main, ["evaluate", "--store", str(copy), "--runs", "1",
                                       "--max-hits", "3", "--jobs", "1"],
                                env={"COLUMNS": "400"})
    assert result.exit_code == 0, result.output
    assert ("note: the session learned 8 of its 12-hit goal (interrupted?); practise on "
            "with juggler practice --resume") in result.stdout
    # With the larger goal the unfinished run is juggled again from its drop, and the
    # session ends as the uninterrupted one did.
    counts: list[int] = []
    resumed = practice(ideal, make_learner("none"), hits=12, seed=SEED, store_path=copy,
                       resume=True, progress=lambda n, total: counts.append(n))
    assert resumed.records_sha256 == whole.records_sha256
    # Its progress starts at what the store held and never goes back while the run is
    # juggled again up to there (it showed 1, 2, ... as if the hits were lost).
    assert counts[0] == 8 and counts == sorted(counts) and counts[-1] == 12


def test_a_store_is_made_whole_or_not_at_all(lab1989, tmp_path, monkeypatch) -> None:
    """A session killed while its store was being made left a half-made file under the
    store's name, which neither a new session ('not a juggler store') nor --resume ('schema
    version None') could use. It is now made under a hidden name and linked into place."""
    import juggler.experiments.store as store_module

    def killed(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(store_module.os, "link", killed)
    path = tmp_path / "s.db"
    with pytest.raises(KeyboardInterrupt):
        practice(lab1989, make_learner("none"), hits=1, seed=0, store_path=path)
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    # Killed just after the link, before this process opened it: the store is whole, in WAL
    # mode already (switching it under its name left a hot journal a read-only look refused).
    opened = store_module.ExperienceStore._connect

    def killed_on_opening(path):
        raise KeyboardInterrupt

    monkeypatch.setattr(store_module.ExperienceStore, "_connect", killed_on_opening)
    with pytest.raises(KeyboardInterrupt):
        practice(lab1989, make_learner("none"), hits=1, seed=0, store_path=path)
    monkeypatch.setattr(store_module.ExperienceStore, "_connect", opened)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.db"]
    assert path.read_bytes()[18:20] == b"\x02\x02"  # the header's WAL mode (sqlite.org)
    assert practice(lab1989, make_learner("none"), hits=1, seed=0, store_path=path,
                    resume=True).reached_goal
    path.unlink()
    for sidecar in tmp_path.iterdir():
        sidecar.unlink()
    # A half-made store from before (no session rows) is named for what it is.
    with sqlite3.connect(path) as db:
        db.executescript(store_module._SCHEMA)
    db.close()
    with pytest.raises(StoreError, match=f"store {path}: it holds no session and no hits "
                                         r"\(a juggler killed .*\): delete this file"):
        ExperienceStore.open(path)


def test_a_store_has_one_writer_at_a_time(uninterrupted, lab1989, tmp_path) -> None:
    """Two sessions writing one store (two --resume, or a sweep run again while a killed
    one's workers still practise) raced: the loser died with sqlite3's IntegrityError."""
    path, _ = uninterrupted
    copy = tmp_path / "copy.db"
    with sqlite3.connect(path) as source, sqlite3.connect(copy) as target:
        source.backup(target)
    with ExperienceStore.open(copy).claim():
        with pytest.raises(StoreError, match=f"store {copy} is being written by another "
                                             "juggler process"):
            practice(lab1989, make_learner("polynomial"), hits=HITS + 2, seed=SEED,
                     store_path=copy, resume=True)
        with ExperienceStore.open(copy) as reader:  # reading needs no claim
            assert reader.hit_count() > 0
    summary = practice(lab1989, make_learner("polynomial"), hits=HITS + 2, seed=SEED,
                       store_path=copy, resume=True)
    assert summary.reached_goal  # the claim went with the first writer's close


def _wait_for_hits(path: Path, child: subprocess.Popen, hits: int) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and child.poll() is None:
        if path.exists():
            try:
                with sqlite3.connect(path, timeout=1) as db:
                    if db.execute("SELECT COUNT(*) FROM hits").fetchone()[0] >= hits:
                        return
            except sqlite3.OperationalError:
                pass
        time.sleep(0.02)
    raise AssertionError("the session ended before it could be stopped")


def test_practice_stopped_by_sigterm_or_ctrl_c_says_how_to_go_on(uninterrupted,
                                                                 tmp_path) -> None:
    """SIGTERM ended a session silently (status 143) and Ctrl-C said only 'aborted'. Both
    now say where the hits are and how to go on, with the shell's status for the signal;
    the session then resumes to the uninterrupted records."""
    _, whole = uninterrupted
    path = tmp_path / "stopped.db"
    command = [sys.executable, "-m", "juggler.cli", "practice", "--world", "lab1989",
               "--learner", "polynomial", "--hits", str(HITS), "--seed", str(SEED),
               "--store", str(path), "--json"]
    for signum, what, extra in ((signal.SIGTERM, "terminated (SIGTERM)", []),
                                (signal.SIGINT, "interrupted", ["--resume"])):
        # Ctrl-C's default in the child: a suite started in the background by a shell
        # (``pytest &``) ignores SIGINT, its children inherit that, and Python then installs
        # no handler of its own, so the session would run on to its end.
        child = subprocess.Popen(command + extra, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True,
                                 preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        _wait_for_hits(path, child, 4 if signum == signal.SIGTERM else 8)
        child.send_signal(signum)
        stdout, stderr = child.communicate(timeout=60)
        assert child.returncode == 128 + signum, stderr
        assert stdout == ""
        hint = "go on with the same command" + ("" if extra else " and --resume")
        assert stderr.strip().splitlines()[-1] == (
            f"juggler: {what}: every settled hit is in the store {path}; {hint}"), stderr
        assert "Traceback" not in stderr
    result = CliRunner().invoke(main, command[3:] + ["--resume"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["records_sha256"] == whole["records_sha256"]


def test_a_store_is_made_and_claimed_where_links_and_locks_are_missing(lab1989, tmp_path,
                                                                      monkeypatch) -> None:
    """File systems without hard links (FAT, some network shares) or without flock: the
    store is still made (by a rename) and used (without a claim), not refused."""
    import fcntl

    import juggler.experiments.store as store_module

    def unsupported(*args):
        raise OSError(95, "Operation not supported")

    monkeypatch.setattr(store_module.os, "link", unsupported)
    monkeypatch.setattr(fcntl, "flock", unsupported)
    path = tmp_path / "s.db"
    summary = practice(lab1989, make_learner("none"), hits=2, seed=0, store_path=path)
    assert summary.reached_goal and summary.hits_stored > 0
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []
    with pytest.raises(StoreError, match="already exists"):
        practice(lab1989, make_learner("none"), hits=2, seed=0, store_path=path)


def test_practice_interrupted_before_its_store_exists_says_so(tmp_path, monkeypatch) -> None:
    """The hint named a store that was not made yet, and --resume then found no file."""
    import juggler.experiments.practice as practice_module

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(practice_module, "practice", interrupted)
    path = tmp_path / "never.db"
    result = CliRunner().invoke(main, ["practice", "--world", "ideal", "--hits", "3",
                                       "--store", str(path)])
    assert result.exit_code == 130
    assert result.stderr.strip().splitlines()[-1] == (
        f"juggler: interrupted: no store was made yet ({path}): the same command starts "
        "afresh")


def test_evaluate_says_a_session_stopped_at_its_max_runs(lab1989, tmp_path) -> None:
    path = tmp_path / "short.db"
    summary = practice(lab1989, make_learner("constant"), hits=HITS, seed=SEED,
                       store_path=path, max_runs=3)
    assert not summary.reached_goal
    result = CliRunner().invoke(main, ["evaluate", "--store", str(path), "--runs", "1",
                                       "--max-hits", "3", "--jobs", "1"],
                                env={"COLUMNS": "400"})
    assert result.exit_code == 0, result.output
    assert (f"note: the session learned {summary.hits_learned} of its {HITS}-hit goal (it "
            "stopped at --max-runs); practise on with juggler practice --resume and a larger "
            "--max-runs") in result.stdout


KILLED_WRITER = """
import os, sys
from juggler.experiments.practice import practice
from juggler.learning import make_learner
from juggler.world.params import load_world
import juggler.experiments.store as store

# Killed as a sweep's worker is, the store still open once its hits are in.
store.ExperienceStore.close = lambda self: os._exit(9)
practice(load_world("lab1989"), make_learner("none"), hits=3, seed=0, store_path=sys.argv[1])
"""


def test_a_sweep_stopped_folds_its_killed_workers_logs_into_the_stores(tmp_path) -> None:
    """An interrupted compare or curve left its running sessions' stores with ``-wal`` and
    ``-shm`` files beside them, holding their last hits: a copy of the stores folder's .db
    files alone lost them. Now the sweep folds them in as it stops (and a lost cluster too)."""
    from juggler.experiments.compare import map_into_stores

    path = tmp_path / "s.db"
    done = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 9, done.stderr
    assert Path(f"{path}-wal").exists()  # the killed writer's log

    class Interrupted:
        scheduler = None  # local workers (a cluster's may still be writing: left as it is)

        def map(self, fn, tasks, progress):
            raise KeyboardInterrupt

    task = (None,) * 7 + (str(path),)
    with pytest.raises(KeyboardInterrupt):
        map_into_stores(Interrupted(), None, [task], None)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.db"]
    with sqlite3.connect(f"file:{path}?mode=ro", uri=True) as db:  # the file alone
        assert db.execute("SELECT COUNT(*) FROM hits").fetchone()[0] >= 3


def test_default_bound_on_runs_is_within_what_max_runs_takes() -> None:
    """Ten runs a hit, but never more than ``--max-runs`` itself takes: a goal of a billion
    hits does not make a default of ten billion runs (soak's list of run lengths)."""
    from juggler import cli
    from juggler.experiments.practice import MAX_DEFAULT_RUNS, default_max_runs

    assert MAX_DEFAULT_RUNS == cli.MAX_RUNS
    assert default_max_runs(30) == 300
    assert default_max_runs(cli.MAX_HITS) == cli.MAX_RUNS


def test_sweep_sessions_stop_short_of_the_evaluation_stream(lab1989, tmp_path,
                                                            monkeypatch) -> None:
    """Practice run EVALUATION_STREAM would draw its cameras' noise from the generators of
    evaluation run 2 (the lab's keys, checked here), so a sweep's sessions stop before it."""
    from juggler.experiments import compare
    from juggler.seeding import spawned

    stream = compare.EVALUATION_STREAM
    practice_cameras = spawned(spawned(np.random.SeedSequence(0, spawn_key=(stream,)), 3)[2], 2)
    evaluation_run_2 = spawned(np.random.SeedSequence(0, spawn_key=(stream, 2)), 3)
    assert ([s.spawn_key for s in practice_cameras]
            == [s.spawn_key for s in evaluation_run_2[:2]])
    asked = {}
    monkeypatch.setattr(compare, "practice", lambda *a, **kw: asked.update(kw))
    compare.resumed_practice(lab1989, make_learner("none"), hits=10**6, seed=0,
                             store_path=tmp_path / "s.db")
    assert asked["max_runs"] == compare.MAX_SWEEP_RUNS == stream
    compare.resumed_practice(lab1989, make_learner("none"), hits=30, seed=0,
                             store_path=tmp_path / "s.db")
    assert asked["max_runs"] == 300


def test_user_learner_sessions_repeat_and_name_a_changed_file(lab1989, tmp_path) -> None:
    """A learner drawing random numbers practises the same session twice (its draws come
    from each run's seed), and a session practised by 5 hits then raised to 10 is the
    10-hit session; once its file changes, evaluate and --resume refuse the store by name
    (they would fit another learner's code to its hits)."""
    path = tmp_path / "exploring.py"
    path.write_text(EXPLORING_LEARNER)
    spec = f"{path}:Exploring"
    once = practice(lab1989, make_learner(spec), hits=10, seed=SEED, store_path=tmp_path / "a.db")
    again = practice(lab1989, make_learner(spec), hits=10, seed=SEED,
                     store_path=tmp_path / "b.db")
    assert once.records_sha256 == again.records_sha256
    practice(lab1989, make_learner(spec), hits=5, seed=SEED, store_path=tmp_path / "c.db")
    raised = practice(lab1989, make_learner(spec), hits=10, seed=SEED,
                      store_path=tmp_path / "c.db", resume=True)
    assert raised.records_sha256 == once.records_sha256
    with ExperienceStore.open(tmp_path / "a.db") as store:
        assert set(store.session()["learner_sources"]) == {spec}
    evaluate(tmp_path / "a.db", runs=1, max_hits=2, seed=1)
    path.write_text(EXPLORING_LEARNER + "# changed\n")
    with pytest.raises(StoreError, match=r"the learner's code has changed since the session "
                                         r"practised \(.*exploring.py: sha256 \w{12} then"):
        evaluate(tmp_path / "a.db", runs=1, max_hits=2, seed=1)
    with pytest.raises(StoreError, match="the learner's code has changed"):
        practice(lab1989, make_learner(spec), hits=20, seed=SEED, store_path=tmp_path / "a.db",
                 resume=True)
    practice(lab1989, make_learner("none"), hits=3, seed=SEED, store_path=tmp_path / "d.db")
    with ExperienceStore.open(tmp_path / "d.db") as store:  # juggler's own: its version says
        assert store.session()["learner_sources"] is None


@pytest.mark.parametrize("value", ["nan", "inf"])
def test_a_learner_parameter_that_is_not_finite_is_refused_before_a_store_is_made(
        tmp_path, value: str) -> None:
    """A user learner's NaN parameter made a session that could never be resumed (NaN equals
    nothing, and the store wrote it as JSON's non-standard NaN): refused up front, in one
    line, and no store is left behind."""
    (tmp_path / "offset.py").write_text(OFFSET_LEARNERS)
    store = tmp_path / "s.db"
    result = CliRunner().invoke(main, ["practice", "--world", "ideal", "--learner",
                                       f"{tmp_path / 'offset.py'}:Offset", "--param",
                                       f"dz={value}", "--hits", "3", "--store", str(store)])
    assert_one_line_error(result, f"parameter dz = {float(value)!r}: a store records")
    assert not store.exists()


def test_soak_with_a_store_juggles_the_stored_learner(uninterrupted) -> None:
    """`soak --store` was tested only where it refuses: the learner fitted from the store must
    be the one that juggles (the polynomial of the stored session, not no learning)."""
    path, _ = uninterrupted
    args = ["soak", "--hits", "30", "--seed", "3", "--jobs", "1", "--json"]
    stored = json.loads(CliRunner().invoke(main, [*args, "--store", str(path)]).stdout)
    unlearned = json.loads(CliRunner().invoke(main, [*args, "--world", "lab1989"]).stdout)
    assert stored["learner"]["learner"] == "polynomial"
    assert stored["world"] == unlearned["world"] == "lab1989"
    assert stored["run_lengths"]["hits"] != unlearned["run_lengths"]["hits"]
    from juggler.experiments.practice import fitted_learner
    from juggler.experiments.soak import soak
    from juggler.experiments.store import ExperienceStore

    with ExperienceStore.open(path) as store:
        learner, _ = fitted_learner(store, None)
    again = soak(load_world("lab1989"), learner, hits=30, seed=3)
    assert list(again.run_lengths.hits) == stored["run_lengths"]["hits"]
