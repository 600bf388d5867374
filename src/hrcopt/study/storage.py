"""Storage of a study: one SQLite file in WAL mode with participants, sessions, puzzles and one
row per turn.

Durability: ``synchronous=FULL`` and one transaction per turn, committed before the robot's
answer is returned, so a crash (even a power cut) loses no acknowledged turn. Every write goes
through :meth:`StudyStore.transaction` (``BEGIN IMMEDIATE`` under a process-wide lock), so two
requests for the same session never interleave. The processes of one server on one file (the
workers of ``hrcopt serve --workers``, ``process_lock=True``) also queue their writers on an
exclusive ``flock`` of a file beside the database (``<db>-writer.lock``): each is woken as soon
as the previous one commits, where SQLite's own busy handler would sleep in steps of up to
100 ms (and give up after ``busy_timeout_s``). The lock file holds one number: when a writer
last found the database locked by another program, so that the writers of every process queued
meanwhile are told at once (a 503 within a second), not each after its own wait. SQLite's locking
still guards the database against any other program. Reads use one read-only connection per thread
and do not wait for the writer (WAL). Nothing here knows the rules of a turn: that is
:mod:`hrcopt.study.session`.

Failures of the database itself are our own errors, each one sentence, and never a hang: a
database locked by another process is :class:`StorageBusyError` after at most
``busy_timeout_s`` (0.4 s by default), a read-only one :class:`StorageReadOnlyError`,
a damaged one :class:`StorageCorruptError`. An archived study (a read-only file or folder) is
opened with ``read_only=True``: everything can be read and exported, nothing written.
"""

from __future__ import annotations

import json
import os
import sqlite3
import struct
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import quote

from hrcopt.errors import HrcoptError

#: the version of the schema below; an older study is migrated when it is opened (:data:`MIGRATIONS`)
SCHEMA_VERSION = 2
#: how long a request waits for a database locked by another process before it is told to retry
BUSY_TIMEOUT_S = 0.4
#: how long a write may wait in all: behind the other writes of this process and of the other
#: processes of the same server (``hrcopt serve --workers``), and for a lock another program
#: holds. Past it the write is told busy (a 503 within a second: the page retries, and its move
#: keeps the time it was received, :mod:`hrcopt.service.app`)
QUEUE_TIMEOUT_S = 0.9
#: the file beside the database on which the writers of all processes queue
WRITER_LOCK_SUFFIX = "-writer.lock"
#: longest pause between two tries of the writers' lock held by another process
_LOCK_POLL_S = 0.0005

try:
    import fcntl
except ImportError:  # pragma: no cover - not on Linux or macOS
    fcntl = None  # type: ignore[assignment]

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS puzzles (
    id TEXT PRIMARY KEY,                -- a puzzle's id, or the name of the task a session plays
    name TEXT NOT NULL,
    kind TEXT NOT NULL,
    size INTEGER NOT NULL,              -- cubes of a puzzle, units of a task
    definition TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS participants (
    id TEXT PRIMARY KEY,                -- pseudonymous id, never a name
    access_key TEXT NOT NULL UNIQUE,    -- what the participant page presents
    created_at REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS sessions (
    id TEXT PRIMARY KEY,
    participant_id TEXT NOT NULL REFERENCES participants(id),
    position INTEGER NOT NULL,          -- order in the participant's protocol, from 1
    kind TEXT NOT NULL,                 -- training or study
    puzzle_id TEXT NOT NULL REFERENCES puzzles(id),
    puzzle TEXT NOT NULL,               -- what is played, as played (JSON): the puzzle, or the task
    case_name TEXT NOT NULL,            -- the robot's metric set: C1, C2, C3 or a task's own
    i1 REAL, i2 REAL,                   -- the puzzle's human model, for C3
    human_times TEXT NOT NULL,          -- JSON accounted seconds of the human's actions (the puzzle: g, w, b)
    robot_times TEXT NOT NULL,          -- JSON accounted seconds of the robot's actions (the puzzle: g, w, c)
    turn_limit_s REAL NOT NULL,         -- a turn not played in time is a pass
    robot_delay_s REAL,                 -- seconds before the answer is shown; NULL: the robot's time
    status TEXT NOT NULL CHECK (status IN ('pending', 'active', 'finished')),
    board TEXT NOT NULL,                -- JSON [[slot, cube], ...] after the last turn (the puzzle's; [] for a task)
    created_at REAL NOT NULL,
    started_at REAL,
    finished_at REAL,
    human_turn_started_at REAL,         -- when the current human turn's clock started
    resumes INTEGER NOT NULL DEFAULT 0,
    task TEXT NOT NULL DEFAULT 'assembly',      -- the task's registered name (schema 2)
    task_parameters TEXT NOT NULL DEFAULT '{}', -- JSON: its parameters (schema 2)
    humans TEXT,                        -- JSON {agent: {action: p}}: the robot's model of the humans (schema 2)
    state TEXT,                         -- JSON: the task's state after the last turn (schema 2)
    UNIQUE (participant_id, position)
);
CREATE TABLE IF NOT EXISTS turns (
    session_id TEXT NOT NULL REFERENCES sessions(id),
    k INTEGER NOT NULL,                 -- iteration number, from 1
    human_action TEXT NOT NULL,         -- one of the human's actions in the task
    human_cube TEXT, human_slot TEXT,
    timed_out INTEGER NOT NULL,
    human_duration_s REAL NOT NULL,     -- measured by the server's clock
    client_duration_s REAL,             -- measured by the page, when it sent one
    human_time_s REAL NOT NULL,         -- accounted: t_h of the action
    robot_action TEXT,                  -- one of the robot's actions; NULL: the human completed the task
    robot_cube TEXT, robot_slot TEXT, robot_says TEXT,
    robot_time_s REAL NOT NULL,         -- accounted: t_r of the reaction (0 when none)
    robot_shown_after_s REAL NOT NULL,  -- the answer was shown this long after the commit
    iteration_time_s REAL NOT NULL,     -- accounted: human_time_s + robot_time_s (Table 3)
    utilities TEXT,                     -- JSON {action: U} of each robot action (Eq. 12)
    t_c1 REAL, t_c2 REAL,               -- Eq. 15, for C3
    board_after TEXT,                   -- the puzzle's board after the turn (NULL for a task)
    placed_after INTEGER NOT NULL,      -- cubes placed / units done after the turn
    wrong_after INTEGER,                -- wrong cubes after the turn (NULL for a task)
    turn_started_at REAL NOT NULL,
    acted_at REAL NOT NULL,
    committed_at REAL NOT NULL,
    human_legal TEXT,                   -- JSON: the human's actions possible in this turn (schema 2)
    state_after TEXT,                   -- JSON: the task's state after the turn (schema 2)
    PRIMARY KEY (session_id, k)
);
CREATE INDEX IF NOT EXISTS sessions_by_participant ON sessions(participant_id, position);
"""

#: the columns of the turns table, in order
TURN_COLUMNS = ("session_id", "k", "human_action", "human_cube", "human_slot", "timed_out", "human_duration_s",
                "client_duration_s", "human_time_s", "robot_action", "robot_cube", "robot_slot", "robot_says", "robot_time_s",
                "robot_shown_after_s", "iteration_time_s", "utilities", "t_c1", "t_c2", "board_after", "placed_after",
                "wrong_after", "turn_started_at", "acted_at", "committed_at", "human_legal", "state_after")
_V1_TURN_COLUMNS = TURN_COLUMNS[:-2]


def _turns_table(name: str) -> str:
    """The CREATE TABLE statement of the turns table, under ``name``."""
    start = SCHEMA.index("CREATE TABLE IF NOT EXISTS turns")
    return SCHEMA[start:SCHEMA.index(");", start) + 2].replace("IF NOT EXISTS turns", name, 1)


#: Each step takes a study from the version before it to its number, in the open write transaction.
#: 2: any task: sessions record the task, its parameters, the robot's model of the humans and the
#: task's state; a turn records the human's possible actions and the task's state after it; the
#: actions are no longer checked against the puzzle's (a task names its own). A puzzle session of
#: version 1 gets task 'assembly' and its state from its last turn (placed, wrong).
MIGRATIONS = {
    2: (
        "ALTER TABLE sessions ADD COLUMN task TEXT NOT NULL DEFAULT 'assembly'",
        "ALTER TABLE sessions ADD COLUMN task_parameters TEXT NOT NULL DEFAULT '{}'",
        "ALTER TABLE sessions ADD COLUMN humans TEXT",
        "ALTER TABLE sessions ADD COLUMN state TEXT",
        _turns_table("turns_v2"),
        f"INSERT INTO turns_v2 ({', '.join(_V1_TURN_COLUMNS)}) SELECT {', '.join(_V1_TURN_COLUMNS)} FROM turns",
        "UPDATE turns_v2 SET state_after = json_object('placed', placed_after, 'wrong', json(CASE WHEN wrong_after > 0 "
        "THEN 'true' ELSE 'false' END))",
        "DROP TABLE turns",
        "ALTER TABLE turns_v2 RENAME TO turns",
        "UPDATE sessions SET state = COALESCE((SELECT state_after FROM turns WHERE turns.session_id = sessions.id "
        "ORDER BY k DESC LIMIT 1), json_object('placed', 0, 'wrong', json('false')))",
        "UPDATE sessions SET humans = json_object('human', json_object('g', i1, 'w', i2, 'b', 1 - i1 - i2)) "
        "WHERE i1 IS NOT NULL",
    ),
}

#: SQLite's primary result codes of a failure of the file itself, not of one request
_FILE_FAILURES = frozenset({sqlite3.SQLITE_FULL, sqlite3.SQLITE_IOERR, sqlite3.SQLITE_READONLY, sqlite3.SQLITE_CORRUPT,
                            sqlite3.SQLITE_NOTADB, sqlite3.SQLITE_CANTOPEN})

TABLES = ("participants", "sessions", "puzzles", "turns")
_ORDER = {"turns": "session_id, k", "sessions": "created_at, participant_id, position", "participants": "created_at, id",
          "puzzles": "id"}


class StorageError(HrcoptError):
    """The study database cannot be opened or is not a study database."""


class StorageBusyError(StorageError):
    """The database is locked by another process: the request changed nothing; retry."""


class StorageReadOnlyError(StorageError):
    """The database (or its folder) cannot be written: it can be read and exported."""


class StorageCorruptError(StorageError):
    """The file is damaged or is not a study database."""


def _locked(path: str) -> StorageBusyError:
    """A write refused: another process holds the lock of the study file ``path``."""
    return StorageBusyError(f"the study database {Path(path).name!r} is locked by another process; nothing was changed, "
                            "retry in a moment")


def storage_error(exc: sqlite3.Error, path: str) -> StorageError:
    """Our error, in one sentence, for an error of SQLite on the study file ``path``."""
    code = getattr(exc, "sqlite_errorcode", None)
    primary = None if code is None else code & 0xFF
    text = str(exc)
    path = Path(path).name  # what a participant may be shown: not where the file lives
    if primary in (sqlite3.SQLITE_BUSY, sqlite3.SQLITE_LOCKED) or "locked" in text or "busy" in text:
        return _locked(path)
    if primary == sqlite3.SQLITE_READONLY or "readonly" in text or "read-only" in text:
        return StorageReadOnlyError(f"the study database {path!r} is read-only ({text}); it can be read and exported, not written")
    if primary in (sqlite3.SQLITE_CORRUPT, sqlite3.SQLITE_NOTADB) or "malformed" in text or "not a database" in text:
        return StorageCorruptError(f"the study database {path!r} is damaged or not a study database ({text})")
    return StorageError(f"the study database {path!r} cannot be used: {text}")


class StudyStore:
    """One SQLite study file (``":memory:"`` for a throw-away session).

    ``read_only=True`` opens an existing file for reading only (an archived study: the file or
    its folder may be read-only); every write then raises :class:`StorageReadOnlyError`.
    ``process_lock=True``: the writers queue on ``<db>-writer.lock`` too, for several processes
    of one server writing the same file (see the module's note)."""

    def __init__(self, path: str | Path, *, read_only: bool = False, busy_timeout_s: float = BUSY_TIMEOUT_S,
                 process_lock: bool = False) -> None:
        self.path = str(path)
        self.process_lock = process_lock
        self.read_only = read_only
        self.busy_timeout_s = busy_timeout_s
        self._immutable = False
        self._busy_at = float("-inf")
        self._all_readers: list[sqlite3.Connection] = []
        self._lock = threading.RLock()
        self._readers_lock = threading.Lock()  # not the writers' lock: a reader never waits for a write
        self._readers = threading.local()
        self._conn: sqlite3.Connection | None = None
        self._memory: sqlite3.Connection | None = None  # an older archived study, migrated in memory
        self._writer_lock: int | None = None  # file descriptor of <db>-writer.lock, opened at the first write
        self._write_failure: str | None = None  # why the last write failed, if the file itself failed it
        memory = self.path == ":memory:"
        if memory and read_only:
            raise StorageError("an in-memory study cannot be opened read-only")
        if not memory:
            file = Path(self.path)
            parent = file.resolve().parent
            if not parent.is_dir():
                raise StorageError(f"cannot create the study database {self.path!r}: directory {str(parent)!r} does not exist")
            if read_only and not file.is_file():
                raise StorageError(f"no study database at {self.path!r}")
        try:
            if read_only:
                version = self._check(self._reader())
                if version < SCHEMA_VERSION:
                    self._migrated_copy(version)
            else:
                self._conn = self._connect(self.path)
                self._conn.execute("PRAGMA journal_mode=WAL")
                self._conn.execute("PRAGMA synchronous=FULL")
                self._conn.execute("PRAGMA foreign_keys=ON")
                version = self._check(self._conn)
                if version is None:
                    self._conn.executescript(SCHEMA)
                    self._conn.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
                elif version < SCHEMA_VERSION:
                    with self.transaction() as db:
                        migrate(db, version)
        except sqlite3.Error as exc:
            error = storage_error(exc, self.path)
            if isinstance(error, StorageCorruptError):
                raise StorageCorruptError(f"{self.path!r} is not a usable study database: {exc}") from None
            raise error from None

    def _connect(self, target: str, uri: bool = False) -> sqlite3.Connection:
        conn = sqlite3.connect(target, uri=uri, check_same_thread=False, isolation_level=None, timeout=self.busy_timeout_s)
        conn.row_factory = sqlite3.Row
        conn.execute(f"PRAGMA busy_timeout={int(self.busy_timeout_s * 1000)}")
        return conn

    def _check(self, conn: sqlite3.Connection) -> int | None:
        """The schema version of an existing study (None: a new, empty file); anything else
        (another program's database, a version newer than this hrcopt's) is refused."""
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not tables:
            if self.read_only:
                raise StorageError(f"{self.path!r} is empty: not a study database")
            return None
        row = conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone() if "meta" in tables else None
        if row is None:
            raise StorageCorruptError(f"{self.path!r} is not a study database (its tables: {', '.join(sorted(tables))})")
        version = int(row[0]) if str(row[0]).isdigit() else None
        if version is None or not 1 <= version <= SCHEMA_VERSION:  # a newer hrcopt's study may have other tables
            raise StorageError(f"{self.path!r} has study schema version {row[0]}; this hrcopt reads versions 1 to {SCHEMA_VERSION}")
        if not set(TABLES) <= tables:
            raise StorageCorruptError(f"{self.path!r} is not a study database (its tables: {', '.join(sorted(tables))})")
        return version

    def _migrated_copy(self, version: int) -> None:
        """An archived study of an older ``version``, opened read-only: the file is left as it is
        and read through a copy in memory, migrated (a study is small)."""
        memory = sqlite3.connect(":memory:", check_same_thread=False, isolation_level=None)
        self._reader().backup(memory)
        memory.row_factory = sqlite3.Row
        memory.execute("BEGIN")
        migrate(memory, version)
        memory.execute("COMMIT")
        memory.execute("PRAGMA query_only=ON")
        self._memory = memory

    def _reader(self) -> sqlite3.Connection:
        """This thread's read-only connection (the writer's own for an in-memory study, the
        migrated copy's for an older archived one)."""
        if self.path == ":memory:":
            return self._conn  # type: ignore[return-value]
        if self._memory is not None:
            return self._memory
        conn = getattr(self._readers, "conn", None)
        if conn is None:
            target = f"file:{quote(str(Path(self.path).resolve()))}?mode=ro"
            conn = self._connect(target + ("&immutable=1" if self._immutable else ""), uri=True)
            try:
                conn.execute("SELECT 1 FROM sqlite_master LIMIT 1").fetchall()
            except sqlite3.OperationalError as exc:
                # A WAL file in a read-only folder cannot get its shared-memory index: an
                # archived study is read as immutable, unless changes are still in its WAL.
                if not self.read_only or "readonly" not in str(exc) and "unable to open" not in str(exc):
                    raise
                conn.close()
                wal = Path(self.path + "-wal")
                if wal.is_file() and wal.stat().st_size > 0:
                    raise StorageReadOnlyError(
                        f"the study database {self.path!r} has changes not yet merged from {str(wal)!r} and its folder is "
                        "read-only: copy both files into a writable folder and open the copy") from None
                self._immutable = True
                conn = self._connect(target + "&immutable=1", uri=True)
            conn.execute("PRAGMA query_only=ON")
            self._readers.conn = conn
            with self._readers_lock:
                self._all_readers.append(conn)
        return conn

    @property
    def journal_mode(self) -> str:
        return self.query("PRAGMA journal_mode")[0]["journal_mode"]

    def writable(self) -> tuple[bool, str | None]:
        """Whether a turn could be recorded now, and if not why: tried for real on a separate
        connection (a write transaction begun and rolled back at once, waiting 0.1 s at most),
        so it never waits behind a stalled writer."""
        if self.read_only:
            return False, f"the study database {self.path!r} is open read-only"
        if self._write_failure is not None:  # a full disk lets a transaction begin, not commit
            return False, f"the last write failed: {self._write_failure}"
        if self.path == ":memory:":
            return True, None
        try:
            probe = sqlite3.connect(self.path, timeout=0.1, isolation_level=None)
        except sqlite3.Error as exc:
            return False, str(storage_error(exc, self.path))
        try:
            probe.execute("BEGIN IMMEDIATE")
            probe.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
            probe.execute("ROLLBACK")
            return True, None
        except sqlite3.Error as exc:
            return False, str(storage_error(exc, self.path))
        finally:
            probe.close()

    def checkpoint(self) -> None:
        """Merge the WAL into the database file and empty it (``wal_checkpoint(TRUNCATE)``): the
        file alone is then the whole study, a copy of it too. A checkpoint another process
        keeps from finishing (a reader, a writer) is left to SQLite's next one."""
        if self._conn is None or self.path == ":memory:":
            return
        with self._lock:
            try:
                self._conn.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchall()
            except sqlite3.Error:
                pass  # busy or read-only: the WAL is still read with the file

    def close(self) -> None:
        """Close every connection (the last one to close merges the WAL into the file)."""
        with self._lock, self._readers_lock:
            for reader in self._all_readers:
                if reader is not self._conn:
                    reader.close()
            self._all_readers.clear()
            self._readers = threading.local()
            if self._conn is not None:
                self._conn.close()
            if self._memory is not None:
                self._memory.close()
                self._memory = None
            if self._writer_lock is not None:
                os.close(self._writer_lock)
                self._writer_lock = None

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """One write transaction: committed (and synced) on exit, rolled back on an error.

        Writers of this process queue for the connection (each turn takes milliseconds); a
        database locked by another process is reported after ``busy_timeout_s``, and the writers
        that queued meanwhile are told at once instead of each waiting as long again."""
        if self._conn is None:
            raise StorageReadOnlyError(f"the study database {Path(self.path).name!r} is open read-only; it can be read and "
                                       "exported, not written")
        queued_at = time.monotonic()
        if not self._lock.acquire(timeout=QUEUE_TIMEOUT_S):
            raise StorageBusyError(f"the study database {Path(self.path).name!r} is busy; nothing was changed, retry in a moment")
        locked = False
        try:
            if self._busy_at >= queued_at:  # found locked while this writer queued
                raise _locked(self.path)
            deadline = queued_at + QUEUE_TIMEOUT_S
            locked = self._lock_writers(deadline)
            if locked and self._shared_busy_at() >= queued_at:  # another process's writer found it locked meanwhile
                raise _locked(self.path)
            # SQLite's busy handler waits for another program's lock until the same deadline at most
            wait_ms = max(1, int(1000 * min(self.busy_timeout_s, deadline - time.monotonic())))
            try:
                self._conn.execute(f"PRAGMA busy_timeout={wait_ms}")
                self._conn.execute("BEGIN IMMEDIATE")
            except sqlite3.Error as exc:
                error = storage_error(exc, self.path)
                if isinstance(error, StorageBusyError):
                    self._busy_at = time.monotonic()
                    if locked:  # told to the other processes' writers too, in the lock file
                        os.pwrite(self._writer_lock, struct.pack("d", self._busy_at), 0)  # type: ignore[arg-type]
                raise error from None
            try:
                yield self._conn
            except sqlite3.Error as exc:
                self._rollback()
                raise self._failed_write(exc) from None
            except BaseException:
                self._rollback()
                raise
            try:
                self._conn.execute("COMMIT")
            except sqlite3.Error as exc:
                self._rollback()
                raise self._failed_write(exc) from None
            self._write_failure = None
        finally:
            if locked:
                fcntl.flock(self._writer_lock, fcntl.LOCK_UN)
            self._lock.release()

    def _failed_write(self, exc: sqlite3.Error) -> StorageError:
        """Our error for a write that failed; a failure of the file itself (a full disk, an I/O
        error, a file made read-only or damaged) is kept for :meth:`writable` until a write
        succeeds again."""
        error = storage_error(exc, self.path)
        code = getattr(exc, "sqlite_errorcode", None)
        if code is not None and code & 0xFF in _FILE_FAILURES:
            self._write_failure = str(error)
        return error

    def _shared_busy_at(self) -> float:
        """When a writer of any process on this file last found the database locked by another
        program (monotonic, the system's clock shared by its processes), from the lock file."""
        stamp = os.pread(self._writer_lock, 8, 0)  # type: ignore[arg-type]
        return struct.unpack("d", stamp)[0] if len(stamp) == 8 else float("-inf")

    def _lock_writers(self, deadline: float) -> bool:
        """Take the writers' lock shared by the processes on this file (see the module's note);
        False where there is none (not asked for, an in-memory study, no ``flock``, a folder
        where the lock file cannot be made: SQLite's busy handler then arbitrates alone). Past
        ``deadline`` (monotonic) the database is reported busy."""
        if not self.process_lock or fcntl is None or self.path == ":memory:":
            return False
        if self._writer_lock is None:
            try:
                self._writer_lock = os.open(self.path + WRITER_LOCK_SUFFIX, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o600)
            except OSError:
                return False
        pause = 0.0001
        while True:
            try:
                fcntl.flock(self._writer_lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return True
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    raise StorageBusyError(f"the study database {Path(self.path).name!r} is busy with other writers; nothing was "
                                           "changed, retry in a moment") from None
                time.sleep(pause)
                pause = min(2 * pause, _LOCK_POLL_S)

    def _rollback(self) -> None:
        try:
            self._conn.execute("ROLLBACK")  # type: ignore[union-attr]
        except sqlite3.Error:
            pass  # SQLite rolled back already (e.g. on a full disk)

    @contextmanager
    def snapshot(self) -> Iterator[None]:
        """Reads inside the block see one consistent state of the database (one read
        transaction), even while turns are being recorded."""
        conn = self._reader()
        if conn.in_transaction or conn is self._conn or conn is self._memory:
            yield
            return
        try:
            conn.execute("BEGIN")
        except sqlite3.Error as exc:
            raise storage_error(exc, self.path) from None
        try:
            yield
        finally:
            conn.execute("COMMIT")

    def query(self, sql: str, params: tuple | dict = ()) -> list[dict]:
        conn = self._reader()
        try:
            if conn is self._conn or conn is self._memory:
                with self._lock:
                    return [dict(r) for r in conn.execute(sql, params).fetchall()]
            return [dict(r) for r in conn.execute(sql, params).fetchall()]
        except sqlite3.Error as exc:
            raise storage_error(exc, self.path) from None

    def one(self, sql: str, params: tuple | dict = ()) -> dict | None:
        rows = self.query(sql, params)
        return rows[0] if rows else None

    # -- rows -------------------------------------------------------------------------------
    def participant(self, participant_id: str) -> dict | None:
        return self.one("SELECT * FROM participants WHERE id = ?", (participant_id,))

    def participant_by_key(self, key: str) -> dict | None:
        return self.one("SELECT * FROM participants WHERE access_key = ?", (key,))

    def participants(self) -> list[dict]:
        return self.query("SELECT * FROM participants ORDER BY created_at, id")

    def session(self, session_id: str) -> dict | None:
        return self.one("SELECT * FROM sessions WHERE id = ?", (session_id,))

    def sessions(self, participant_id: str | None = None) -> list[dict]:
        if participant_id is None:
            return self.query("SELECT * FROM sessions ORDER BY created_at, participant_id, position")
        return self.query("SELECT * FROM sessions WHERE participant_id = ? ORDER BY position", (participant_id,))

    def turns(self, session_id: str | None = None) -> list[dict]:
        if session_id is None:
            return self.query("SELECT * FROM turns ORDER BY session_id, k")
        return self.query("SELECT * FROM turns WHERE session_id = ? ORDER BY k", (session_id,))

    def table(self, name: str) -> list[dict]:
        if name not in TABLES:
            raise StorageError(f"unknown table {name!r}; expected one of {', '.join(TABLES)}")
        return self.query(f"SELECT * FROM {name} ORDER BY {_ORDER[name]}")  # noqa: S608 - name is checked above

    def columns(self, name: str) -> list[str]:
        if name not in TABLES:
            raise StorageError(f"unknown table {name!r}; expected one of {', '.join(TABLES)}")
        return [r["name"] for r in self.query(f"PRAGMA table_info({name})")]


def migrate(db: sqlite3.Connection, version: int) -> None:
    """Bring a study of schema ``version`` to :data:`SCHEMA_VERSION`, in ``db``'s open
    transaction (each step of :data:`MIGRATIONS` in turn)."""
    for step in range(version + 1, SCHEMA_VERSION + 1):
        for statement in MIGRATIONS[step]:
            db.execute(statement)
    db.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),))


def dumps(value: object) -> str:
    return json.dumps(value, separators=(",", ":"), allow_nan=False)
