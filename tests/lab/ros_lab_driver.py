"""The other side of tests/lab/test_ros.py, run in a network namespace of its own
(:func:`tests.robot.ros_driver.run_driver`): the robot's node (``hrcopt-ros`` or
``hrcopt-ros2``) and ``hrcopt lab ros`` on one graph, the scene standing in for the camera, the
participant and the robot's body. Prints what each process said and the turns the node
recorded, as one JSON document.

``python -m tests.lab.ros_lab_driver {1,2} SCENE CASE ACTIONS DB``
"""

from __future__ import annotations

import json
import subprocess
import sys

from tests.robot.ros_driver import node_command, ros_graph


def main(version: int, scene: str, case: str, actions: str, db: str) -> dict:
    with ros_graph(version, db) as env:
        params = {"puzzle": "puzzle-2", "metric_set": case, "db": db, "image_topic": "/camera/image_raw",
                  "calibration": f"{scene.rsplit('/', 1)[0]}/robot.calibration.json", "instruction_wait": 1.0}
        lab = subprocess.Popen([sys.executable, "-m", "hrcopt.cli.main", "lab", "ros", scene, "--ros", str(version), "--participant",
                                actions], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
        node = subprocess.Popen(node_command(version, params), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
        try:
            lab_out, lab_err = lab.communicate(timeout=240)
            node_out, node_err = node.communicate(timeout=30)
        finally:
            for process in (lab, node):
                if process.poll() is None:
                    process.kill()
                    process.communicate()
    from hrcopt.study import StudyStore

    store = StudyStore(db)
    sessions = store.query("SELECT * FROM sessions")
    turns = [dict(t) for s in sessions for t in store.turns(s["id"])]
    return {"lab_rc": lab.returncode, "lab_out": lab_out, "lab_err": lab_err[-3000:], "node_rc": node.returncode,
            "node_err": node_err[-3000:], "sessions": [dict(s) for s in sessions], "turns": turns}


if __name__ == "__main__":
    print(json.dumps(main(int(sys.argv[1]), *sys.argv[2:]), default=str))
