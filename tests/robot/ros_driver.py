"""The other side of the ROS end-to-end test (run by test_ros_node.py inside a network namespace
of its own, where nothing is reachable from outside): starts a real roscore and the
``hrcopt-ros`` node, plays a scripted human with rendered camera images on a sensor_msgs/Image
topic, ends each turn on ~turn_end, and prints every message the node published as one JSON
document on stdout."""

from __future__ import annotations

import contextlib
import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> int:
    puzzle_id, case, actions, db = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
    node = None
    with roscore(db) as env:
        try:
            from hrcopt.robot.ros_node import image_to_msg, import_rospy

            rospy = import_rospy()
            import numpy as np
            from std_msgs.msg import Empty, String
            from sensor_msgs.msg import Image

            from hrcopt.robot.board import BoardLayout
            from hrcopt.robot.synthetic import Noise, SyntheticCamera
            from hrcopt.robot.loop import scripted_session
            from hrcopt.robot.perception import PuzzleState
            from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore, load_puzzles

            puzzles = load_puzzles()
            study = Study(StudyStore(":memory:"), puzzles)
            sid = study.create_participant(StudySettings(RobotSetting.build(case), robot_delay_s=0.0), [puzzle_id])["sessions"][0]["id"]
            boards = scripted_session(study, sid, list(actions))
            camera = SyntheticCamera(BoardLayout.from_puzzle(puzzles[puzzle_id]))
            rng = np.random.default_rng(11)
            images = []
            for board in boards:
                placements = camera.placements_for(board, rng)
                images.append(camera.render(placements, camera.random_pose(rng, placements), Noise.realistic(rng), rng,
                                            PuzzleState.of_board(board))[0])

            node = subprocess.Popen([sys.executable, "-m", "hrcopt.robot.ros_node", f"_puzzle:={puzzle_id}", f"_metric_set:={case}",
                                     f"_db:={db}", "_image_topic:=/camera/image_raw", "_instruction_wait:=0.2"], env=env,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
            rospy.init_node("driver", disable_signals=True)
            image_pub = rospy.Publisher("/camera/image_raw", Image, queue_size=1)
            turn_end = rospy.Publisher("/hrcopt/turn_end", Empty, queue_size=1)
            received = {"decision": [], "status": [], "say": [], "turns": []}
            changed = threading.Condition()

            def keep(kind):
                def callback(msg):
                    with changed:
                        received[kind].append(msg.data)
                        changed.notify_all()
                return callback

            for kind in received:
                rospy.Subscriber(f"/hrcopt/{kind}", String, keep(kind), queue_size=50)
            shown = {"k": 0}
            stop = threading.Event()

            def publish_images():
                while not stop.is_set():
                    image_pub.publish(image_to_msg(images[shown["k"]]))
                    time.sleep(0.1)

            threading.Thread(target=publish_images, daemon=True).start()

            def wait(predicate, what, timeout=60):
                with changed:
                    if not changed.wait_for(predicate, timeout):
                        raise RuntimeError(f"timed out waiting for {what}; got {received}")

            index = 0  # the image shown: boards[index]
            turn = 0
            while True:
                turn += 1
                wait(lambda: any(s in (f"human_turn {turn}", "complete") or s.startswith("error") for s in received["status"]),
                     f"human turn {turn}")
                if "complete" in received["status"] or any(s.startswith("error") for s in received["status"]):
                    break
                index += 1
                shown["k"] = index
                time.sleep(0.4)  # the human's move, seen by the camera
                turn_end.publish(Empty())
                wait(lambda: len(received["decision"]) >= turn, f"decision {turn}")
                decision = json.loads(received["decision"][-1])
                if decision["robot_action"] in ("g", "c") and decision["robot_cube"] is not None:
                    index += 1
                    shown["k"] = index  # the human carries out the robot's instruction
                if decision["complete"] and decision["robot_action"] is None:
                    wait(lambda: "complete" in received["status"], "complete")
                    break
            wait(lambda: "complete" in received["status"], "complete")
            stop.set()
            node.wait(timeout=30)
            out, err = node.communicate()
            print(json.dumps({"received": received, "node_rc": node.returncode, "node_err": err[-2000:]}))
            return 0
        finally:
            if node is not None and node.poll() is None:
                node.terminate()
                node.wait(timeout=10)


#: the node's turn limit when it plays a task: a turn without a line waits that long
TASK_TURN_LIMIT_S = 3.0


def task_main() -> int:
    """``task SCENARIO DB LINE...``: the node plays the scenario's task; each human turn (its
    ~status ``human_turn K``) gets the next line on /hrcopt/human (``-``: none, the turn is left
    to the clock of the node's turn limit)."""
    scenario, db, lines = sys.argv[2], sys.argv[3], sys.argv[4:]
    node = None
    with roscore(db) as env:
        try:
            from hrcopt.robot.ros_node import import_rospy

            rospy = import_rospy()
            from std_msgs.msg import String

            rospy.init_node("driver", disable_signals=True)
            human = rospy.Publisher("/hrcopt/human", String, queue_size=10)
            received = {"decision": [], "status": [], "say": [], "turns": []}
            changed = threading.Condition()

            def keep(kind):
                def callback(msg):
                    with changed:
                        received[kind].append(msg.data)
                        changed.notify_all()
                return callback

            for kind in received:  # listening before the node starts: its first turn is not missed
                rospy.Subscriber(f"/hrcopt/{kind}", String, keep(kind), queue_size=50)
            node = subprocess.Popen([sys.executable, "-m", "hrcopt.robot.ros_node", f"_scenario:={scenario}", f"_db:={db}",
                                     f"_turn_limit:={TASK_TURN_LIMIT_S}"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    text=True, start_new_session=True)
            sent = 0
            with changed:
                for line in lines:  # each line (or "-") answers one wait of the node: the (sent + 1)-th human_turn
                    if not changed.wait_for(lambda: sum(s.startswith("human_turn") for s in received["status"]) > sent
                                            or "complete" in received["status"], 60):
                        raise RuntimeError(f"timed out waiting for a human turn; got {received}")
                    if "complete" in received["status"]:
                        break
                    if line != "-":
                        if human.get_num_connections() == 0:
                            while human.get_num_connections() == 0:
                                changed.wait(0.05)
                            changed.wait(0.5)  # ROS 1 counts the connection before the subscriber's side is ready: a first message can be lost
                        human.publish(String(data=line))
                    sent += 1
                if not changed.wait_for(lambda: "complete" in received["status"] or any(s.startswith("error") for s in received["status"]),
                                        60):
                    raise RuntimeError(f"timed out waiting for the end; got {received}")
            node.wait(timeout=30)
            out, err = node.communicate()
            print(json.dumps({"received": received, "sent": sent, "node_rc": node.returncode, "node_err": err[-2000:]}))
            return 0
        finally:
            if node is not None and node.poll() is None:
                node.terminate()
                node.wait(timeout=10)


@contextlib.contextmanager
def roscore(db: str):
    """A roscore on a free port, its logs beside ``db``, up before the block runs (the
    environment of the ROS processes, also set in this one) and stopped after it."""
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


if __name__ == "__main__":
    sys.exit(task_main() if sys.argv[1] == "task" else main())
