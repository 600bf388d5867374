"""The sim robot carries out the loop's decisions in the scene with its arm (A_{r,g} places the
named cube in the named slot, A_{r,c} takes the wrong cube back to where it stood beside the
board, A_{r,w} moves nothing), each taking t_{A_r} of the session's durations on the simulation's
clock (Sec. 5.3: 60, 20 and 60 s); the human's completing move leaves the robot idle. Every
motion of the arm, in every puzzle, keeps within its joints' limits (the scene's MJCF) and speed
limits and lasts about Nao's 60 s (Sec. 5.3: "Nao takes on average 60 s to do an action"), never
more; the cube in its grip moves with the gripper, and the arm is back at rest, out of its
camera's view, when the robot looks again."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

from hrcopt.errors import HrcoptError
from hrcopt.lab.robot import FINGER_SPEED_M_S, JOINT_SPEED_RAD_S, SimRobot, arm_pose_for, plan_motion, play_motion
from hrcopt.lab.scene import ARM_REST, arm_joint, write_scene
from hrcopt.lab.simulation import ARM_JOINT_NAMES, LabSimulation
from hrcopt.robot.board import BoardLayout
from hrcopt.robot.loop import Decision
from hrcopt.study.simulate import CLOCK_START
from hrcopt.tasks.assembly.rules import Durations


def _decision(robot_action, cube=None, slot=None) -> Decision:
    return Decision("S-1", 1, "b", False, robot_action, "what the robot says", robot_cube=cube, robot_slot=slot)


def test_each_robot_action_moves_what_it_names_and_takes_its_time(scene_of_puzzle_two, puzzles):
    sim = LabSimulation(scene_of_puzzle_two, puzzles["puzzle-2"])
    out = io.StringIO()
    robot = SimRobot(sim, Durations((20.0, 0.0, 20.0), (60.0, 20.0, 60.0)), out)
    home, rest = sim.position_mm("orange"), sim.arm_pose()
    robot.act(_decision("g", "orange", "A"))
    assert sim.board().by_slot == {"A": "orange"} and sim.clock() - CLOCK_START == 60.0
    assert sim.position_mm("orange")[:2] == pytest.approx(sim.layout.slots["A"], abs=0.5) and sim.arm_pose() == pytest.approx(rest)
    robot.act(_decision("w"))
    assert sim.board().by_slot == {"A": "orange"} and sim.clock() - CLOCK_START == 80.0
    robot.act(_decision("c", "orange", "A"))
    assert sim.board().by_slot == {} and sim.position_mm("orange")[:2] == pytest.approx(home[:2], abs=0.5)
    assert sim.clock() - CLOCK_START == 140.0 and sim.arm_pose() == pytest.approx(rest)
    robot.act(_decision(None))
    assert sim.clock() - CLOCK_START == 140.0
    assert out.getvalue().count("robot says: what the robot says") == 4
    assert [a for a, _ in robot.motions] == ["g", "c"] and all(40.0 <= s <= 60.0 for _, s in robot.motions)
    quick = SimRobot(sim, Durations((20.0, 0.0, 20.0), (10.0, 5.0, 10.0)), io.StringIO())  # t_r shorter than the arm can move
    began = sim.clock()
    quick.act(_decision("g", "orange", "A"))
    assert sim.clock() - began == pytest.approx(quick.motions[0][1]) and quick.motions[0][1] > 10.0


@pytest.mark.slow
def test_every_motion_keeps_within_the_joint_limits_and_speeds_and_lasts_about_60_s(puzzles, tmp_path):
    """Each cube from where it stands to each slot and back, in every puzzle: sampled every 10 ms,
    each joint within the range the scene's MJCF gives it, no joint faster than its limit (the
    cosine profile peaks at it), each motion between 40 and 60 s."""
    durations = []
    for puzzle in puzzles.values():
        sim = LabSimulation(write_scene(BoardLayout.from_puzzle(puzzle), tmp_path / puzzle.id), puzzle)
        limits = {n: tuple(sim.model.jnt_range[sim.model.joint(arm_joint(n)).id]) for n in ARM_JOINT_NAMES}
        speeds = {**JOINT_SPEED_RAD_S, "finger_left": FINGER_SPEED_M_S, "finger_right": FINGER_SPEED_M_S}
        for cube in sim.home:
            for slot, xy in sim.layout.slots.items():
                for motion in (plan_motion(sim, cube, xy),):
                    durations.append(motion.duration_s)
                    for leg in motion.legs:
                        times = np.linspace(0.0, leg.duration_s, max(2, int(leg.duration_s / 0.01)))
                        poses = [leg.at(t) for t in times]
                        for name in leg.end:
                            values = np.array([p[name] for p in poses])
                            assert limits[name][0] - 1e-9 <= values.min() and values.max() <= limits[name][1] + 1e-9, (puzzle.id, name)
                            if len(times) > 2:
                                assert np.abs(np.diff(values) / np.diff(times)).max() <= speeds[name] * 1.0001, (puzzle.id, name)
    assert 40.0 <= min(durations) and max(durations) <= 60.0 and 45.0 <= float(np.mean(durations)) <= 60.0


@pytest.mark.slow
def test_the_arm_carries_the_cube_in_its_grip_and_rests_out_of_its_cameras_view(scene_of_puzzle_two, puzzles, visible_bodies):
    sim = LabSimulation(scene_of_puzzle_two, puzzles["puzzle-2"])
    assert not {b for b in visible_bodies(sim) if b.startswith(("arm:", "robot:"))}  # at rest: the camera sees the board alone
    motion = plan_motion(sim, "blue", sim.layout.slots["B"])
    gripped, seen = [], set()

    def watch(t: float) -> None:
        grip, centre = sim.grip_mm(), np.array(sim.position_mm("blue"))
        gripped.append((t, bool(np.allclose(grip, centre, atol=1e-6))))
        if abs(t - 30.0) < 0.25:
            seen.update(visible_bodies(sim))

    play_motion(sim, motion, frame_s=0.5, watch=watch)
    ends = np.cumsum([g.duration_s for g in motion.legs])
    carried = [held for t, held in gripped if ends[2] <= t <= ends[5]]  # from the grip (leg 3) to over the slot (leg 6)
    let_go = [held for t, held in gripped if t > ends[6]]  # the gripper open and going back to rest
    assert len(carried) >= 10 and all(carried) and let_go and not any(let_go)
    assert {"arm:fore", "arm:hand", "cube:blue"} <= seen  # the arm over the board, the cube in its grip, in view
    assert sim.board().by_slot == {"B": "blue"} and sim.arm_pose() == pytest.approx({**ARM_REST, **{n: sim.arm_pose()[n] for n in
                                                                                                  ("finger_left", "finger_right")}})
    assert not {b for b in visible_bodies(sim) if b.startswith(("arm:", "robot:"))}


def test_a_point_out_of_the_arms_reach_is_refused(puzzles):
    layout = BoardLayout.from_puzzle(puzzles["puzzle-2"])
    pose = arm_pose_for(layout, 85.0, 70.0, 20.0)
    assert pose["shoulder"] + pose["elbow"] + pose["wrist"] == pytest.approx(math.pi)  # the gripper points straight down
    with pytest.raises(HrcoptError, match="out of the arm's reach"):
        arm_pose_for(layout, -600.0, -400.0, 20.0)
    with pytest.raises(HrcoptError, match="beyond its limits"):
        arm_pose_for(layout, 500.0, 600.0, 20.0)  # behind the robot: the base cannot turn that way
