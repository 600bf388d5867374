"""``hrcopt board print``, ``board render``, ``perceive`` and ``robot run`` through the real
console entry point: the offline run over rendered images of the session b, g, g of puzzle two
gives Table 3's 140 s under C2 (160 s under C1), and the study's export and report read it."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from hrcopt.cli.main import run_app
from hrcopt.study import StudyStore
from tests.conftest import run_cli


@pytest.mark.slow
def test_board_print_writes_the_pdf_and_a_bad_puzzle_is_one_line_exit_2(tmp_path):
    result = run_cli("board", "print", "puzzle-2", "--out", str(tmp_path / "board.pdf"))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "board.pdf").read_bytes().startswith(b"%PDF")
    bad = run_cli("board", "print", "puzzle-9", "--out", str(tmp_path / "x.pdf"))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "unknown puzzle 'puzzle-9'" in bad.stderr
    assert not (tmp_path / "x.pdf").exists()


@pytest.mark.slow
def test_the_offline_robot_run_over_a_rendered_session_gives_table_3(tmp_path):
    images, db = tmp_path / "session", tmp_path / "study.sqlite"
    rendered = run_cli("board", "render", "puzzle-2", "--human-actions", "b,g,g", "--out", str(images))
    assert rendered.returncode == 0, rendered.stderr
    # five boards (before, b, the robot's c, g, g), each in robot run's --min-frames (3) frames
    assert sorted(p.name for p in images.iterdir()) == [".hrcopt-folder.json", *(f"{k:03d}.png" for k in range(1, 16)), "truth.json"]
    c2 = run_cli("robot", "run", "--camera", f"images:{images}", "--robot", "console", "--db", str(db))
    assert c2.returncode == 0, c2.stderr
    assert "robot says: Take the orange cube off slot B." in c2.stdout
    assert "Puzzle complete in 3 turns, task time 140 s." in c2.stdout
    c1 = run_cli("robot", "run", "--camera", f"images:{images}", "--robot", "console", "--db", str(db), "--case", "C1", "--json")
    assert c1.returncode == 0, c1.stderr
    decisions = [json.loads(line) for line in c1.stdout.splitlines()]
    assert [(d["human_action"], d["robot_action"]) for d in decisions] == [("b", "c"), ("g", "g")]
    assert decisions[-1]["task_time_s"] == 160 and decisions[-1]["complete"]
    report = run_cli("study", "report", "--db", str(db), "--out", str(tmp_path / "report"), "--json")
    assert report.returncode == 0, report.stderr
    totals = sorted((s["measured_case"], s["measured_total_s"], s["deduced_total_s"]) for s in json.loads(report.stdout)["sessions"])
    assert totals == [("C1", 160, 140), ("C2", 140, 160)]
    export = run_cli("study", "export", "--db", str(db), "--out", str(tmp_path / "export"), "--format", "csv")
    assert export.returncode == 0, export.stderr
    assert (tmp_path / "export" / "turns.csv").read_text().count("\n") == 1 + 3 + 2


@pytest.mark.slow
def test_perceive_prints_the_state_and_with_the_previous_state_the_human_action(tmp_path):
    images = tmp_path / "session"
    assert run_cli("board", "render", "puzzle-2", "--human-actions", "b", "--frames", "1", "--out", str(images)).returncode == 0
    first = run_cli("perceive", str(images / "001.png"), "--puzzle", "puzzle-2", "--json")
    assert first.returncode == 0, first.stderr
    state = json.loads(first.stdout)
    assert state["exact"] and state["slots"] == {} and state["off_board"] == ["blue", "orange"]
    (tmp_path / "before.json").write_text(first.stdout)
    second = run_cli("perceive", str(images / "002.png"), "--puzzle", "puzzle-2", "--previous", str(tmp_path / "before.json"))
    assert second.returncode == 0, second.stderr
    assert second.stdout.splitlines() == ["exact: orange in B; off the board: blue", "human action: b (orange in B)"]
    missing = run_cli("perceive", str(tmp_path / "none.png"), "--puzzle", "puzzle-2")
    assert missing.returncode == 2 and "no image file" in missing.stderr


def test_bad_camera_and_robot_specs_are_refused(tmp_path):
    bad = run_cli("robot", "run", "--camera", "webcam", "--db", str(tmp_path / "db.sqlite"))
    assert bad.returncode == 2 and "--camera must be images:DIR, opencv:DEVICE, ros:TOPIC, nao or mujoco:SCENE.xml, got 'webcam'" in bad.stderr
    bad = run_cli("robot", "run", "--camera", f"images:{tmp_path}", "--robot", "pepper", "--db", str(tmp_path / "db.sqlite"))
    assert bad.returncode == 2 and "--robot must be console, nao://HOST:PORT or sim, got 'pepper'" in bad.stderr


# -- a task without a camera ---------------------------------------------------------------------------
HANDOVER = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"
WORKER = ['{"action": "fasten"}', '{"action": "drop"}', '{"state": {"done": 2, "tool_ready": false, "misaligned": false}}',
          '{"timed_out": true}']


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = run_app(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_the_handover_task_is_played_from_json_lines_recorded_and_exported(capsys, tmp_path):
    lines, db = tmp_path / "worker.jsonl", tmp_path / "study.sqlite"
    lines.write_text("\n".join(WORKER) + "\n")
    code, out, err = run(capsys, "robot", "run", "--scenario", str(HANDOVER), "--source", f"json:{lines}", "--db", str(db))
    assert code == 0, err
    assert out.splitlines()[1:] == [
        "robot says: I wait.",
        "turn 1: worker fasten -> cobot wait; iteration 10 s, task 10 s",
        "robot says: I realign the dropped part.",
        "turn 2: worker drop -> cobot fix; iteration 25 s, task 35 s",
        "robot says: I wait.",
        "turn 3: worker fasten -> cobot wait; iteration 10 s, task 45 s",
        "robot says: I fasten the next part.",
        "turn 4: worker wait -> cobot help; iteration 25 s, task 70 s",
        "robot says: The task is complete.",
        "",
        "Task complete in 4 turns, task time 70 s.",
    ]
    assert out.splitlines()[0].endswith(f"of {db}: task handover, metric set fast")
    # the same lines under the metric set that weighs the worker's effort, as JSON lines
    code, out, err = run(capsys, "robot", "run", "--scenario", str(HANDOVER), "--source", f"json:{lines}", "--db", str(db),
                         "--metrics", "shared", "--json")
    assert code == 0, err
    decisions = [json.loads(line) for line in out.splitlines()]
    assert decisions[-1]["complete"] and decisions[0]["state"] == {"done": 1, "tool_ready": False, "misaligned": False}
    assert "robot says:" in err and "robot says:" not in out
    code, out, err = run(capsys, "study", "export", "--db", str(db), "--out", str(tmp_path / "export"), "--format", "csv")
    assert code == 0, err
    import pandas as pd

    turns = pd.read_csv(tmp_path / "export" / "turns.csv")
    sessions = pd.read_csv(tmp_path / "export" / "sessions.csv")
    assert sorted(sessions["case_name"]) == ["fast", "shared"] and set(sessions["task"]) == {"handover"}
    first = turns[turns["session_id"] == sessions.loc[sessions["case_name"] == "fast", "id"].item()]
    assert list(first["human_action"]) == ["fasten", "drop", "fasten", "wait"]
    assert list(first["robot_action"]) == ["wait", "fix", "wait", "help"] and first["iteration_time_s"].sum() == 70


def test_a_json_session_that_stops_resumes_with_session(capsys, tmp_path):
    lines, db = tmp_path / "worker.jsonl", tmp_path / "study.sqlite"
    lines.write_text(WORKER[0] + "\n")
    code, out, err = run(capsys, "robot", "run", "--scenario", str(HANDOVER), "--source", f"json:{lines}", "--db", str(db))
    assert code == 2 and err.count("\n") == 1 and "ended after line 1; session S-" in err
    session = err.split("session ")[1].split()[0]
    lines.write_text("\n".join(WORKER[1:]) + "\n")
    code, out, err = run(capsys, "robot", "run", "--scenario", str(HANDOVER), "--source", f"json:{lines}", "--db", str(db),
                         "--session", session)
    assert code == 0, err
    assert "turn 2: worker drop -> cobot fix" in out and "Task complete in 4 turns, task time 70 s." in out


@pytest.mark.parametrize("args, message", [
    (["--source", "xml:lines"], "--source must be json:FILE, json:- (stdin) or typed, got 'xml:lines'"),
    (["--camera", "images:x", "--source", "json:-"], "give either --camera (the puzzle's board) or --source json:FILE"),
    ([], "give --camera (the puzzle's board) or --source json:FILE"),
    (["--scenario", str(HANDOVER), "--camera", "images:x"], "--scenario plays a task without a camera"),
    (["--source", "json:-", "--metrics", "fast"], "--metrics chooses the metric set of a --scenario's task"),
    (["--source", "json:missing.jsonl", "--scenario", str(HANDOVER)], "cannot read the JSON lines 'missing.jsonl'"),
    (["--source", "json:-", "--scenario", "simultaneous_handover"], "expected a [task] table"),
    (["--camera", "images:x", "--settle", "-1"], "--settle must be a number of seconds in [0, 60], got -1.0"),
    (["--camera", "images:x", "--min-frames", "0"], "--min-frames must be a whole number of frames in [1, 100], got 0"),
    (["--source", "json:-", "--min-frames", "2"], "--settle and --min-frames are the camera's settle rule: give them with --camera"),
    (["--source", "json:-", "--posture", "Sit", "--no-rest"], "--posture, --no-rest: for a Nao (--robot nao://HOST:PORT), "
                                                            "got --robot 'console'"),
])
def test_bad_task_loop_options_are_one_line_exit_2(capsys, tmp_path, args, message):
    code, out, err = run(capsys, "robot", "run", "--db", str(tmp_path / "study.sqlite"), *args)
    assert code == 2 and err.count("\n") == 1 and message in err, err


def test_the_experimenter_types_the_workers_actions(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr("sys.stdin", io.StringIO("fasten\ndrop\nfasten twice\nfasten\ntimeout\n"))
    db = tmp_path / "study.sqlite"
    code, out, err = run(capsys, "robot", "run", "--scenario", str(HANDOVER), "--source", "typed", "--db", str(db))
    assert code == 0, err
    assert "turn 2: worker drop -> cobot fix; iteration 25 s, task 35 s" in out
    assert "Task complete in 4 turns, task time 70 s." in out
    assert err.splitlines()[:2] == ["turn 1, worker's action (fasten, wait, drop or timeout) within 20 s:",
                                    "turn 2, worker's action (fasten, wait, drop or timeout) within 20 s:"]
    assert "typed line 3: expected one of worker's actions (fasten, wait, drop) or timeout, got 'fasten twice'; not recorded" in err


@pytest.mark.slow
def test_robot_sessions_from_json_lines_are_fitted_and_predicted(capsys, tmp_path):
    """Two workers' lines with the durations their log measured: a malformed line stops the
    first session naming it, its turns kept; resumed, both sessions are fitted (the durations
    are the lines' own, not the time it took to read them) and the model predicts the line."""
    db = tmp_path / "study.sqlite"
    first, second = tmp_path / "w1.jsonl", tmp_path / "w2.jsonl"
    first.write_text('{"action": "fasten", "duration_s": 8}\n{"action": "drop", "duration_s": 11}\n{"action": fasten}\n')
    code, out, err = run(capsys, "robot", "run", "--scenario", str(HANDOVER), "--source", f"json:{first}", "--db", str(db))
    assert code == 2 and err.count("\n") == 1
    assert f"{first} line 3: expected a JSON object, got '{{\"action\": fasten}}'" in err
    (session,) = StudyStore(str(db)).query("SELECT id FROM sessions")
    assert [t["human_action"] for t in StudyStore(str(db)).turns(session["id"])] == ["fasten", "drop"]
    first.write_text('{"action": "fasten", "duration_s": 10}\n{"action": "wait", "duration_s": 4}\n')
    code, out, err = run(capsys, "robot", "run", "--scenario", str(HANDOVER), "--source", f"json:{first}", "--db", str(db),
                         "--session", session["id"])
    assert code == 0 and "Task complete in 4 turns, task time 70 s." in out, err
    second.write_text('{"action": "wait", "duration_s": 3}\n{"action": "fasten", "duration_s": 12.5}\n'
                      '{"action": "fasten", "duration_s": 9}\n{"action": "drop"}\n')
    code, out, err = run(capsys, "robot", "run", "--scenario", str(HANDOVER), "--source", f"json:{second}", "--db", str(db))
    assert code == 0 and "Task complete in 3 turns, task time 45 s." in out
    assert err == f"{second}: the session is finished; 1 line after line 3 not played\n"
    code, out, err = run(capsys, "study", "fit", "--db", str(db), "--out", str(tmp_path / "fit"), "--no-figures",
                         "--bootstrap", "20", "--json")
    assert code == 0, err
    fit = json.loads(out)
    assert fit["source"]["participants"] == 2 and fit["source"]["sessions"] == 2 and fit["source"]["turns"] == 7
    fasten = next(r for r in csv.DictReader((tmp_path / "fit" / "durations.csv").open()) if r["action"] == "fasten")
    assert fasten["n"] == "4" and 8 <= float(fasten["median_s"]) <= 12.5  # the lines' 8, 10, 12.5 and 9 s
    code, out, err = run(capsys, "study", "predict", "--model", str(tmp_path / "fit" / "model.json"), "--scenario", str(HANDOVER),
                         "--metrics", "fast,plain", "--draws", "20", "--json")
    assert code == 0, err
    rows = json.loads(out)["rows"]
    assert [(r["puzzle"], r["robot"]) for r in rows] == [("handover", "fast"), ("handover", "plain")]
