"""The ``sim`` robot backend (``hrcopt robot run --robot sim``): the robot of the simulated lab
carries out the loop's decisions in the scene with its own arm (the paper's Nao pointed and the
participant moved the cube, Sec. 5.3.1; this robot has a gripper): A_{r,g} picks the named cube
up where it stands and sets it down in the named slot, A_{r,c} takes the wrong cube off its slot
and sets it back where it stood beside the board, A_{r,w} says that it passes. What the robot
says and points at is printed as the console robot prints it.

The arm (:func:`hrcopt.lab.scene.robot_mjcf`) moves from rest over the cube, down to it, grips
it, lifts it over the slot, lowers it and lets go of it (physics settles it), and returns to rest,
out of its camera's view, before the robot looks again. Each leg is a straight line in joint
space with a cosine speed profile whose fastest joint peaks at its speed limit
(:data:`JOINT_SPEED_RAD_S`, a speed for an arm beside a person), every pose within the joints'
limits (:func:`arm_pose_for`); the legs' times add up to the motion's duration, about Nao's
average t_{A_r} of 60 s (Sec. 5.3). The action takes the simulation's clock t_{A_r} of the
session's durations (Eq. 12's t), or the motion's duration if that is longer (the robot cannot
act faster than its arm)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TextIO

import numpy as np

from hrcopt.lab.scene import (ARM_BASE_MM, ARM_JOINTS, ARM_REST, FINGER_RANGE, FOREARM_MM, GRIPPER_MM, SHOULDER_MM, UPPER_ARM_MM,
                              SceneError)
from hrcopt.lab.simulation import LabSimulation
from hrcopt.robot.board import BoardLayout
from hrcopt.robot.loop import ConsoleRobot, Decision
from hrcopt.tasks.assembly.rules import ROBOT_ACTIONS, Durations

#: each joint's speed limit (rad/s), and the fingers' (m/s)
JOINT_SPEED_RAD_S = {"yaw": 0.18, "shoulder": 0.15, "elbow": 0.18, "wrist": 0.3}
FINGER_SPEED_M_S = 0.0075
#: how high over a cube's centre the gripper comes and goes (mm), and where it lets go of it (its
#: bottom this far above the table)
CLEARANCE_MM, RELEASE_MM = 70.0, 1.0


def arm_pose_for(layout: BoardLayout, x_mm: float, y_mm: float, z_mm: float) -> dict[str, float]:
    """The arm's hinges (rad) that put the point between the gripper's fingertips at (x, y, z)
    (board frame, mm) with the gripper pointing straight down, the elbow up: the base turns to
    the point, the shoulder and the elbow are the two-link solution in the arm's plane, the
    wrist turns the gripper down. A point out of the arm's reach or limits raises SceneError."""
    bx, by = layout.width_mm / 2 + ARM_BASE_MM[0], layout.height_mm / 2 + ARM_BASE_MM[1]
    yaw = math.atan2(y_mm - by, x_mm - bx)
    r = math.hypot(x_mm - bx, y_mm - by)
    h = z_mm + GRIPPER_MM - SHOULDER_MM  # the wrist's axis over the shoulder's
    l1, l2 = UPPER_ARM_MM, FOREARM_MM
    c = (r * r + h * h - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    if not -1.0 <= c <= 1.0:
        raise SceneError(f"the point ({x_mm:.0f}, {y_mm:.0f}, {z_mm:.0f}) mm is out of the arm's reach "
                         f"({math.hypot(r, h):.0f} mm from its shoulder, at most {l1 + l2:.0f})")
    elbow = math.acos(c)
    shoulder = math.atan2(r, h) - math.atan2(l2 * math.sin(elbow), l1 + l2 * math.cos(elbow))
    pose = {"yaw": yaw, "shoulder": shoulder, "elbow": elbow, "wrist": math.pi - shoulder - elbow}
    for name, value in pose.items():
        lo, hi = ARM_JOINTS[name]
        if not lo <= value <= hi:
            raise SceneError(f"the point ({x_mm:.0f}, {y_mm:.0f}, {z_mm:.0f}) mm needs the arm's {name} at {value:.2f} rad, "
                             f"beyond its limits {lo:g} to {hi:g}")
    return pose


@dataclass(frozen=True)
class Leg:
    """A leg of a motion: the arm from ``start`` to ``end`` (joint values) in ``duration_s``,
    carrying ``cube`` (or nothing)."""

    start: Mapping[str, float]
    end: Mapping[str, float]
    duration_s: float
    cube: str | None = None

    def at(self, t: float) -> dict[str, float]:
        """The joints ``t`` seconds into the leg (a cosine profile: at rest at both ends)."""
        s = 0.5 - 0.5 * math.cos(math.pi * min(max(t / self.duration_s, 0.0), 1.0)) if self.duration_s > 0 else 1.0
        return {n: self.start[n] + s * (self.end[n] - self.start[n]) for n in self.end}


def leg(start: Mapping[str, float], end: Mapping[str, float], cube: str | None = None) -> Leg:
    """The leg from ``start`` to ``end`` as fast as the speed limits allow: with a cosine profile
    the fastest joint peaks at pi/2 times its mean speed, which is its limit."""
    def limit(name: str) -> float:
        return FINGER_SPEED_M_S if name.startswith("finger") else JOINT_SPEED_RAD_S[name]

    duration = max(math.pi / 2 * abs(end[n] - start[n]) / limit(n) for n in end)
    return Leg(dict(start), dict(end), duration, cube)


@dataclass(frozen=True)
class ArmMotion:
    """The arm's motion for an action: its legs in order; ``cube``, gripped in one, carried in
    the next ones, let go of as the fingers open."""

    legs: tuple[Leg, ...]
    cube: str

    @property
    def duration_s(self) -> float:
        return sum(g.duration_s for g in self.legs)


def plan_motion(simulation: LabSimulation, cube: str, target: tuple[float, float]) -> ArmMotion:
    """Rest, over ``cube`` where it stands, down to it, grip, up, over ``target``, down to
    :data:`RELEASE_MM` over the table, let go, up, rest."""
    layout, half = simulation.layout, simulation.layout.cube_mm / 2
    x, y, _ = simulation.position_mm(cube)
    opened, closed = FINGER_RANGE[1], half / 1000
    fingers = {"finger_left": opened, "finger_right": opened}
    gripped = {"finger_left": closed, "finger_right": closed}
    rest = {**ARM_REST, **fingers}
    over_cube = {**arm_pose_for(layout, x, y, half + CLEARANCE_MM), **fingers}
    at_cube = {**arm_pose_for(layout, x, y, half), **fingers}
    over_target = {**arm_pose_for(layout, *target, half + CLEARANCE_MM), **gripped}
    at_target = {**arm_pose_for(layout, *target, half + RELEASE_MM), **gripped}
    legs = (leg(rest, over_cube), leg(over_cube, at_cube), leg(at_cube, {**at_cube, **gripped}),
            leg({**at_cube, **gripped}, {**over_cube, **gripped}, cube), leg({**over_cube, **gripped}, over_target, cube),
            leg(over_target, at_target, cube), leg(at_target, {**at_target, **fingers}),
            leg({**at_target, **fingers}, {**over_target, **fingers}), leg({**over_target, **fingers}, rest))
    return ArmMotion(legs, cube)


def carry_over(simulation: LabSimulation, cube: str, slot: str) -> None:
    """The arm holding ``cube`` in its grip :data:`CLEARANCE_MM` over ``slot``'s centre, as it
    carries it there (``hrcopt lab view --arm``)."""
    half = simulation.layout.cube_mm / 2
    simulation.pose_arm({**arm_pose_for(simulation.layout, *simulation.layout.slots[slot], half + CLEARANCE_MM),
                         "finger_left": half / 1000, "finger_right": half / 1000})
    grip = simulation.grip_mm()
    simulation.hold(cube, grip[0], grip[1], grip[2] - half, simulation.grip_yaw_deg())


def play_motion(simulation: LabSimulation, motion: ArmMotion, frame_s: float | None = None,
                watch: Callable[[float], None] | None = None) -> None:
    """Move the arm along ``motion`` in the scene: the cube in its grip carried with the gripper,
    let go of at the release (physics settles it). With ``frame_s`` and ``watch``, ``watch(t)``
    is called every ``frame_s`` seconds of the motion with the scene as it stands then."""
    t0 = 0.0
    for g in motion.legs:
        times = [] if frame_s is None or watch is None else list(np.arange(math.ceil(t0 / frame_s) * frame_s, t0 + g.duration_s, frame_s))
        for t in [*times, t0 + g.duration_s]:
            simulation.pose_arm(g.at(t - t0))
            if g.cube is not None:
                grip = simulation.grip_mm()
                simulation.hold(g.cube, grip[0], grip[1], grip[2] - simulation.layout.cube_mm / 2, simulation.grip_yaw_deg())
            if t in times and watch is not None:
                watch(t)
        t0 += g.duration_s
        if g.cube is None and g.end["finger_left"] > g.start["finger_left"]:  # the fingers opened: the cube is let go of
            grip = simulation.grip_mm()
            simulation.set_down(motion.cube, grip[0], grip[1], simulation.yaw_deg(motion.cube),
                                drop_mm=grip[2] - simulation.layout.cube_mm / 2)


class SimRobot:
    """Carries out decisions in ``simulation`` with the robot's ``durations`` (t_{A_r} = g, w, c);
    ``motions`` lists each action's arm motion and its duration (s)."""

    def __init__(self, simulation: LabSimulation, durations: Durations, out: TextIO | None = None) -> None:
        self.simulation, self.durations = simulation, durations
        self.voice = ConsoleRobot(out)
        self.motions: list[tuple[str, float]] = []

    def say(self, text: str) -> None:
        self.voice.say(text)

    def plan(self, decision: Decision) -> ArmMotion | None:
        """The arm's motion for ``decision`` (None when it moves nothing)."""
        sim = self.simulation
        if decision.robot_action == "g" and decision.robot_cube is not None and decision.robot_slot is not None:
            return plan_motion(sim, decision.robot_cube, sim.layout.slots[decision.robot_slot])
        if decision.robot_action == "c" and decision.robot_cube is not None:
            return plan_motion(sim, decision.robot_cube, sim.home[decision.robot_cube])
        return None

    def act(self, decision: Decision) -> None:
        self.voice.act(decision)
        if decision.robot_action is None:  # the human completed the puzzle: the robot does not act
            return
        seconds = self.durations.robot[ROBOT_ACTIONS.index(decision.robot_action)]
        motion = self.plan(decision)
        if motion is not None:
            play_motion(self.simulation, motion)
            self.motions.append((decision.robot_action, motion.duration_s))
            seconds = max(seconds, motion.duration_s)
        self.simulation.clock.advance(seconds)

    def close(self) -> None:
        self.voice.close()
