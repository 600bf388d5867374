"""The study database under trouble, at the storage layer: locked by another process (our own
error within the busy timeout, and the writers queued meanwhile told at once), opened read-only
(reads work, every write is refused), and a file that is not a study."""

from __future__ import annotations

import sqlite3
import threading
import time

import pytest

from hrcopt.study.storage import StorageBusyError, StorageError, StorageReadOnlyError, StudyStore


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
