"""The study database under trouble, at the storage layer: locked by another process (our own
error within the busy timeout, and the writers queued meanwhile told at once), opened read-only
(reads work, every write is refused), and a file that is not a study."""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from hrcopt.errors import HrcoptError
from hrcopt.study.export import export_study
from hrcopt.study.storage import SCHEMA_VERSION, TABLES, StorageBusyError, StorageError, StorageReadOnlyError, StudyStore


def test_a_lock_held_by_another_connection_is_a_busy_error_within_the_timeout(tmp_path):
    path = tmp_path / "study.sqlite"
    store = StudyStore(path, busy_timeout_s=0.3)
    other = sqlite3.connect(path, isolation_level=None)
    other.execute("BEGIN EXCLUSIVE")
    errors, took = [], []

    def write() -> None:
        t0 = time.monotonic()
        try:
            with store.transaction() as db:
                db.execute("INSERT INTO meta VALUES ('x', 'y')")
        except StorageBusyError as exc:
            errors.append(str(exc))
        took.append(time.monotonic() - t0)

    threads = [threading.Thread(target=write) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    other.execute("ROLLBACK")
    assert len(errors) == 6 and all("locked by another process" in e and "retry" in e for e in errors)
    assert max(took) < 1.0  # not 6 x 0.3 s: the queued writers are told at once
    assert store.one("SELECT COUNT(*) AS n FROM meta WHERE key = 'x'")["n"] == 0
    with store.transaction() as db:  # free again
        db.execute("INSERT INTO meta VALUES ('x', 'y')")
    assert store.one("SELECT value FROM meta WHERE key = 'x'")["value"] == "y"


def test_a_read_only_store_reads_and_refuses_every_write(tmp_path):
    path = tmp_path / "study.sqlite"
    StudyStore(path).close()
    store = StudyStore(path, read_only=True)
    assert store.table("participants") == [] and store.writable() == (False, f"the study database {str(path)!r} is open read-only")
    with pytest.raises(StorageReadOnlyError, match="read-only"):
        with store.transaction():
            pass
    with pytest.raises(StorageError, match="no study database"):
        StudyStore(tmp_path / "missing.sqlite", read_only=True)
    with pytest.raises(StorageError, match="cannot be opened read-only"):
        StudyStore(":memory:", read_only=True)


def test_with_the_process_lock_a_second_writer_waits_for_the_first_instead_of_failing(tmp_path):
    """Two stores on one file stand for two worker processes (a flock is held per open file):
    the second writer queues on the lock file until the first commits, then writes; SQLite's
    busy timeout (0.05 s here) would have refused it."""
    path = tmp_path / "study.sqlite"
    first, second = StudyStore(path, process_lock=True), StudyStore(path, process_lock=True, busy_timeout_s=0.05)
    inside, release, done = threading.Event(), threading.Event(), []

    def hold() -> None:
        with first.transaction() as db:
            db.execute("INSERT INTO meta VALUES ('first', '1')")
            inside.set()
            release.wait(10)

    def write() -> None:
        with second.transaction() as db:
            db.execute("INSERT INTO meta VALUES ('second', '2')")
        done.append(True)

    holder = threading.Thread(target=hold)
    holder.start()
    assert inside.wait(10)
    writer = threading.Thread(target=write)
    writer.start()
    writer.join(0.3)
    assert done == []  # still queued, well past the busy timeout
    release.set()
    holder.join(10)
    writer.join(10)
    assert done == [True]
    assert {r["key"] for r in second.query("SELECT key FROM meta")} >= {"first", "second"}
    assert (tmp_path / "study.sqlite-writer.lock").is_file()
    first.close()
    second.close()


def test_a_writer_queued_on_the_process_lock_past_the_deadline_is_told_busy(tmp_path, monkeypatch):
    import hrcopt.study.storage as storage

    monkeypatch.setattr(storage, "QUEUE_TIMEOUT_S", 0.2)
    path = tmp_path / "study.sqlite"
    first, second = StudyStore(path, process_lock=True), StudyStore(path, process_lock=True)
    with first.transaction():
        with pytest.raises(StorageBusyError, match="busy with other writers; nothing was changed"):
            with second.transaction() as db:
                db.execute("INSERT INTO meta VALUES ('never', '1')")
    assert second.one("SELECT value FROM meta WHERE key = 'never'") is None
    first.close()
    second.close()


def test_without_the_process_lock_no_lock_file_is_made(tmp_path):
    store = StudyStore(tmp_path / "study.sqlite")
    with store.transaction() as db:
        db.execute("INSERT INTO meta VALUES ('x', 'y')")
    store.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study.sqlite"]


# -- schema versions ------------------------------------------------------------------------------
V1 = Path(__file__).parent / "data"


def v1_study(path: Path) -> Path:
    """The study in ``data/study_v1.sql``: written by hrcopt at commit 6133bd3 (schema version 1:
    a C2 session of puzzle-2 played b, g, g; a C3 session with a timed-out turn and a pass; a
    pending one), dumped with ``iterdump``; ``data/study_v1_export`` is that version's export."""
    con = sqlite3.connect(path)
    con.executescript((V1 / "study_v1.sql").read_text())
    con.close()
    return path


def exported(folder: Path) -> dict[str, pd.DataFrame]:
    return {t: pd.read_csv(folder / f"{t}.csv", dtype=str, keep_default_na=False) for t in TABLES}


@pytest.mark.parametrize("read_only", [False, True])
def test_a_study_of_schema_1_opens_and_exports_the_same_rows(tmp_path, read_only):
    path = v1_study(tmp_path / "old.sqlite")
    before = path.read_bytes()
    store = StudyStore(path, read_only=read_only)
    export_study(store, tmp_path / "out", ("csv",))
    old, new = exported(V1 / "study_v1_export"), exported(tmp_path / "out")
    for table in TABLES:
        assert len(new[table]) == len(old[table]) > 0
        assert new[table][list(old[table].columns)].equals(old[table]), table  # every column of version 1, unchanged
    sessions, turns = new["sessions"], new["turns"]
    assert set(sessions["task"]) == {"assembly"} and set(sessions["task_parameters"]) == {"{}"}
    # the task's state of the puzzle: its last turn's (placed, wrong), the empty board before any turn
    assert [json.loads(s) for s in sessions["state"]] == [{"placed": 2, "wrong": False}, {"placed": 2, "wrong": False},
                                                         {"placed": 0, "wrong": False}]
    assert json.loads(sessions["humans"][1]) == {"human": {"g": 0.6, "w": 0.2, "b": 1 - 0.6 - 0.2}} and sessions["humans"][0] == ""
    assert [json.loads(s) for s in turns["state_after"]][:3] == [{"placed": 0, "wrong": False}, {"placed": 1, "wrong": False},
                                                                {"placed": 2, "wrong": False}]
    store.close()
    if read_only:  # an archive is read through a migrated copy: the file is left as it was
        assert path.read_bytes() == before
    else:
        con = sqlite3.connect(path)
        assert con.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone() == (str(SCHEMA_VERSION),)
        con.close()
        StudyStore(path).close()  # opened again: nothing left to migrate


def test_a_schema_newer_than_this_hrcopt_is_refused(tmp_path):
    path = tmp_path / "new.sqlite"
    StudyStore(path).close()
    con = sqlite3.connect(path)
    con.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION + 1),))
    con.commit()
    con.close()
    with pytest.raises(StorageError, match=f"schema version {SCHEMA_VERSION + 1}; this hrcopt reads versions 1 to {SCHEMA_VERSION}"):
        StudyStore(path)


def test_a_file_that_is_not_a_study_database_is_refused(tmp_path):
    path = tmp_path / "junk.sqlite"
    path.write_bytes(b"not a database" * 100)
    with pytest.raises(HrcoptError, match="not a usable study database"):
        StudyStore(path)
    con = sqlite3.connect(tmp_path / "other.sqlite")
    con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)")
    con.execute("INSERT INTO meta VALUES ('schema_version', '99')")
    con.commit()
    con.close()
    with pytest.raises(HrcoptError, match="schema version 99"):
        StudyStore(tmp_path / "other.sqlite")
