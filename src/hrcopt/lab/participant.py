"""The participants of the simulated lab. Each turn they look at the board as it stands in the
scene and make a move by hand: the cube set down within ``jitter_mm`` of the slot's centre,
turned by up to ``yaw_deg``; the turn takes the simulation's clock.

* :class:`ScriptedParticipant` plays a script: at each turn the next of its actions (Eq. 10:
  ``g`` a cube into its solution slot, ``w`` a pass, ``b`` a cube into a slot not its own;
  :func:`hrcopt.robot.loop.scripted_move` chooses which), each taking t_{A_h} of the session's
  durations (Sec. 5.3: 20 s to place a cube; a pass, 0 s);
* :class:`ModelParticipant` is a human model's: each turn an action drawn from their
  probabilities (P(g) = I1, P(w) = I2, P(b) = I3, Sec. 5.4.1, restricted to what the board
  allows) and a duration drawn from the population's (:func:`hrcopt.study.simulate.draw_turn`,
  the draw of ``study simulate``, in the same order from the same generator, so that a study
  in the lab draws what ``study simulate`` draws with the same seed); a move that takes longer
  than the turn limit and the server's grace is not made in time: the turn ends at the limit
  with the board unchanged (a pass left to the clock). Where the hand sets a cube down is drawn
  from a generator of its own (``hand``), and so is a hesitation: with ``hold_probability`` the
  turn ends with the cube still held over its slot, ``hold_mm`` above it (the robot must not
  take it for placed), and it is set down a moment later (:meth:`ModelParticipant.carry_on`,
  while the robot looks again)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from hrcopt.humans.population import LognormalDuration
from hrcopt.lab.simulation import LabSimulation
from hrcopt.robot.loop import RobotLoopError, scripted_move
from hrcopt.study.fit import legal_actions
from hrcopt.study.session import CLOCK_GRACE_S
from hrcopt.study.simulate import draw_turn
from hrcopt.tasks.assembly.rules import HUMAN_ACTIONS, Durations


def set_down_in(simulation: LabSimulation, cube: str, slot: str, rng: np.random.Generator, jitter_mm: float, yaw_deg: float) -> None:
    """A hand sets ``cube`` down in ``slot``: within ``jitter_mm`` of its centre, turned by up to ``yaw_deg``."""
    x, y = simulation.layout.slots[slot]
    r, a = jitter_mm * math.sqrt(rng.random()), rng.uniform(0, 2 * math.pi)
    simulation.set_down(cube, x + r * math.cos(a), y + r * math.sin(a), float(rng.uniform(-yaw_deg, yaw_deg)))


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
            set_down_in(sim, cube, slot, self.rng, self.jitter_mm, self.yaw_deg)
        seconds = self.durations.human[HUMAN_ACTIONS.index(action)]
        sim.clock.advance(seconds)
        return seconds <= limit_s

    def carry_on(self, seconds: float) -> None:
        """``seconds`` pass (the robot looks again)."""
        self.simulation.clock.advance(seconds)


class ModelParticipant:
    """A participant of probabilities ``theta`` (g, w, b) and ``durations`` (per action; the
    population's) in ``simulation``; ``rng`` draws their actions, moves and durations, ``hand``
    where they set each cube down."""

    def __init__(self, simulation: LabSimulation, theta: Mapping[str, float], durations: Mapping[str, LognormalDuration],
                 rng: np.random.Generator, hand: np.random.Generator, *, jitter_mm: float = 3.0, yaw_deg: float = 8.0,
                 hold_probability: float = 0.0, hold_mm: float = 30.0) -> None:
        if not 0.0 <= hold_probability <= 1.0:
            raise RobotLoopError(f"hold_probability must be in [0, 1], got {hold_probability!r}")
        self.simulation, self.theta, self.durations, self.rng, self.hand = simulation, theta, durations, rng, hand
        self.jitter_mm, self.yaw_deg, self.hold_probability, self.hold_mm = jitter_mm, yaw_deg, hold_probability, hold_mm
        self.played: list[str] = []
        self.held: tuple[str, str] | None = None
        self.holds = 0

    def end_turn(self, limit_s: float) -> bool:
        """Draw and make the turn's move in the scene (the loop's wait for the end of the human's
        turn): False when it would take longer than ``limit_s`` and the server's grace (then it is
        not made)."""
        board = self.simulation.board()
        action, move, seconds = draw_turn(legal_actions(board), board, self.theta, self.durations, self.rng)
        if seconds > limit_s + CLOCK_GRACE_S:
            self.simulation.clock.advance(limit_s)
            self.played.append("w")
            return False
        if move is not None and move[0] is not None and move[1] is not None:
            if self.hand.random() < self.hold_probability:
                x, y = self.simulation.layout.slots[move[1]]
                self.simulation.hold(move[0], x, y, self.hold_mm)
                self.held, self.holds = (move[0], move[1]), self.holds + 1
            else:
                set_down_in(self.simulation, move[0], move[1], self.hand, self.jitter_mm, self.yaw_deg)
        self.simulation.clock.advance(seconds)
        self.played.append(action)
        return True

    def carry_on(self, seconds: float) -> None:
        """``seconds`` pass (the robot looks again): a cube still held is set down."""
        self.simulation.clock.advance(seconds)
        if self.held is not None:
            set_down_in(self.simulation, *self.held, self.hand, self.jitter_mm, self.yaw_deg)
            self.held = None
