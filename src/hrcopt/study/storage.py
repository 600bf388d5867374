"""Storage of a study: one SQLite file in WAL mode with participants, sessions, puzzles and one
row per turn.

Durability: ``synchronous=FULL`` and one transaction per turn, committed before the robot's
answer is returned, so a crash (even a power cut) loses no acknowledged turn. Every write goes
through :meth:`StudyStore.transaction` (``BEGIN IMMEDIATE`` under a process-wide lock), so two
requests for the same session never interleave. Nothing here knows the rules of a turn: that is
:mod:`hrcopt.study.session`.
"""

from __future__ import annotations

import json
import sqlite3
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from hrcopt.errors import HrcoptError

SCHEMA_VERSION = 1

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS puzzles (
    id TEXT PRIMARY KEY,
    name TEXT NOT NULL,
    kind TEXT NOT NULL,
    size INTEGER NOT NULL,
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
    puzzle TEXT NOT NULL,               -- the puzzle definition as played (JSON)
    case_name TEXT NOT NULL,            -- C1, C2 or C3
    i1 REAL, i2 REAL,                   -- the human model, for C3
    human_times TEXT NOT NULL,          -- JSON [g, w, b] accounted seconds
    robot_times TEXT NOT NULL,          -- JSON [g, w, c] accounted seconds
    turn_limit_s REAL NOT NULL,         -- a turn not played in time is a pass
    robot_delay_s REAL,                 -- seconds before the answer is shown; NULL: the robot's time
    status TEXT NOT NULL CHECK (status IN ('pending', 'active', 'finished')),
    board TEXT NOT NULL,                -- JSON [[slot, cube], ...] after the last turn
    created_at REAL NOT NULL,
    started_at REAL,
    finished_at REAL,
    human_turn_started_at REAL,         -- when the current human turn's clock started
    resumes INTEGER NOT NULL DEFAULT 0,
    UNIQUE (participant_id, position)
);
CREATE TABLE IF NOT EXISTS turns (
    session_id TEXT NOT NULL REFERENCES sessions(id),
    k INTEGER NOT NULL,                 -- iteration number, from 1
    human_action TEXT NOT NULL CHECK (human_action IN ('g', 'w', 'b')),
    human_cube TEXT, human_slot TEXT,
    timed_out INTEGER NOT NULL,
    human_duration_s REAL NOT NULL,     -- measured by the server's clock
    client_duration_s REAL,             -- measured by the page, when it sent one
    human_time_s REAL NOT NULL,         -- accounted: t_h of the action
    robot_action TEXT CHECK (robot_action IN ('g', 'w', 'c')),  -- NULL: the human finished
    robot_cube TEXT, robot_slot TEXT, robot_says TEXT,
    robot_time_s REAL NOT NULL,         -- accounted: t_r of the reaction (0 when none)
    robot_shown_after_s REAL NOT NULL,  -- the answer was shown this long after the commit
    iteration_time_s REAL NOT NULL,     -- accounted: human_time_s + robot_time_s (Table 3)
    utilities TEXT,                     -- JSON {g, w, c}: U of each robot action (Eq. 12)
    t_c1 REAL, t_c2 REAL,               -- Eq. 15, for C3
    board_after TEXT NOT NULL,
    placed_after INTEGER NOT NULL,
    wrong_after INTEGER NOT NULL,
    turn_started_at REAL NOT NULL,
    acted_at REAL NOT NULL,
    committed_at REAL NOT NULL,
    PRIMARY KEY (session_id, k)
);
CREATE INDEX IF NOT EXISTS sessions_by_participant ON sessions(participant_id, position);
"""

TABLES = ("participants", "sessions", "puzzles", "turns")


class StorageError(HrcoptError):
    """The study database cannot be opened or is not a study database."""


class StudyStore:
    """One SQLite study file (``":memory:"`` for a throw-away session)."""

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        if self.path != ":memory:":
            parent = Path(self.path).resolve().parent
            if not parent.is_dir():
                raise StorageError(f"cannot create the study database {self.path!r}: directory {str(parent)!r} does not exist")
        try:
            self._conn = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None, timeout=10.0)
            self._conn.row_factory = sqlite3.Row
            self._conn.execute("PRAGMA journal_mode=WAL")
            self._conn.execute("PRAGMA synchronous=FULL")
            self._conn.execute("PRAGMA foreign_keys=ON")
            self._conn.execute("PRAGMA busy_timeout=10000")
            self._conn.executescript(SCHEMA)
            row = self._conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
        except sqlite3.DatabaseError as exc:
            raise StorageError(f"{self.path!r} is not a usable study database: {exc}") from None
        if row is None:
            self._conn.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
        elif int(row[0]) != SCHEMA_VERSION:
            raise StorageError(f"{self.path!r} has study schema version {row[0]}; this hrcopt reads version {SCHEMA_VERSION}")
        self._lock = threading.RLock()

    @property
    def journal_mode(self) -> str:
        return self._conn.execute("PRAGMA journal_mode").fetchone()[0]

    def close(self) -> None:
        with self._lock:
            self._conn.close()

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """One write transaction: committed (and synced) on exit, rolled back on an error."""
        with self._lock:
            self._conn.execute("BEGIN IMMEDIATE")
            try:
                yield self._conn
            except BaseException:
                self._conn.execute("ROLLBACK")
                raise
            self._conn.execute("COMMIT")

    def query(self, sql: str, params: tuple | dict = ()) -> list[dict]:
        with self._lock:
            return [dict(r) for r in self._conn.execute(sql, params).fetchall()]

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
        order = {"turns": "session_id, k", "sessions": "created_at, participant_id, position", "participants": "created_at, id", "puzzles": "id"}[name]
        return self.query(f"SELECT * FROM {name} ORDER BY {order}")  # noqa: S608 - name is checked above


def dumps(value: object) -> str:
    return json.dumps(value, separators=(",", ":"), allow_nan=False)
