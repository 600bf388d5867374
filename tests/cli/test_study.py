"""``hrcopt study export`` and ``hrcopt study report`` on the databases a lab ends up with: a
study's Table 3 and Figure 5 written, an archived read-only study exports and reports (opened
read-only), a damaged or foreign file is one clear line, and the access keys stay out of
participants.csv unless asked for; ``hrcopt play`` in a terminal records Table 3's session and
resumes it after the input ends."""

from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd
import pytest

from hrcopt.cli.main import run_app
from hrcopt.study import Study, StudySettings, StudyStore, load_puzzles

MOVES = [("blue", "A"), ("orange", "A"), ("blue", "B")]  # Table 3's b, g, g on puzzle two


def recorded_study(path) -> dict:
    study = Study(StudyStore(path), load_puzzles())
    p = study.create_participant(StudySettings(robot_delay_s=0.0), ["puzzle-2"])
    sid = p["sessions"][0]["id"]
    study.start(sid)
    for k, (cube, slot) in enumerate(MOVES, start=1):
        study.play_turn(sid, cube, slot, expected_turn=k)
    study.store.close()
    return p


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = run_app(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_an_archived_read_only_study_exports_and_reports(capsys, tmp_path, make_read_only):
    archive = tmp_path / "archive"
    archive.mkdir()
    p = recorded_study(archive / "study.sqlite")
    make_read_only(archive)
    out = tmp_path / "out"
    code, stdout, err = run(capsys, "study", "export", "--db", str(archive / "study.sqlite"), "--out", str(out / "data"))
    assert code == 0, err
    code, stdout, err = run(capsys, "study", "report", "--db", str(archive / "study.sqlite"), "--out", str(out / "report"), "--json")
    assert code == 0, err
    report = pd.read_csv(out / "report" / "sessions.csv")
    assert (report["measured_total_s"].tolist(), report["deduced_total_s"].tolist()) == ([140.0], [160.0])
    turns = pd.read_csv(out / "data" / "turns.csv")
    assert turns["human_action"].tolist() == ["b", "g", "g"]
    participants = pd.read_csv(out / "data" / "participants.csv")
    assert "access_key" not in participants.columns and participants["id"].tolist() == [p["id"]]
    assert sorted(f.name for f in archive.iterdir()) == ["study.sqlite"]  # nothing written beside it


def test_access_keys_are_exported_only_when_asked(capsys, tmp_path):
    p = recorded_study(tmp_path / "study.sqlite")
    code, _, err = run(capsys, "study", "export", "--db", str(tmp_path / "study.sqlite"), "--out", str(tmp_path / "keys"),
                       "--with-access-keys", "--format", "csv")
    assert code == 0, err
    assert pd.read_csv(tmp_path / "keys" / "participants.csv")["access_key"].tolist() == [p["access_key"]]


@pytest.mark.parametrize("content, message", [
    (b"this is not a database at all" * 200, "is not a usable study database: file is not a database"),
    (b"", "is empty: not a study database"),
])
@pytest.mark.parametrize("command", ["export", "report"])
def test_a_damaged_database_is_one_clear_line(capsys, tmp_path, content, message, command):
    db = tmp_path / "study.sqlite"
    db.write_bytes(content)
    code, out, err = run(capsys, "study", command, "--db", str(db), "--out", str(tmp_path / "out"))
    assert code == 2 and out == "" and len(err.splitlines()) == 1, err
    assert err.startswith("hrcopt: error: ") and message in err and "Traceback" not in err
    assert db.read_bytes() == content  # not touched


def test_a_database_of_another_program_is_refused(capsys, tmp_path):
    import sqlite3

    db = tmp_path / "other.sqlite"
    con = sqlite3.connect(db)
    con.execute("CREATE TABLE orders (id INTEGER)")
    con.commit()
    con.close()
    code, _, err = run(capsys, "study", "report", "--db", str(db), "--out", str(tmp_path / "out"))
    assert code == 2 and "is not a study database (its tables: orders)" in err


@pytest.mark.parametrize("workers", ["0", "-2"])
def test_serve_refuses_a_number_of_workers_below_one_before_anything_is_created(capsys, tmp_path, workers):
    db = tmp_path / "study.sqlite"
    code, out, err = run(capsys, "serve", "--workers", workers, "--db", str(db), "--token", "x" * 20)
    lines = err.splitlines()
    assert code == 2 and out == "" and len(lines) == 1, (code, out, err)
    assert lines[0].startswith("hrcopt: error: --workers must be") and f"got {workers}" in lines[0]
    assert not db.exists()


def test_serve_with_workers_on_a_port_in_use_says_so(capsys, tmp_path):
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code, out, err = run(capsys, "serve", "--workers", "2", "--port", str(port), "--db", str(tmp_path / "s.sqlite"),
                             "--token", "x" * 20)
    assert code == 2 and out == "" and len(err.splitlines()) == 1 and f"--port {port}" in err and "in use" in err
    assert not (tmp_path / "s.sqlite").exists()


def test_cli_report_and_export(tmp_path, capsys):
    db = str(tmp_path / "study.sqlite")
    recorded_study(db)
    assert run_app(["study", "report", "--db", db, "--out", str(tmp_path / "rep"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [(s["measured_total_s"], s["deduced_total_s"]) for s in doc["sessions"]] == [(140.0, 160.0)]
    for name in ("table3.csv", "sessions.csv", "table3.md", "figure5.csv", "figure5.png", "figure5.svg"):
        assert (tmp_path / "rep" / name).stat().st_size > 0
    assert "| 160 |" in (tmp_path / "rep" / "table3.md").read_text()
    assert run_app(["study", "export", "--db", db, "--out", str(tmp_path / "exp")]) == 0
    assert (tmp_path / "exp" / "turns.parquet").exists()
    assert run_app(["study", "report", "--db", str(tmp_path / "none.sqlite"), "--out", str(tmp_path)]) == 2
    assert "no study database" in capsys.readouterr().err


def test_hrcopt_play_in_a_terminal_records_the_session(tmp_path):
    db = tmp_path / "play.sqlite"
    out = subprocess.run([sys.executable, "-m", "hrcopt.cli.main", "play", "--puzzle", "puzzle-2", "--robot-delay", "0", "--db", str(db)],
                         input="blue A\norange A\nblue B\n", capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "Robot: Take the blue cube off slot A." in out.stdout and "Robot: I pass my turn." in out.stdout
    assert "task time 140 s" in out.stdout and "| 160 |" in out.stdout
    store = StudyStore(db)
    assert [t["human_action"] for t in store.turns()] == ["b", "g", "g"]


def test_hrcopt_play_stops_on_end_of_input_and_resumes_the_session(tmp_path):
    db = tmp_path / "play.sqlite"
    cmd = [sys.executable, "-m", "hrcopt.cli.main", "play", "--puzzle", "puzzle-2", "--robot-delay", "0", "--db", str(db)]
    first = subprocess.run(cmd, input="blue A\n", capture_output=True, text=True, timeout=60)
    assert first.returncode == 2 and "stays open" in first.stderr
    sid = StudyStore(db).sessions()[0]["id"]
    second = subprocess.run(cmd + ["--session", sid], input="orange A\nblue B\n", capture_output=True, text=True, timeout=60)
    assert second.returncode == 0, second.stderr
    assert "resumed at turn 2" in second.stdout and "task time 140 s" in second.stdout
    store = StudyStore(db)
    assert [t["human_action"] for t in store.turns(sid)] == ["b", "g", "g"] and store.session(sid)["resumes"] == 1
