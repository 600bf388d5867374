"""The other side of the ROS end-to-end tests (test_ros_node.py on ROS 1, test_ros2_node.py on
ROS 2), run inside a network namespace of its own where nothing is reachable from outside: on
ROS 1 it starts a real roscore; it starts the node (``hrcopt-ros`` or ``hrcopt-ros2``), plays a
scripted human with rendered camera images on a camera topic, ends each turn on ~turn_end, and
prints every message the node published as one JSON document on stdout. It talks through the
library's own transports (:mod:`hrcopt.robot.ros_node`, :mod:`hrcopt.robot.ros2_node`), so the
same script drives both nodes.

``python -m tests.robot.ros_driver {1,2} puzzle PUZZLE CASE ACTIONS DB [--unclear-first-turn]
[--instruction-delay S] [--compressed] [--patient-defaults] [--interrupt-after K]`` and ``... {1,2} task SCENARIO DB LINE...``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import random
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from tests.conftest import interruptible_popen

ROOT = Path(__file__).resolve().parents[2]
#: the kinds of the node's topics the driver listens to
TOPICS = ("decision", "status", "say", "turns")
#: the topics the node latches (ROS 2: the driver asks for their transient-local history)
LATCHED = ("decision", "status", "turns")
#: the node's turn limit when it plays a task: a turn without a line waits that long
TASK_TURN_LIMIT_S = 3.0


def ros_ready(version: int) -> str | None:
    """Why the end-to-end tests on ROS ``version`` cannot run here (None: they can)."""
    try:
        if version == 1:
            if shutil.which("roscore") is None:
                return "roscore is not installed (apt-get install ros-core python3-rospy python3-sensor-msgs python3-std-msgs)"
            from hrcopt.robot.ros_node import import_rospy

            import_rospy()
        else:
            from hrcopt.robot.ros2_node import import_rclpy

            import_rclpy()
    except Exception as exc:  # noqa: BLE001
        return str(exc)
    if shutil.which("unshare") is None or subprocess.run(["unshare", "--net", "true"], capture_output=True).returncode != 0:
        return "cannot make a network namespace (unshare --net, as root) to keep the ROS processes off the network"
    return None


def run_driver(version: int, *args: str, timeout: float = 300, module: str = "tests.robot.ros_driver") -> dict:
    """Run this driver (or another ``module`` of the tests) on ROS ``version`` in a network
    namespace of its own; the JSON document it printed last."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), str(ROOT), os.environ.get("PYTHONPATH", "")]))
    command = " ".join(["ip link set lo up && exec", shlex.quote(sys.executable), "-m", module, str(version),
                        *(shlex.quote(a) for a in args)])
    result = subprocess.run(["unshare", "--net", "sh", "-c", command], capture_output=True, text=True, timeout=timeout, cwd=ROOT,
                            env=env)
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout.splitlines()[-1])


def without_module(monkeypatch, module: str) -> None:
    """Make ``import module`` fail in this test, as where it is not installed."""
    import builtins

    real_import = builtins.__import__

    def blocked(name, *args, **kwargs):
        if name == module:
            raise ImportError(f"No module named {module!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", blocked)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def ros_graph(version: int, db: str):
    """The ROS graph of one test, up before the block runs and stopped after it; yields the
    environment of its processes (also set in this one). ROS 1: a roscore on a free port, its
    logs beside ``db``; ROS 2: a domain of its own, discovery on this machine only."""
    if version == 2:
        env = dict(os.environ, ROS_DOMAIN_ID=str(random.randrange(1, 101)), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                   ROS_LOG_DIR=str(Path(db).parent / "ros"))
        os.environ.update(env)
        yield env
        return
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1", ROS_HOME=str(Path(db).parent / "ros"))
    os.environ.update(env)
    core = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        from hrcopt.robot.ros_node import import_rospy

        import_rospy()  # puts Debian's ROS packages on the path
        import rosgraph

        deadline = time.time() + 30
        while not _online(rosgraph):
            if time.time() > deadline:
                raise RuntimeError("roscore did not start")
            time.sleep(0.2)
        yield env
    finally:
        core.terminate()
        try:
            core.wait(timeout=20)
        except subprocess.TimeoutExpired:
            core.kill()


def _online(rosgraph) -> bool:
    try:
        return rosgraph.Master("/driver").is_online()
    except Exception:  # noqa: BLE001 - not up yet
        return False


def node_command(version: int, params: dict) -> list[str]:
    """The command that starts the node with ``params`` (ROS 2: over the shipped params file)."""
    if version == 1:
        return [sys.executable, "-m", "hrcopt.robot.ros_node", *(f"_{k}:={v}" for k, v in params.items())]
    from hrcopt.robot.ros2_node import PARAMS_FILE

    return [sys.executable, "-m", "hrcopt.robot.ros2_node", "--ros-args", "--params-file", str(PARAMS_FILE),
            *(a for k, v in params.items() for a in ("-p", f"{k}:={v}"))]


class Driver:
    """The driver's node: it keeps every message of the node's topics (``received``)."""

    def __init__(self, version: int) -> None:
        if version == 1:
            from hrcopt.robot.ros_node import Ros1

            self.transport = Ros1("driver", disable_signals=True)
        else:
            from hrcopt.robot.ros2_node import Ros2

            self.transport = Ros2("driver", args=[])
        self.version = version
        self.received: dict[str, list[str]] = {kind: [] for kind in TOPICS}
        self.changed = threading.Condition()
        self.subscriptions = [self.transport.subscribe(f"/hrcopt/{kind}", "string", self._keep(kind), latched=kind in LATCHED)
                              for kind in TOPICS]

    def _keep(self, kind: str):
        def callback(text: str) -> None:
            with self.changed:
                self.received[kind].append(text)
                self.changed.notify_all()
        return callback

    def wait(self, predicate, what: str, timeout: float = 60) -> None:
        with self.changed:
            if not self.changed.wait_for(predicate, timeout):
                raise RuntimeError(f"timed out waiting for {what}; got {self.received}")

    def reach(self, publisher) -> None:
        """Wait (the caller holds ``changed``) until ``publisher`` is connected to the node's
        subscriber and each of the node's topics to the driver's: what is sent before is lost
        (~turn_end, ~human and ~say are not latched; ROS 1 latches only the last message)."""
        deadline = time.monotonic() + 60
        while publisher.subscribers() == 0 or any(s.publishers() == 0 for s in self.subscriptions):
            if time.monotonic() > deadline:
                raise RuntimeError(f"timed out waiting for the node's connections; got {self.received}")
            self.changed.wait(0.05)

    def ended(self) -> bool:
        return "complete" in self.received["status"] or any(s.startswith("error") for s in self.received["status"])

    def close(self) -> None:
        if self.version == 2:
            self.transport.close()


def _node_result(node: subprocess.Popen, driver: Driver, **extra) -> dict:
    """What the node published, its exit status and stderr, once it exits (its pipes read
    meanwhile: a node writing more than a pipe holds would block on it)."""
    try:
        _, err = node.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        node.kill()
        _, err = node.communicate()
        raise RuntimeError(f"the node did not exit within 30 s; its stderr: {err[-3000:]}; got {driver.received}") from None
    return {"received": driver.received, "node_rc": node.returncode, "node_err": err[-2000:], **extra}


def _stop(node: subprocess.Popen | None) -> None:
    if node is not None and node.poll() is None:
        node.terminate()
        try:
            node.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            node.kill()
            node.communicate()


def puzzle_main(version: int, argv: list[str]) -> dict:
    """The puzzle: the scripted human's ACTIONS (g, w, b) under CASE, the robot's instructions
    carried out (the first ``--instruction-delay`` s after it is given); ``--unclear-first-turn``:
    the camera sees no board from the first turn's end until the node has decided."""
    parser = argparse.ArgumentParser()
    for name in ("puzzle", "case", "actions", "db"):
        parser.add_argument(name)
    parser.add_argument("--unclear-first-turn", action="store_true")
    parser.add_argument("--instruction-delay", type=float, default=0.0)
    parser.add_argument("--compressed", action="store_true")
    parser.add_argument("--patient-defaults", action="store_true", help="the node's own instruction_wait and recapture")
    parser.add_argument("--interrupt-after", type=int, default=0, help="Ctrl-C (SIGINT) to the node after this decision")
    parser.add_argument("--record", default="", help="the node's record parameter (an MCAP file)")
    a = parser.parse_args(argv)
    node = None
    with ros_graph(version, a.db) as env:
        import numpy as np

        from hrcopt.robot.board import BoardLayout
        from hrcopt.robot.loop import scripted_session
        from hrcopt.robot.perception import PuzzleState
        from hrcopt.robot.synthetic import Noise, SyntheticCamera
        from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore, load_puzzles

        puzzles = load_puzzles()
        study = Study(StudyStore(":memory:"), puzzles)
        sid = study.create_participant(StudySettings(RobotSetting.build(a.case), robot_delay_s=0.0), [a.puzzle])["sessions"][0]["id"]
        boards = scripted_session(study, sid, list(a.actions))
        camera = SyntheticCamera(BoardLayout.from_puzzle(puzzles[a.puzzle]))
        rng = np.random.default_rng(11)
        images = []
        for board in boards:
            placements = camera.placements_for(board, rng)
            images.append(camera.render(placements, camera.random_pose(rng, placements), Noise.realistic(rng), rng,
                                        PuzzleState.of_board(board))[0])
        blank = np.full_like(images[0], 90)  # a hand over the camera: no board to see
        driver = Driver(version)
        try:
            params = {"puzzle": a.puzzle, "metric_set": a.case, "db": a.db, "image_topic": "/camera/image_raw"}
            if a.compressed:
                params["image_transport"] = "compressed"
            if not a.patient_defaults:
                params["instruction_wait"] = 0.2
            if a.record:
                params["record"] = a.record
            kind = "compressed" if a.compressed else "image"
            image_pub = driver.transport.publisher("/camera/image_raw/compressed" if a.compressed else "/camera/image_raw", kind)
            turn_end = driver.transport.publisher("/hrcopt/turn_end", "empty")
            shown = {"image": images[0]}
            stop = threading.Event()

            def publish_images() -> None:
                while not stop.is_set():
                    image_pub(shown["image"])
                    time.sleep(0.1)

            threading.Thread(target=publish_images, daemon=True).start()  # the camera's driver first, as docs/robot.md says
            node = interruptible_popen(node_command(version, params), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                       text=True, start_new_session=True)
            index, turn, delays = 0, 0, []  # the image shown: boards[index]
            received = driver.received
            while True:
                turn += 1
                driver.wait(lambda: any(s == f"human_turn {turn}" for s in received["status"]) or driver.ended(), f"human turn {turn}")
                if driver.ended():
                    break
                index += 1
                unclear = a.unclear_first_turn and turn == 1
                shown["image"] = blank if unclear else images[index]
                time.sleep(0.4)  # the human's move, seen by the camera
                with driver.changed:
                    driver.reach(turn_end)
                turn_end()
                driver.wait(lambda: len(received["decision"]) >= turn, f"decision {turn}")
                shown["image"] = images[index]
                if turn == a.interrupt_after:
                    node.send_signal(signal.SIGINT)
                    stop.set()
                    return _node_result(node, driver)
                decision = json.loads(received["decision"][-1])
                if decision["robot_action"] in ("g", "c") and decision["robot_cube"] is not None:
                    index += 1
                    if a.instruction_delay and not delays:
                        delays.append(a.instruction_delay)
                        time.sleep(a.instruction_delay)
                    shown["image"] = images[index]  # the human carries out the robot's instruction
                if decision["complete"] and decision["robot_action"] is None:
                    break
            driver.wait(driver.ended, "the end")
            stop.set()
            return _node_result(node, driver)
        finally:
            _stop(node)
            driver.close()


def task_main(version: int, argv: list[str]) -> dict:
    """``task SCENARIO DB LINE...``: the node plays the scenario's task; each human turn (its
    ~status ``human_turn K``) gets the next line on /hrcopt/human (``-``: none, the turn is left
    to the clock of the node's turn limit)."""
    scenario, db, lines = argv[0], argv[1], argv[2:]
    node = None
    with ros_graph(version, db) as env:
        driver = Driver(version)  # listening before the node starts: its first turn is not missed
        try:
            human = driver.transport.publisher("/hrcopt/human", "string")
            node = interruptible_popen(node_command(version, {"scenario": scenario, "db": db, "turn_limit": TASK_TURN_LIMIT_S}),
                                       env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
            sent, received = 0, driver.received
            with driver.changed:
                for line in lines:  # each line (or "-") answers one wait of the node: the (sent + 1)-th human_turn
                    if not driver.changed.wait_for(lambda: sum(s.startswith("human_turn") for s in received["status"]) > sent
                                                   or "complete" in received["status"], 60):
                        raise RuntimeError(f"timed out waiting for a human turn; got {received}")
                    if "complete" in received["status"]:
                        break
                    if line != "-":
                        driver.reach(human)
                        human(line)
                    sent += 1
                if not driver.changed.wait_for(driver.ended, 60):
                    raise RuntimeError(f"timed out waiting for the end; got {received}")
            return _node_result(node, driver, sent=sent)
        finally:
            _stop(node)
            driver.close()


if __name__ == "__main__":
    ros_version, what = int(sys.argv[1]), sys.argv[2]
    result = (task_main if what == "task" else puzzle_main)(ros_version, sys.argv[3:])
    print(json.dumps(result))


# -- what the node must have published (the tests of both nodes) ---------------------------------------
def expect_puzzle_with_an_error(out: dict, db: str) -> None:
    """Puzzle one (3 cubes) under C2, the human: b, g, b, w, g. The node must answer c (the
    wrong cube, where it lies), w, c, g (the cube to place and its slot) and then the end."""
    from hrcopt.study import StudyStore

    assert out["node_rc"] == 0, out["node_err"]
    decisions = [json.loads(d) for d in out["received"]["decision"]]
    assert [(d["human_action"], d["robot_action"]) for d in decisions] == [("b", "c"), ("g", "w"), ("b", "c"), ("w", "g"), ("g", None)]
    first = decisions[0]
    assert (first["human_cube"], first["human_slot"], first["robot_cube"], first["robot_slot"]) == ("red", "A", "red", "A")
    assert first["says"] == "Take the red cube off slot A." and first["point_at"][0]["what"] == "slot A"
    place = decisions[3]
    assert place["says"] == f"Put the {place['robot_cube']} cube in slot {place['robot_slot']}."
    assert [p["what"] for p in place["point_at"]] == [f"cube {place['robot_cube']}", f"slot {place['robot_slot']}"]
    assert [d["task_time_s"] for d in decisions] == [80, 120, 200, 260, 280]
    assert decisions[-1]["complete"] and out["received"]["status"][-1] == "complete"
    assert "Take the red cube off slot A." in out["received"]["say"]
    logged = [json.loads(t) for t in out["received"]["turns"]]
    assert [t["human_action"] for t in logged] == list("bgbwg")
    store = StudyStore(db)
    (session,) = store.query("SELECT * FROM sessions")
    assert session["status"] == "finished" and session["case_name"] == "C2"
    assert [t["robot_action"] for t in store.turns(session["id"])] == ["c", "w", "c", "g", None]


def expect_recorded_session(record: str, out: dict) -> None:
    """The node's recording (its ``record`` parameter) holds every decision it published, each
    frame it perceived on with the board seen in it, and replays (perception and decision on the
    recorded frames) to the same decisions."""
    from hrcopt.robot.recording import IMAGE_TOPIC, read_recording, replay

    recording = read_recording(record)
    assert recording.of("/hrcopt/decision") == out["received"]["decision"]
    assert recording.of("/hrcopt/turns") == out["received"]["turns"]
    assert len(recording.of(IMAGE_TOPIC)) == len(recording.of("/hrcopt/board")) >= len(recording.of("/hrcopt/decision"))
    result = replay(recording)
    assert result.same, result.differences
    assert [d["robot_action"] for d in result.replayed] == ["c", "w", "c", "g", None]


#: the patient session: puzzle one under C2, the human w, g, g; no board seen at the first turn's
#: end, the first instruction carried out 7 s after it is given (beyond the first look, 5 s on)
PATIENT = ("puzzle", "--unclear-first-turn", "--instruction-delay", "7", "--patient-defaults", "puzzle-1", "C2", "wgg")


def expect_patient_session(out: dict, db: str) -> None:
    """With the node's own defaults (5 s before it looks at an instruction, 0.5 s between
    captures of an unclear board): no board seen at the end of the first turn is asked for
    once, then recorded as the human's pass; the robot's answer (C2: place a cube, 0 + 60 s) is
    carried out 7 s later, so the robot looks once, says it once more, and sees it done; the
    session ends complete, never with an error."""
    from hrcopt.study import StudyStore

    assert out["node_rc"] == 0, out["node_err"]
    assert not any(s.startswith("error") for s in out["received"]["status"]) and out["received"]["status"][-1] == "complete"
    decisions = [json.loads(d) for d in out["received"]["decision"]]
    assert [(d["human_action"], d["timed_out"], d["robot_action"]) for d in decisions] == [
        ("w", False, "g"), ("g", False, "w"), ("g", False, None)]
    say = out["received"]["say"]
    asked = "I cannot see the board well. Please keep the cubes in view and your hands off the board."
    passed = "I still cannot see the board: I count this turn as a pass."
    assert say.index(asked) < say.index(passed) < say.index(decisions[0]["says"])
    assert say.count(decisions[0]["says"]) == 2
    assert [d["task_time_s"] for d in decisions] == [60, 100, 120]
    store = StudyStore(db)
    (session,) = store.query("SELECT * FROM sessions")
    assert session["status"] == "finished"


def expect_shut_down_after_one_turn(out: dict, db: str) -> None:
    """Ctrl-C after the first decision: the node says the session stays open and how to resume
    it, exits 130, and the first turn stays recorded."""
    from hrcopt.study import StudyStore

    store = StudyStore(db)
    (session,) = store.query("SELECT * FROM sessions")
    assert out["node_rc"] == 130, out["node_err"]
    assert f"the node was shut down; session {session['id']} stays open (resume it: " in out["node_err"]
    assert session["status"] != "finished" and [t["human_action"] for t in store.turns(session["id"])] == ["b"]


#: the handover line's human: a line that is not JSON, a turn without a line ("-")
TASK_LINES = ['{"action": "fasten"}', "{fasten", '{"action": "drop"}', "-", '{"state": {"done": 3, "tool_ready": false, '
              '"misaligned": false}}']


def expect_task_from_lines(out: dict, db: str) -> None:
    """The shipped handover line: a line that is not JSON is refused and not recorded, a turn
    without a line is left to the clock (the worker waits), and the cobot's answers are Eq. 13's
    (it yields to the faster worker, fixes a drop, fastens when the worker waits)."""
    from hrcopt.study import StudyStore

    assert out["node_rc"] == 0, out["node_err"]
    decisions = [json.loads(d) for d in out["received"]["decision"]]
    assert [(d["human_action"], d["robot_action"], d["timed_out"]) for d in decisions] == [
        ("fasten", "wait", False), ("drop", "fix", False), ("wait", "help", True), ("fasten", None, False)]
    assert [d["task_time_s"] for d in decisions] == [10, 35, 60, 70] and decisions[-1]["complete"]
    assert decisions[1]["says"] == "I realign the dropped part." and all(d["point_at"] == [] for d in decisions)
    refused = [s for s in out["received"]["status"] if s.startswith("refused")]
    assert refused == ["refused: /hrcopt/human line 2: expected a JSON object, got '{fasten' (Expecting property name enclosed in "
                       "double quotes); not recorded"]
    assert out["received"]["say"] == ["I wait.", "I realign the dropped part.", "I fasten the next part.", "The task is complete."]
    store = StudyStore(db)
    (session,) = store.query("SELECT * FROM sessions")
    assert (session["task"], session["case_name"], session["status"]) == ("handover", "fast", "finished")
    assert [t["human_action"] for t in store.turns(session["id"])] == ["fasten", "drop", "wait", "fasten"]
