"""The experience store: every practice hit, written as it happens, in one SQLite file.

Why SQLite (the standard library's ``sqlite3``) rather than Parquet: a practice session
writes one small row at a time and must survive being killed between any two of them. SQLite
commits each hit in its own transaction (write-ahead log, ``synchronous=FULL``), so a killed
session leaves every committed hit intact and nothing half-written; Parquet files are written
in row groups and would need a file per hit or a rewrite to be as safe. SQLite needs no extra
dependency, and the file opens in ``sqlite3``, pandas (``read_sql``) or DuckDB.

Tables
------
``session``
    One row per key (JSON values): ``world``, ``world_version``, ``world_hash`` (SHA-256 of the
    full world parameters), ``world_params`` (them), ``learner`` (its spec and parameters),
    ``seed``, ``juggler_version``, ``hits_goal``, ``max_runs``.
``hits``
    One row per planned hit, in order (``seq``): the robot's columns (its state estimate, the
    target, its aim, the result it measured, whether it was executed and learned from) and,
    separately, ground truth's (``true_*``: whether the ball came down on the paddle, the next
    landing and the apex). Learners are refitted from the robot's columns only.
``runs``
    One row per finished run: successful hits, its cap, and hits learned from.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sqlite3
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

from juggler.experiments.results import HitResult
from juggler.learning.records import HitRecord, HitState

SCHEMA_VERSION = 1
SESSION_KEYS = ("world", "world_version", "world_hash", "world_params", "learner", "seed")
"""The session entries every store has from its creation on: what rebuilds its world and
learner."""
SQLITE_HEADER = b"SQLite format 3\x00"
"""The first 16 bytes of every SQLite database file (sqlite.org/fileformat.html)."""

ROBOT_COLUMNS = (
    "run", "hit", "time_s", "executed", "learned", "aimed_at_target", "note",
    "state_hit_index", "state_x_m", "state_y_m", "state_vx_mps", "state_vy_mps",
    "state_vz_mps", "target_x_m", "target_y_m", "target_z_m", "aim_x_m", "aim_y_m", "aim_z_m",
    "result_x_m", "result_y_m", "result_z_m",
)
"""What the robot knew and measured about each hit (and whether its learner used it)."""
TRUTH_COLUMNS = ("true_success", "true_result_x_m", "true_result_y_m", "true_result_z_m")
"""Ground truth about each hit: for evaluation only, never given to a learner."""
HIT_COLUMNS = ROBOT_COLUMNS + TRUTH_COLUMNS

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS session (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS hits (
    seq INTEGER PRIMARY KEY,
    {", ".join(HIT_COLUMNS)},
    UNIQUE (run, hit)
);
CREATE TABLE IF NOT EXISTS runs (
    run INTEGER PRIMARY KEY, hits INTEGER NOT NULL, max_hits INTEGER NOT NULL,
    learned INTEGER NOT NULL
);
"""


class StoreError(ValueError):
    """A store that cannot be used as asked (one-line message naming the problem)."""


class SessionMismatchError(StoreError):
    """A store that holds another session (world, learner, seed or juggler version)."""


@dataclass(frozen=True)
class StoredHit:
    """One row of the ``hits`` table."""

    seq: int
    values: dict[str, Any]

    @property
    def run(self) -> int:
        return self.values["run"]

    def record(self) -> HitRecord | None:
        """The learner's record of this hit (robot columns only); None if not measured or
        not executed."""
        v = self.values
        if not v["executed"] or v["result_x_m"] is None:
            return None
        state = HitState(v["state_hit_index"], (v["state_x_m"], v["state_y_m"]),
                         (v["state_vx_mps"], v["state_vy_mps"], v["state_vz_mps"]))
        return HitRecord(state=state,
                         target=(v["target_x_m"], v["target_y_m"], v["target_z_m"]),
                         aim=(v["aim_x_m"], v["aim_y_m"], v["aim_z_m"]),
                         result=(v["result_x_m"], v["result_y_m"], v["result_z_m"]))


def hit_values(run: int, row: HitResult, *, learned: bool) -> dict[str, Any]:
    """The ``hits`` columns of one hit of run ``run`` (from 0)."""
    s = row.state
    result = row.result if row.result is not None else (None, None, None)
    return dict(zip(HIT_COLUMNS, (
        run, row.hit, row.time_s, int(row.executed), int(learned), int(row.aimed_at_target),
        row.note, s.hit_index, *s.contact_xy_m, *s.incoming_velocity_mps, *row.target,
        *row.aim, *result, int(row.success), *row.true_result), strict=True))


DAMAGED = "(a damaged file, or one changed by hand): restore a copy or delete it"
"""The end of the message for a store SQLite cannot read as a juggler store."""
READ_ONLY = ("the file or its folder is read-only, and a store is opened in SQLite's WAL mode, "
             "which writes beside it even to read it: make both writable, or copy the file "
             "to a folder that is")
"""Why a store that cannot be written cannot be used (even by ``evaluate``)."""


class ExperienceStore:
    """An open store file. Use :meth:`create` for a new session, :meth:`open` for an existing
    one; :meth:`check_writable` before any long work."""

    def __init__(self, path: Path, connection: sqlite3.Connection) -> None:
        self.path = path
        self._db = connection
        self._claim: BinaryIO | None = None  # the writer's lock (claim)
        info = os.stat(path)
        self._file_id = (info.st_dev, info.st_ino)  # the file opened (check_in_place)

    @contextlib.contextmanager
    def _sqlite(self) -> Iterator[None]:
        """SQLite's own errors inside the block (a malformed page, a column removed by hand)
        as one line naming the store, instead of a traceback from the query that met them."""
        try:
            yield
        except sqlite3.DatabaseError as exc:
            if "readonly" in str(exc):  # an intact file that cannot be written, not damage
                raise StoreError(f"store {self.path}: {READ_ONLY}") from None
            raise StoreError(f"store {self.path}: SQLite says {str(exc)!r} {DAMAGED}") from None

    def check_in_place(self) -> None:
        """Refuse a store whose file was removed or replaced under its name while this process
        wrote it (SQLite goes on writing the removed file, and its hits are then lost with
        it), rather than report them as stored."""
        try:
            now = os.stat(self.path)
        except OSError:
            now = None
        if now is None or (now.st_dev, now.st_ino) != self._file_id:
            raise StoreError(f"store {self.path} was removed or replaced while this session "
                             "wrote it: the hits it wrote are not in the file of that name")

    # ------------------------------------------------------------------ opening
    @staticmethod
    def check_writable(path: str | Path) -> Path:
        """Refuse, before the work starts, a store path whose folder does not exist or cannot
        be written."""
        _named(path)
        path = Path(path)
        folder = path.parent if str(path.parent) else Path(".")
        if not folder.is_dir():
            why = "is a file, not a folder" if folder.exists() else "does not exist"
            raise StoreError(f"store {path}: {folder} {why}")
        probe = folder / f".{path.name}.write-test"
        try:
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            raise StoreError(f"store {path}: cannot write in {folder} "
                             f"({exc.strerror or exc})") from None
        if path.exists() and path.is_dir():
            raise StoreError(f"store {path}: is a folder, expected a file")
        return path

    @classmethod
    def create(cls, path: str | Path, session: dict[str, Any]) -> ExperienceStore:
        """A new store holding ``session``; refuses a path that already exists."""
        path = cls.check_writable(path)
        taken = StoreError(f"store {path} already exists: continue its session with "
                           "--resume, or choose another file")
        if path.exists():
            if cls._foreign(path) is not None:
                raise StoreError(f"store {path}: the file exists and is not a juggler store: "
                                 "choose another file")
            raise taken
        # Made whole under a temporary name, then linked into place: a process killed while
        # making it leaves no half-made store under the name (which neither a new session
        # nor --resume could use), only a hidden .NAME.new-* file. In WAL mode before the
        # link: switching the linked file would write it under its name, and a kill then left
        # a hot rollback journal that a read-only look at the file cannot roll back.
        handle, name = tempfile.mkstemp(prefix=f".{path.name}.new-", dir=path.parent)
        os.close(handle)  # an empty file: SQLite makes a new database in it
        temporary = Path(name)
        try:
            with contextlib.closing(sqlite3.connect(temporary)) as db:
                db.execute("PRAGMA journal_mode=WAL")
                with db:
                    db.executescript(_SCHEMA)
                    db.executemany("INSERT INTO session VALUES (?, ?)",
                                   [(k, json.dumps(v)) for k, v in
                                    {"schema_version": SCHEMA_VERSION, **session}.items()])
            try:
                os.link(temporary, path)  # fails if the name was taken meanwhile
            except FileExistsError:
                raise taken from None
            except OSError:  # no hard links here (FAT, some network shares): a rename
                if path.exists():
                    raise taken from None
                os.replace(temporary, path)
        finally:
            for leftover in ("", "-wal", "-shm", "-journal"):
                Path(f"{temporary}{leftover}").unlink(missing_ok=True)
        return cls(path, cls._connect(path))

    @classmethod
    def open(cls, path: str | Path) -> ExperienceStore:
        """An existing store (for resuming or evaluating)."""
        _named(path)
        path = Path(path)
        if path.is_dir():
            raise StoreError(f"store {path}: is a folder: expected a store file (practice "
                             "--store FILE writes one)")
        if not path.is_file():
            raise StoreError(f"store {path}: no such file")
        folder = path.parent if str(path.parent) else Path(".")
        if not (os.access(path, os.R_OK | os.W_OK) and os.access(folder, os.W_OK)):
            raise StoreError(f"store {path}: {READ_ONLY}")
        reason = cls._foreign(path)
        if reason is not None:
            raise StoreError(f"store {path}: not a juggler store ({reason})")
        try:
            store = cls(path, cls._connect(path))
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"store {path}: SQLite says {str(exc)!r} {DAMAGED}") from None
        try:
            store._check_readable()
        except StoreError:
            store.close()
            raise
        with store._sqlite():
            rows = dict(store._db.execute("SELECT key, value FROM session"))
        for key, value in rows.items():
            try:
                json.loads(value)
            except (TypeError, json.JSONDecodeError):
                raise StoreError(f"store {path}: its session entry {key!r} is not JSON "
                                 "(the file was changed by hand?)") from None
        version = store.session().get("schema_version")
        if not rows:
            store.close()
            raise StoreError(f"store {path}: it holds no session and no hits (a juggler "
                             "killed while it made the store left it half-made): delete this "
                             "file")
        if version != SCHEMA_VERSION:
            raise StoreError(f"store {path}: schema version {version}, this juggler reads "
                             f"{SCHEMA_VERSION}")
        missing = [key for key in SESSION_KEYS if key not in rows]
        if missing:
            raise StoreError(f"store {path}: its session has no {', '.join(missing)} (the file "
                             "was changed by hand, or its session never started)")
        return store

    def _check_readable(self) -> None:
        """Refuse a file SQLite finds damaged (``PRAGMA quick_check``: every page, a few
        milliseconds for thousands of hits), or whose hits table lacks a column: found at
        opening, before any work, not by the query that first meets the damage."""
        with self._sqlite():
            problems = [row[0] for row in self._db.execute("PRAGMA quick_check")]
            columns = {row[1] for row in self._db.execute("PRAGMA table_info(hits)")}
        if problems != ["ok"]:
            first = " ".join(problems[0].split())  # a report may run over lines
            raise StoreError(f"store {self.path}: SQLite finds it damaged ({first:.100}) "
                             f"{DAMAGED}")
        missing = [c for c in HIT_COLUMNS if c not in columns]
        if missing:
            raise StoreError(f"store {self.path}: its hits table has no column "
                             f"{', '.join(missing)} {DAMAGED}")
        problem = self._inconsistency()
        if problem is not None:
            raise StoreError(f"store {self.path}: {problem} {DAMAGED}")

    def _inconsistency(self) -> str | None:
        """What in the hits and runs tables cannot have been written as a session juggles
        (rows lost, added or renumbered by hand), or None. As written: the finished runs are
        numbered 0, 1, 2, ..., each with its hits numbered 1 to n, as many of them learned
        from as its row says and at least as many hits as it counts successful; only the run
        after the last finished one may have hits and no row (interrupted)."""
        with self._sqlite():
            runs = {run: (hits, learned) for run, hits, learned
                    in self._db.execute("SELECT run, hits, learned FROM runs")}
            stored = {run: (n, first, last, learned) for run, n, first, last, learned
                      in self._db.execute("SELECT run, COUNT(*), MIN(hit), MAX(hit), "
                                          "SUM(learned != 0) FROM hits GROUP BY run")}
        if sorted(runs) != list(range(len(runs))):
            return f"its finished runs are not numbered 0 to {len(runs) - 1}"
        for run, (n, first, last, learned) in stored.items():
            if run not in runs and run != len(runs):
                return f"run {run} has hits but is neither finished nor the one under way"
            if (first, last) != (1, n):
                return f"run {run}'s {n} hits are not numbered 1 to {n}"
            if run in runs and learned != runs[run][1]:
                return (f"run {run} counts {runs[run][1]} hits learned from, its hits "
                        f"{learned}")
        for run, (hits, _) in runs.items():
            if hits > stored.get(run, (0,))[0]:
                return f"run {run} counts {hits} successful hits but holds fewer"
        return None

    @staticmethod
    def _foreign(path: Path) -> str | None:
        """Why the file at ``path`` is not a juggler store, or None if it is one; a
        :class:`StoreError` for an SQLite file that SQLite cannot read (damaged). Read-only:
        a file that is not a store is left exactly as it was (no WAL switch, no header), and
        so is its folder: a read-only look at a database in WAL mode makes its ``-wal`` and
        ``-shm`` files, which are removed again when the file is not a store."""
        with path.open("rb") as f:
            if f.read(len(SQLITE_HEADER)) != SQLITE_HEADER:
                return "not an SQLite file"
        companions = [Path(f"{path}{suffix}") for suffix in ("-wal", "-shm")]
        made = [c for c in companions if not c.exists()]
        try:
            with contextlib.closing(sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro",
                                                    uri=True)) as db:
                tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master")}
        except sqlite3.DatabaseError as exc:  # an SQLite file SQLite cannot read: damaged
            damaged: sqlite3.DatabaseError | None = exc
            reason: str | None = str(exc)
        else:
            damaged = None
            reason = (None if {"session", "hits", "runs"} <= tables
                      else "no session/hits/runs tables")
        if reason is not None:  # a store's own companions stay: its connection uses them
            for companion in made:
                companion.unlink(missing_ok=True)
        if damaged is not None:
            raise StoreError(f"store {path}: SQLite says {reason!r} {DAMAGED}")
        return reason

    @staticmethod
    def _connect(path: Path) -> sqlite3.Connection:
        db = sqlite3.connect(path, isolation_level="DEFERRED")
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=FULL")  # a committed hit survives a killed process
        return db

    def claim(self) -> ExperienceStore:
        """Make this process the store's only writer until :meth:`close`, or refuse in one
        line: two sessions writing one store (a second ``--resume``, a sweep run again while
        the workers of a killed one still practise) would race for its next hits.

        An advisory ``flock`` on the file (POSIX; SQLite's own locks are ``fcntl`` locks,
        which ``flock`` does not touch); the system drops it when the process ends, however
        it ends. Where ``fcntl`` is missing (Windows) nothing is claimed.
        """
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not on POSIX
            return self
        handle = self.path.open("rb")
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            raise StoreError(f"store {self.path} is being written by another juggler process "
                             "(a practice, compare or curve still running, or the workers of "
                             "one that was killed): wait for it to end, or stop it") from None
        except OSError:  # a file system without flock (some network shares): no claim
            handle.close()
            return self
        self._claim = handle
        return self

    def close(self) -> None:
        self._db.close()
        if self._claim is not None:  # after the connection: closing it drops SQLite's locks
            self._claim.close()
            self._claim = None

    def __enter__(self) -> ExperienceStore:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # ------------------------------------------------------------------ the session
    def session(self) -> dict[str, Any]:
        with self._sqlite():
            rows = list(self._db.execute("SELECT key, value FROM session"))
        return {k: json.loads(v) for k, v in rows}

    def set_session(self, key: str, value: Any) -> None:
        with self._sqlite(), self._db:
            self._db.execute("INSERT OR REPLACE INTO session VALUES (?, ?)",
                             (key, json.dumps(value)))

    def check_session(self, expected: dict[str, Any], keys: tuple[str, ...]) -> None:
        """Refuse to continue a session whose ``keys`` differ from ``expected``, naming the
        first mismatch."""
        stored = self.session()
        for key in keys:
            if stored.get(key) != expected[key]:
                path, held, asked = _first_difference(stored.get(key), expected[key], key)
                raise SessionMismatchError(f"store {self.path} holds a session with {path} "
                                           f"{_short(held)}, not {_short(asked)}")

    # ------------------------------------------------------------------ hits and runs
    def add_hit(self, values: dict[str, Any]) -> bool:
        """Write one hit in its own transaction; False (and nothing written) if that run's hit
        is already stored with the same values. A stored hit that differs raises: the session
        did not replay as it ran."""
        with self._sqlite():
            stored = self._db.execute(
                f"SELECT {', '.join(HIT_COLUMNS)} FROM hits WHERE run = ? AND hit = ?",
                (values["run"], values["hit"])).fetchone()
        if stored is not None:
            if tuple(stored) != tuple(values[c] for c in HIT_COLUMNS):
                raise StoreError(f"store {self.path}: run {values['run']} hit {values['hit']} "
                                 "replayed differently from what was stored")
            return False
        with self._sqlite(), self._db:
            self._db.execute(
                f"INSERT INTO hits ({', '.join(HIT_COLUMNS)}) "
                f"VALUES ({', '.join('?' * len(HIT_COLUMNS))})",
                tuple(values[c] for c in HIT_COLUMNS))
        return True

    def end_run(self, run: int, *, hits: int, max_hits: int, learned: int) -> None:
        with self._sqlite(), self._db:
            self._db.execute("INSERT OR REPLACE INTO runs VALUES (?, ?, ?, ?)",
                             (run, hits, max_hits, learned))

    def remove_run(self, run: int) -> None:
        """Remove run ``run`` (its hits and its end), in one transaction, so that it can be
        juggled again from its drop: the session's last run, stopped by a goal that a resumed
        session raises."""
        with self._sqlite(), self._db:
            self._db.execute("DELETE FROM hits WHERE run = ?", (run,))
            self._db.execute("DELETE FROM runs WHERE run = ?", (run,))

    def runs(self) -> list[tuple[int, int, int, int]]:
        """Finished runs: ``(run, hits, max_hits, learned)``, in order."""
        with self._sqlite():
            return list(self._db.execute("SELECT run, hits, max_hits, learned FROM runs "
                                         "ORDER BY run"))

    def hits(self, *, run: int | None = None) -> Iterator[StoredHit]:
        """Stored hits in order (of one run, if given)."""
        where, args = ("WHERE run = ?", (run,)) if run is not None else ("", ())
        with self._sqlite():
            rows = self._db.execute(
                f"SELECT seq, {', '.join(HIT_COLUMNS)} FROM hits {where} ORDER BY seq", args)
            for seq, *values in rows:
                yield StoredHit(seq, dict(zip(HIT_COLUMNS, values, strict=True)))

    def hit_count(self) -> int:
        with self._sqlite():
            return self._db.execute("SELECT COUNT(*) FROM hits").fetchone()[0]

    def learned_records(self, *, before_run: int | None = None) -> list[HitRecord]:
        """The records the learner learned from, in the order it did (of runs before
        ``before_run``, if given)."""
        records = []
        for stored in self.hits():
            if before_run is not None and stored.run >= before_run:
                break
            if stored.values["learned"]:
                record = self._record(stored)
                if record is None:  # learned from, so executed and measured when written
                    raise StoreError(
                        f"store {self.path}: run {stored.run} hit {stored.values['hit']} is "
                        f"marked learned but has no measured result of an executed swing "
                        f"{DAMAGED}")
                records.append(record)
        return records

    def _record(self, stored: StoredHit) -> HitRecord | None:
        """``stored.record()``, or one line naming the hit whose columns make no record."""
        try:
            return stored.record()
        except (TypeError, ValueError) as exc:
            raise StoreError(f"store {self.path}: run {stored.run} hit {stored.values['hit']} "
                             f"is not a valid hit ({exc}) {DAMAGED}") from None

    def runs_to_learn(self, hits: int) -> int | None:
        """Runs the session took to learn its first ``hits`` hits (the run of the last of
        them, plus one: runs count from 0), or None if it learned fewer."""
        seen = 0
        for stored in self.hits():
            if stored.values["learned"]:
                seen += 1
                if seen == hits:
                    return stored.run + 1
        return None

    def records_sha256(self) -> str:
        """SHA-256 of every stored hit in order, robot and ground-truth columns: two stores
        with the same digest hold the same records."""
        digest = hashlib.sha256()
        for stored in self.hits():
            row = [stored.values[c] for c in HIT_COLUMNS]
            digest.update(json.dumps(row, separators=(",", ":")).encode())
            digest.update(b"\n")
        return digest.hexdigest()


def _named(path: str | Path) -> None:
    """Refuse an empty store name (``--store ''``), which ``Path`` would read as the current
    folder."""
    if not str(path).strip():
        raise StoreError("store '': expected a file name, e.g. --store session.db")


def _first_difference(held: Any, asked: Any, name: str) -> tuple[str, Any, Any]:
    """Where two session values first differ, as ``(dotted name, held, asked)``: the learner
    ``{"learner": "constant", "params": {...}}`` of another parameter is named by that
    parameter (``learner.params.trials_per_iteration``), which a cut JSON text would hide."""
    while isinstance(held, dict) and isinstance(asked, dict):
        keys = sorted(set(held) | set(asked))
        key = next(k for k in keys if held.get(k) != asked.get(k))
        name, held, asked = f"{name}.{key}", held.get(key), asked.get(key)
    return name, held, asked


def _short(value: Any) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= 80 else text[:77] + "..."


def fold_in_log(path: str | Path) -> None:
    """Fold a store's write-ahead log into its file, where a writer killed before it closed
    the store (a sweep's worker, stopped with the sweep) left ``NAME-wal`` and ``NAME-shm``
    beside it. Its last hits are in that log: a copy of the file alone would lose them.
    SQLite folds the log in when its last connection closes; a writer still running on this
    machine keeps it open, and then nothing changes (not for a writer on another host, which
    SQLite's locks do not see: call this only where the writers were local). Best effort:
    the log is folded in anyway by the next run that opens the store."""
    path = Path(path)
    if not Path(f"{path}-wal").exists():
        return
    try:
        with contextlib.closing(sqlite3.connect(path)) as db:
            db.execute("SELECT count(*) FROM sqlite_master").fetchone()
    except sqlite3.Error:
        pass
