"""``hrcopt lab scene`` and ``hrcopt robot run --robot sim`` through the real console entry point:
the scene of puzzle two written, Table 3's session b, g, g played in it from the robot's camera
under C1 (160 s) and from the overhead camera under C2 (140 s), both recorded in one study
database that ``study report`` reads; a sim robot without the simulated camera, or without a
participant, is refused in one line."""

from __future__ import annotations

import json

import pytest

from tests.cli.test_fitting import POPULATION
from tests.conftest import run_cli
from tests.lab.conftest import mujoco_renders  # noqa: F401 (the fixture: skip or fail without MuJoCo)


@pytest.mark.slow
def test_a_scene_written_and_table_3_played_in_it_from_both_cameras(tmp_path, mujoco_renders):  # noqa: F811
    written = run_cli("lab", "scene", "puzzle-2", "--out", str(tmp_path / "lab"))
    assert written.returncode == 0, written.stderr
    scene = tmp_path / "lab" / "scene.xml"
    assert written.stdout.strip() == str(scene)
    db = tmp_path / "study.sqlite"
    c1 = run_cli("robot", "run", "--robot", "sim", "--camera", f"mujoco:{scene}", "--calibration", str(tmp_path / "lab" / "robot.calibration.json"),
                 "--participant", "b,g,g", "--case", "C1", "--db", str(db))
    assert c1.returncode == 0, c1.stderr
    assert "turn 2: human g (orange in A) -> robot g; iteration 80 s, task 160 s" in c1.stdout
    assert "Puzzle complete in 2 turns, task time 160 s." in c1.stdout
    c2 = run_cli("robot", "run", "--robot", "sim", "--camera", f"mujoco:{scene}#overhead", "--calibration",
                 str(tmp_path / "lab" / "overhead.calibration.json"), "--participant", "b,g,g", "--case", "C2", "--db", str(db), "--json")
    assert c2.returncode == 0, c2.stderr
    decisions = [json.loads(line) for line in c2.stdout.splitlines()]
    assert [(d["human_action"], d["robot_action"], d["task_time_s"]) for d in decisions] == [("b", "c", 80), ("g", "w", 120),
                                                                                              ("g", None, 140)]
    report = run_cli("study", "report", "--db", str(db), "--out", str(tmp_path / "report"), "--json")
    assert report.returncode == 0, report.stderr
    totals = sorted((s["measured_case"], s["measured_total_s"], s["deduced_total_s"]) for s in json.loads(report.stdout)["sessions"])
    assert totals == [("C1", 160, 140), ("C2", 140, 160)]


def test_the_sim_robot_needs_the_simulated_camera_and_a_participant(tmp_path):
    db = str(tmp_path / "db.sqlite")
    bad = run_cli("robot", "run", "--robot", "sim", "--camera", f"images:{tmp_path}", "--db", db)
    assert bad.returncode == 2 and bad.stderr == "hrcopt: error: --robot sim plays in the simulated lab: give its camera, --camera mujoco:SCENE.xml\n"
    bad = run_cli("robot", "run", "--robot", "sim", "--camera", "mujoco:scene.xml", "--db", db)
    assert bad.returncode == 2 and "--robot sim needs the simulated participant's actions, e.g. --participant b,g,g" in bad.stderr
    bad = run_cli("robot", "run", "--camera", f"images:{tmp_path}", "--participant", "b,g,g", "--db", db)
    assert bad.returncode == 2 and "--participant is the simulated lab's participant" in bad.stderr
    assert not (tmp_path / "db.sqlite").exists()


@pytest.mark.slow
def test_lab_run_plays_a_population_study_that_study_report_and_study_fit_read(tmp_path, mujoco_renders):  # noqa: F811
    population = tmp_path / "population.toml"
    population.write_text(POPULATION)
    db = tmp_path / "lab.sqlite"
    run = run_cli("lab", "run", "--population", str(population), "--participants", "2", "--db", str(db), "--scenes",
                  str(tmp_path / "scenes"), "--case", "C1", "--seed", "3")
    assert run.returncode == 0, run.stderr
    first, second, third = run.stdout.splitlines()
    assert first == f"2 simulated participants (10 sessions, under C1) played in the simulated lab into {db}"
    assert second.startswith("perception: ") and ", 0 confidently wrong, " in second
    assert third.startswith("hands moving: ") and ", 0 confidently wrong, " in third
    assert "frames rendered by camera robot" in run.stderr
    report = run_cli("study", "report", "--db", str(db), "--out", str(tmp_path / "report"), "--json")
    assert report.returncode == 0, report.stderr
    sessions = json.loads(report.stdout)["sessions"]
    assert len(sessions) == 10 and {s["measured_case"] for s in sessions} == {"C1"} and sum(s["kind"] == "study" for s in sessions) == 6
    fit = run_cli("study", "fit", "--db", str(db), "--out", str(tmp_path / "fit"))
    assert fit.returncode == 0, fit.stderr
    assert fit.stdout.startswith("2 participants, 10 sessions, ")


@pytest.mark.slow
def test_lab_run_records_each_session_and_robot_replay_reproduces_every_decision(tmp_path, mujoco_renders):  # noqa: F811
    population = tmp_path / "population.toml"
    population.write_text(POPULATION)
    db, record = tmp_path / "lab.sqlite", tmp_path / "recordings"
    run = run_cli("lab", "run", "--population", str(population), "--participants", "1", "--db", str(db), "--scenes",
                  str(tmp_path / "scenes"), "--case", "C2", "--seed", "5", "--record", str(record))
    assert run.returncode == 0, run.stderr
    from hrcopt.robot.recording import read_recording
    from hrcopt.study import StudyStore

    sessions = [s["id"] for s in StudyStore(str(db)).query("SELECT id FROM sessions ORDER BY position")]
    assert sorted(p.name for p in record.iterdir()) == sorted(f"{s}.mcap" for s in sessions) and len(sessions) == 5
    for sid in sessions:
        turns = StudyStore(str(db)).turns(sid)
        assert len(read_recording(record / f"{sid}.mcap").of("/hrcopt/decision")) == len(turns)
        replayed = run_cli("robot", "replay", str(record / f"{sid}.mcap"))
        assert replayed.returncode == 0, replayed.stdout + replayed.stderr
        assert replayed.stdout.strip().endswith(f"{len(turns)} of {len(turns)} decisions replayed, every one the same")
