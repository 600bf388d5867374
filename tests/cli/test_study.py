"""``hrcopt study export`` and ``hrcopt study report`` on the databases a lab ends up with: a
study's Table 3 and Figure 5 written, an archived read-only study exports and reports (opened
read-only), a damaged or foreign file is one clear line, and the access keys stay out of
participants.csv unless asked for; ``hrcopt play`` in a terminal records Table 3's session and
resumes it after the input ends; a scenario's task played in a terminal and read back by the
same study commands."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from hrcopt.cli.main import run_app
from hrcopt.scenario import load_scenario
from hrcopt.study import Study, StudySettings, StudyStore, load_puzzles
from hrcopt.study.plays import TaskSetting
from hrcopt.tasks import TASKS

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
    assert run_app(["study", "report", "--db", str(tmp_path / "none.sqlite"), "--out", str(tmp_path / "rep2")]) == 2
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


HANDOVER = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"


@pytest.mark.slow
def test_play_a_scenario_task_in_a_terminal_then_fit_simulate_and_report_it(tmp_path):
    """``hrcopt play --scenario`` records a handover session (the file's robot, fast); the same
    study commands as the puzzle's then read it: fit, simulate from the fit, report."""
    db = tmp_path / "study.sqlite"
    out = subprocess.run([sys.executable, "-m", "hrcopt.cli.main", "play", "--scenario", str(HANDOVER), "--robot-delay", "0",
                          "--db", str(db)], input="drop\nhold\nfasten\nwait\nfasten\n", capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "done: 0 of 3 (tool ready: no, misaligned: no)" in out.stdout and "    fasten: fasten a part" in out.stdout
    assert "Robot: I realign the dropped part." in out.stdout and "not a move: worker cannot 'hold' now" in out.stdout
    assert "Task complete in 4 turns, task time 70 s." in out.stdout and "deduced C1: 85 s" in out.stdout
    assert run_app(["study", "fit", "--db", str(db), "--out", str(tmp_path / "fit"), "--bootstrap", "0", "--no-figures"]) == 0
    sim = tmp_path / "sim.sqlite"
    assert run_app(["study", "simulate", "--population", str(tmp_path / "fit" / "model.json"), "--scenario", str(HANDOVER),
                    "--case", "fast", "--participants", "2", "--sessions", "1", "--db", str(sim)]) == 0
    store = StudyStore(sim, read_only=True)
    assert [(s["task"], s["case_name"], s["status"]) for s in store.sessions()] == [("handover", "fast", "finished")] * 2
    store.close()
    assert run_app(["study", "report", "--db", str(sim), "--out", str(tmp_path / "report"), "--scenario", str(HANDOVER)]) == 0
    rows = pd.read_csv(tmp_path / "report" / "sessions.csv")
    assert list(rows["measured_case"]) == ["fast", "fast"] and list(rows["deduced_case"]) == ["C1", "C1"]


def test_a_scenario_tasks_study_without_its_file_says_which_option_registers_it(capsys, tmp_path):
    load_scenario(HANDOVER)
    db = tmp_path / "study.sqlite"
    study = Study(StudyStore(db), {})
    sid = study.create_participant(StudySettings(TaskSetting("handover", "fast"), 20, 0), sessions=1)["sessions"][0]["id"]
    study.start(sid)
    for _ in range(3):  # under fast the cobot waits each time: the worker fastens the three parts
        study.play_turn(sid, action="fasten")
    study.store.close()
    TASKS.unregister("handover")  # as in a new process that has not read the file
    try:
        code, _, err = run(capsys, "study", "report", "--db", str(db), "--out", str(tmp_path / "report"))
    finally:
        load_scenario(HANDOVER)
    assert code == 2 and "task 'handover' is not registered here" in err and "--scenario FILE" in err
