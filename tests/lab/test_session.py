"""The done-when of the simulated lab: Table 3's session of puzzle two (the participant's b, g, g)
played in the MuJoCo scene through the robot loop a lab runs (the robot's camera rendered,
perceived by the ArUco perceiver with the scene's calibration file, the study's decision path,
the ``sim`` robot carrying its decisions out in the scene) takes 160 s of accounted task time
under C1 (2 iterations) and 140 s under C2 (3 iterations), every decision the one ``hrcopt
decide`` gives, and the simulation's clock agrees: the session lasted what the accounted
durations say (Sec. 5.3: t_h = 20 s, t_r = 60 s, Nao's pass 20 s) and the robot's looks at the
board until it settled."""

from __future__ import annotations

import io
import json
import re

import numpy as np
import pytest

from tests.cli.test_fitting import POPULATION

from hrcopt.lab.participant import ScriptedParticipant
from hrcopt.lab.robot import SimRobot
from hrcopt.lab.session import parse_camera, simulated_board
from hrcopt.lab.simulation import LabSimulation
from hrcopt.robot.loop import RobotLoop
from hrcopt.robot.perception import SETTLE_S, CameraCalibration, Perceiver
from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore
from hrcopt.study.simulate import CLOCK_START
from tests.conftest import run_cli


def _decide(case: str, human_action: str) -> str:
    """The robot's action ``hrcopt decide`` gives after ``human_action`` with the study's durations."""
    result = run_cli("decide", "--human-action", human_action, "--case", case, "--human-time", "20,0,20", "--robot-time", "60,20,60",
                     "--json")
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)["robot_action"]


def _play(puzzles, scene, case: str, script: str, camera: str = "robot", seed: int = 0):
    """A new session of puzzle two under ``case`` played in the scene; the study, its session,
    the decisions, what the robot said, the simulation."""
    sim = LabSimulation(scene, puzzles["puzzle-2"])
    study = Study(StudyStore(":memory:"), puzzles, clock=sim.clock)
    setting = RobotSetting.build(case, "20,0,20", "60,20,60")
    sid = study.create_participant(StudySettings(setting, robot_delay_s=0.0), ["puzzle-2"])["sessions"][0]["id"]
    perceiver = Perceiver(sim.layout, CameraCalibration.load(scene.parent / f"{camera}.calibration.json"))
    participant = ScriptedParticipant(sim, list(script), setting.durations, np.random.default_rng(seed))
    out = io.StringIO()
    loop = RobotLoop(study, sid, simulated_board(sim.camera(camera), perceiver, participant), SimRobot(sim, setting.durations, out))
    decisions = loop.run()
    return study, sid, decisions, out.getvalue(), sim


@pytest.mark.slow
def test_table_3_b_g_g_in_the_simulated_lab_takes_160_s_under_c1_and_140_s_under_c2(puzzles, scene_of_puzzle_two):
    expected = {"C1": ([("b", "c"), ("g", "g")], [80, 80], 160), "C2": ([("b", "c"), ("g", "w"), ("g", None)], [80, 40, 20], 140)}
    for case, (actions, iterations, total) in expected.items():
        study, sid, decisions, said, sim = _play(puzzles, scene_of_puzzle_two, case, "bgg")
        assert [(d.human_action, d.robot_action) for d in decisions] == actions, case
        for d in decisions:
            if d.robot_action is not None:
                assert d.robot_action == _decide(case, d.human_action), (case, d)
        assert [d.iteration_time_s for d in decisions] == iterations
        state = study.state(sid)
        assert state["status"] == "finished" and state["task_time_s"] == total
        # the scene shows the solution: the robot's g and c moved the cubes, the camera saw it
        assert sim.board().by_slot == {"A": "orange", "B": "blue"}
        # the study's clock is the simulation's: each human turn lasted t_h (the turn limit), the session its
        # accounted time and the robot's looks (the first board, each human move, each of its own moves), each
        # until the board had settled (SETTLE_S)
        turns = study.store.turns(sid)
        assert [t["human_duration_s"] for t in turns] == [20.0] * len(turns)
        looks = 1 + len(decisions) + sum(d.robot_action in ("g", "c") for d in decisions)
        assert sim.clock() - CLOCK_START == pytest.approx(total + looks * SETTLE_S)
        assert "robot says: Take the orange cube off slot B." in said
        assert ("robot says: I pass my turn." in said) == (case == "C2")


def test_a_camera_is_a_scene_file_and_a_camera_name():
    assert parse_camera("lab/scene.xml") == (parse_camera("lab/scene.xml#robot")[0], "robot")
    assert parse_camera("lab/scene.xml#overhead")[1] == "overhead"


def _turns(store):
    return [[(t["human_action"], t["human_cube"], t["human_slot"], t["timed_out"], t["robot_action"]) for t in store.turns(s["id"])]
            for s in store.sessions()]


@pytest.mark.slow
def test_a_study_in_the_lab_records_what_study_simulate_draws_with_the_same_seed(tmp_path):
    """Participants drawn from a population play in the scenes (the robot's camera, the
    perceiver, the loop) and the study records, turn by turn, exactly the actions, cubes, slots,
    timeouts and robot reactions that the session code alone records for the same draws: the
    perceiver never saw a board other than it stood, and the loop decided as the study does."""
    import math

    from hrcopt.humans.population import LognormalDuration, PopulationModel
    from hrcopt.lab.session import LabSessions
    from hrcopt.study.simulate import simulate_study

    population = PopulationModel(("g", "w", "b"), np.array([[3.0, 1.0, 1.5]]),
                                 {"g": LognormalDuration(math.log(7.0), 0.4), "w": LognormalDuration(math.log(5.0), 0.5),
                                  "b": LognormalDuration(math.log(19.0), 0.3)})  # a bad move takes ~19 s: some time out
    protocol = ["training-1", "puzzle-2", "puzzle-3"]
    plain, lab = StudyStore(":memory:"), StudyStore(":memory:")
    simulate_study(plain, population, 3, seed=5, protocol=protocol)
    sessions = LabSessions(tmp_path / "scenes")
    try:
        simulate_study(lab, population, 3, seed=5, protocol=protocol, play=sessions)
        frames = sessions.frames
    finally:
        sessions.close()
    recorded = _turns(lab)
    assert len(recorded) == 9 and {s["status"] for s in lab.sessions()} == {"finished"}
    assert recorded == _turns(plain)
    assert any(t[3] for s in recorded for t in s) and any(t[0] == "b" for s in recorded for t in s)  # timeouts and errors were seen
    assert frames >= sum(len(s) for s in recorded) and sorted(p.name for p in (tmp_path / "scenes").iterdir()) == sorted(protocol)


@pytest.mark.slow
def test_a_cube_still_held_over_its_slot_is_never_taken_for_placed(tmp_path):
    """Participants who, half the time, still hold the cube over its slot when their turn ends:
    the perceiver is unsure of each such frame (the cube's marker is nearer the camera than a
    placed cube's top), never confidently wrong over the whole study, the loop looks again once
    the cube is set down, and the study records what the session code alone records."""
    import math

    from hrcopt.humans.population import LognormalDuration, PopulationModel
    from hrcopt.lab.session import LabSessions
    from hrcopt.study.simulate import simulate_study

    population = PopulationModel(("g", "w", "b"), np.array([[3.0, 1.0, 1.5]]), {a: LognormalDuration(math.log(6.0), 0.3) for a in "gwb"})
    protocol = ["puzzle-2", "puzzle-3"]
    plain, lab = StudyStore(":memory:"), StudyStore(":memory:")
    simulate_study(plain, population, 2, seed=8, protocol=protocol)
    sessions = LabSessions(tmp_path / "scenes", hand_seed=4, hold_probability=0.5)
    try:
        simulate_study(lab, population, 2, seed=8, protocol=protocol, play=sessions)
    finally:
        sessions.close()
    seen = sessions.perception
    assert seen.wrong == 0 and seen.unsure >= 3 and seen.right > seen.unsure
    assert _turns(lab) == _turns(plain)




@pytest.mark.slow
def test_a_lab_study_of_c1_against_c2_is_one_command_that_study_report_and_study_fit_read(tmp_path, cli):
    """``hrcopt lab run`` plays a within-subject protocol (the same puzzles under C2 and under C1,
    counterbalanced) in the scenes, with hesitating hands: the perceiver is never confidently
    wrong, the study records each session's condition and the turns ``study simulate`` records
    for the same draws, ``study report`` sets each measured C1 against deduced C2 and each
    measured C2 against deduced C1 per puzzle (Figure 5), and ``study fit`` recovers the
    population the participants were drawn from (its mean inside each 90 % interval)."""
    (tmp_path / "population.toml").write_text(POPULATION)
    (tmp_path / "protocol.toml").write_text('[protocol]\ntraining = ["training-1"]\npuzzles = ["puzzle-2", "puzzle-3", "puzzle-4"]\n'
                                            'drawn = 2\nconditions = ["C2", "C1"]\n')
    common = ("--population", str(tmp_path / "population.toml"), "--participants", "4", "--seed", "3",
              "--protocol", str(tmp_path / "protocol.toml"))
    out = cli("lab", "run", *common, "--db", str(tmp_path / "lab.sqlite"), "--scenes", str(tmp_path / "scenes"), "--hold", "0.3").stdout
    assert "4 simulated participants (20 sessions, under C2 and C1)" in out
    right, wrong, unsure = (int(x) for x in re.search(r"(\d+) frames exact and right .* (\d+) confidently wrong, (\d+) unsure", out).groups())
    assert wrong == 0 and unsure > 0 and right > unsure
    cli("study", "simulate", *common, "--db", str(tmp_path / "plain.sqlite"))
    lab, plain = StudyStore(tmp_path / "lab.sqlite"), StudyStore(tmp_path / "plain.sqlite")
    assert _turns(lab) == _turns(plain)
    cases = [s["case_name"] for s in lab.sessions()]
    assert cases == ["C2"] * 3 + ["C1"] * 2 + ["C1"] * 3 + ["C2"] * 2 + ["C2"] * 3 + ["C1"] * 2 + ["C1"] * 3 + ["C2"] * 2

    report = json.loads(cli("study", "report", "--db", str(tmp_path / "lab.sqlite"), "--out", str(tmp_path / "report"), "--json").stdout)
    pairs = {(r["puzzle_id"], r["measured_case"], r["deduced_case"]): r["sessions"] for r in report["figure5"]}
    played = {(s["puzzle_id"], s["case_name"]) for s in lab.sessions() if s["kind"] == "study"}
    assert pairs == {(p, c, {"C1": "C2", "C2": "C1"}[c]): sum(1 for s in lab.sessions() if (s["puzzle_id"], s["case_name"]) == (p, c))
                     for p, c in played}

    fit = json.loads(cli("study", "fit", "--db", str(tmp_path / "lab.sqlite"), "--json").stdout)
    for row in fit["population"]["rows"]:
        assert row["mean_lower"] <= {"g": 0.6, "w": 0.2, "b": 0.2}[row["action"]] <= row["mean_upper"], row
