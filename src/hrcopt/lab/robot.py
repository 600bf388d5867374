"""The ``sim`` robot backend (``hrcopt robot run --robot sim``): the robot of the simulated lab
carries out the loop's decisions in the scene itself (the paper's Nao pointed and the
participant moved the cube, Sec. 5.3.1; a robot with a gripper does it): A_{r,g} sets the named
cube down in the named slot, A_{r,c} takes the wrong cube off its slot and sets it back where it
stood beside the board, A_{r,w} says that it passes. Each action takes the simulation's clock
t_{A_r} of the session's durations (Eq. 12's t; Sec. 5.3: 60 s to place or correct, 20 s to
pass); what the robot says and points at is printed as the console robot prints it. The cube is
moved kinematically (set down, then physics lets it settle)."""

from __future__ import annotations

from typing import TextIO

from hrcopt.lab.simulation import LabSimulation
from hrcopt.robot.loop import ConsoleRobot, Decision
from hrcopt.tasks.assembly.rules import ROBOT_ACTIONS, Durations


class SimRobot:
    """Carries out decisions in ``simulation`` with the robot's ``durations`` (t_{A_r} = g, w, c)."""

    def __init__(self, simulation: LabSimulation, durations: Durations, out: TextIO | None = None) -> None:
        self.simulation, self.durations = simulation, durations
        self.voice = ConsoleRobot(out)

    def say(self, text: str) -> None:
        self.voice.say(text)

    def act(self, decision: Decision) -> None:
        self.voice.act(decision)
        if decision.robot_action is None:  # the human completed the puzzle: the robot does not act
            return
        sim = self.simulation
        if decision.robot_action == "g" and decision.robot_cube is not None and decision.robot_slot is not None:
            sim.set_down(decision.robot_cube, *sim.layout.slots[decision.robot_slot])
        elif decision.robot_action == "c" and decision.robot_cube is not None:
            sim.set_down(decision.robot_cube, *sim.home[decision.robot_cube])
        sim.clock.advance(self.durations.robot[ROBOT_ACTIONS.index(decision.robot_action)])

    def close(self) -> None:
        self.voice.close()
