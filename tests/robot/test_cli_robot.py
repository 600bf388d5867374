"""``hrcopt board print``, ``board render``, ``perceive`` and ``robot run`` through the real
console entry point: the offline run over rendered images of the session b, g, g of puzzle two
gives Table 3's 140 s under C2 (160 s under C1), and the study's export and report read it."""

from __future__ import annotations

import json

from tests.conftest import run_cli


def test_board_print_writes_the_pdf_and_a_bad_puzzle_is_one_line_exit_2(tmp_path):
    result = run_cli("board", "print", "puzzle-2", "--out", str(tmp_path / "board.pdf"))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "board.pdf").read_bytes().startswith(b"%PDF")
    bad = run_cli("board", "print", "puzzle-9", "--out", str(tmp_path / "x.pdf"))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "unknown puzzle 'puzzle-9'" in bad.stderr
    assert not (tmp_path / "x.pdf").exists()


def test_the_offline_robot_run_over_a_rendered_session_gives_table_3(tmp_path):
    images, db = tmp_path / "session", tmp_path / "study.sqlite"
    rendered = run_cli("board", "render", "puzzle-2", "--human-actions", "b,g,g", "--out", str(images))
    assert rendered.returncode == 0, rendered.stderr
    assert sorted(p.name for p in images.iterdir()) == ["001.png", "002.png", "003.png", "004.png", "005.png", "truth.json"]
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


def test_perceive_prints_the_state_and_with_the_previous_state_the_human_action(tmp_path):
    images = tmp_path / "session"
    assert run_cli("board", "render", "puzzle-2", "--human-actions", "b", "--out", str(images)).returncode == 0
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
    assert bad.returncode == 2 and "--camera must be images:DIR, opencv:DEVICE, ros:TOPIC or nao, got 'webcam'" in bad.stderr
    bad = run_cli("robot", "run", "--camera", f"images:{tmp_path}", "--robot", "pepper", "--db", str(tmp_path / "db.sqlite"))
    assert bad.returncode == 2 and "--robot must be console or nao://HOST:PORT, got 'pepper'" in bad.stderr
