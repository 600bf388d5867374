"""A participant of the simulated lab who plays a script: at each of their turns the next of the
script's actions (Eq. 10: ``g`` a cube into its solution slot, ``w`` a pass, ``b`` a cube into a
slot not its own; :func:`hrcopt.robot.loop.scripted_move` chooses which on the board as it stands
in the scene), carried out by hand in the scene: the cube set down within ``jitter_mm`` of the
slot's centre, turned by up to ``yaw_deg``. The turn takes the simulation's clock t_{A_h} of the
session's durations (Sec. 5.3: 20 s to place a cube; a pass, 0 s)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hrcopt.lab.simulation import LabSimulation
from hrcopt.robot.loop import RobotLoopError, scripted_move
from hrcopt.tasks.assembly.rules import HUMAN_ACTIONS, Durations


class ScriptedParticipant:
    """Plays ``actions`` (g, w, b) in ``simulation``, one per turn, with the human's ``durations``;
    ``rng`` draws where in the slot each cube is set down."""

    def __init__(self, simulation: LabSimulation, actions: Sequence[str], durations: Durations, rng: np.random.Generator, *,
                 jitter_mm: float = 3.0, yaw_deg: float = 8.0) -> None:
        unknown = [a for a in actions if a not in HUMAN_ACTIONS]
        if unknown:
            raise RobotLoopError(f"a participant's script is a list of g, w, b; got {unknown[0]!r}")
        self.simulation, self.actions, self.durations, self.rng = simulation, list(actions), durations, rng
        self.jitter_mm, self.yaw_deg = jitter_mm, yaw_deg
        self.played = 0

    def end_turn(self, limit_s: float) -> bool:
        """Play the script's next action in the scene (the loop's wait for the end of the human's
        turn): True when it took no longer than ``limit_s``."""
        if self.played >= len(self.actions):
            raise RobotLoopError(f"the participant's script ended after {len(self.actions)} actions; the puzzle is not complete")
        action = self.actions[self.played]
        self.played += 1
        sim = self.simulation
        cube, slot = scripted_move(sim.board(), action)
        if cube is not None and slot is not None:
            x, y = sim.layout.slots[slot]
            r, a = self.jitter_mm * math.sqrt(self.rng.random()), self.rng.uniform(0, 2 * math.pi)
            sim.set_down(cube, x + r * math.cos(a), y + r * math.sin(a), float(self.rng.uniform(-self.yaw_deg, self.yaw_deg)))
        seconds = self.durations.human[HUMAN_ACTIONS.index(action)]
        sim.clock.advance(seconds)
        return seconds <= limit_s
