"""The participants of the simulated lab. Each turn they look at the board as it stands in the
scene and make a move with their hand (:class:`Hand`, the scene's kinematic hand): it reaches for
the cube, picks it up, carries it over the slot, hesitates, lowers it and lets go of it within
``jitter_mm`` of the slot's centre, turned by up to ``yaw_deg`` (physics decides where it
lands), and goes back to rest; the turn takes the simulation's clock.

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
  with the board unchanged (a pass left to the clock). How the hand moves is drawn from a
  generator of its own (``hand``), and so is a longer hesitation: with ``hold_probability`` the
  turn ends with the cube still held over its slot (the robot must not take it for placed), and
  it is set down a moment later (:meth:`ModelParticipant.carry_on`, while the robot looks
  again)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hrcopt.humans.population import LognormalDuration
from hrcopt.lab.scene import hand_rest_m
from hrcopt.lab.simulation import LabSimulation
from hrcopt.robot.loop import RobotLoopError, scripted_move
from hrcopt.robot.sources import RECAPTURE_S
from hrcopt.study.fit import legal_actions
from hrcopt.study.session import CLOCK_GRACE_S
from hrcopt.study.simulate import draw_turn
from hrcopt.tasks.assembly.rules import HUMAN_ACTIONS, Durations


#: the participant's hand (mm over the cube's resting centre): how high it carries a cube, where
#: it hesitates over the slot, and from where it lets go of it (drawn up to DROP_MM)
CARRY_MM, HOVER_MM, DROP_MM = 60.0, 30.0, 4.0
#: the hand's last moves (s): lowering a cube from HOVER_MM to let go of it, and going back to
#: rest once it has let go (while the robot looks)
LOWER_S, RETREAT_S = 0.25, 1.2
#: the fastest the hand still moves sideways as it lets go (mm/s; drawn up to it)
DRIFT_MM_S = 20.0
#: how closely a difference of two readings of the simulation's clock (seconds since the epoch,
#: a float) gives the seconds between them
CLOCK_RESOLUTION_S = 1e-6


def hold_over(simulation: LabSimulation, cube: str, slot: str) -> None:
    """The hand holding ``cube`` :data:`HOVER_MM` over ``slot``'s centre, hesitating (``hrcopt lab view --hand``)."""
    x, y = simulation.layout.slots[slot]
    simulation.move_hand(x, y, simulation.layout.cube_mm / 2 + HOVER_MM)
    simulation.hold(cube, x, y, HOVER_MM)


@dataclass(frozen=True)
class HandPath:
    """A move of the participant's hand: keyframes (time s, hand's point mm, the cube it holds
    then or None) from rest to rest; at ``release_s`` it lets go of ``cube`` over ``target``
    (mm), ``drop_mm`` over the table, moving at ``drift_mm_s``, turned by ``yaw_deg``."""

    keys: tuple[tuple[float, tuple[float, float, float], str | None], ...]
    cube: str
    target: tuple[float, float]
    release_s: float
    drop_mm: float
    drift_mm_s: tuple[float, float, float]
    yaw_deg: float

    def at(self, t: float) -> tuple[np.ndarray, str | None]:
        """Where the hand is ``t`` seconds into the move, and the cube it holds (eased between
        keyframes: at rest at each)."""
        for (t0, p0, held), (t1, p1, _) in zip(self.keys, self.keys[1:]):
            if t < t1:
                s = 0.5 - 0.5 * math.cos(math.pi * max(t - t0, 0.0) / (t1 - t0))
                return np.asarray(p0) + s * (np.asarray(p1) - np.asarray(p0)), held
        return np.asarray(self.keys[-1][1], float), None


class Hand:
    """The participant's hand in ``simulation`` (the scene's kinematic hand): it reaches for a
    cube, picks it up, carries it over its slot, hesitates there, lowers it and lets go of it
    (physics decides where it lands), and goes back to rest. Where it aims, within ``jitter_mm``
    of the slot's centre, how it turns the cube (up to ``yaw_deg``), how long it hesitates and how
    it lets go are drawn from ``rng``. ``watch(t)`` (optional) is shown the scene every ``frame_s``
    seconds of a move (``t`` s into it), counted back from the moment the cube is let go (the
    frames a camera streaming at the loop's rate takes while the hand is at work); none falls in
    the :data:`LOWER_S` before it, when a cube within millimetres of its slot, one frame cannot
    tell from a cube set down (:mod:`hrcopt.robot.perception`: the settle rule's part)."""

    def __init__(self, simulation: LabSimulation, rng: np.random.Generator, jitter_mm: float, yaw_deg: float,
                 watch: Callable[[float], None] | None = None, frame_s: float = RECAPTURE_S) -> None:
        if watch is not None and not frame_s >= LOWER_S:
            raise RobotLoopError(f"frames along a hand's move must be at least {LOWER_S:g} s apart (the time it takes to lower a "
                                 f"cube onto the table, which one frame cannot tell from set down), got {frame_s!r}")
        self.simulation, self.rng, self.jitter_mm, self.yaw_deg = simulation, rng, jitter_mm, yaw_deg
        self.watch, self.frame_s = watch, frame_s
        self.path: HandPath | None = None
        self.began = self.t = 0.0
        self._watching = False
        simulation.movers.append(self.catch_up)

    def plan(self, cube: str, slot: str, release_s: float) -> HandPath:
        """The move of ``cube`` into ``slot`` letting go of it ``release_s`` after the hand sets off."""
        sim, rng = self.simulation, self.rng
        half = sim.layout.cube_mm / 2
        rx, ry, rz = (float(v) for v in hand_rest_m(sim.layout) * 1000.0)
        rest = (rx, ry, rz)
        x0, y0, _ = sim.position_mm(cube)
        sx, sy = sim.layout.slots[slot]
        r, a = self.jitter_mm * math.sqrt(rng.random()), rng.uniform(0, 2 * math.pi)
        x1, y1 = sx + r * math.cos(a), sy + r * math.sin(a)
        yaw = float(rng.uniform(-self.yaw_deg, self.yaw_deg))
        drop = float(rng.uniform(0.5, DROP_MM))
        heading = rng.uniform(0, 2 * math.pi)
        drift = float(rng.uniform(0, DRIFT_MM_S))
        hesitate = float(rng.uniform(0.0, 0.3))  # the share of the move spent hesitating over the slot
        t = max(release_s - LOWER_S, 0.0)
        moving = t * (1 - hesitate)
        keys = ((0.0, rest, None), (0.35 * moving, (x0, y0, half + CARRY_MM), None), (0.45 * moving, (x0, y0, half), None),
                (0.55 * moving, (x0, y0, half + CARRY_MM), cube), (moving, (x1, y1, half + HOVER_MM), cube),
                (t, (x1, y1, half + HOVER_MM), cube), (release_s, (x1, y1, half + drop), None),
                (release_s + RETREAT_S / 3, (x1, y1 - 30.0, half + CARRY_MM), None), (release_s + RETREAT_S, rest, None))
        return HandPath(keys, cube, (x1, y1), release_s, drop, (drift * math.cos(heading), drift * math.sin(heading), 0.0), yaw)

    def start(self, path: HandPath) -> None:
        """Set off on ``path`` now (the simulation's clock): the scene shows the hand where the
        clock says it is each time a camera looks (:meth:`catch_up`)."""
        self.catch_up(math.inf)  # a move still under way ends first
        self.path, self.began, self.t = path, self.simulation.clock(), 0.0

    def catch_up(self, until: float | None = None) -> None:
        """The move on to the simulation's clock (or to ``until`` s into it; none under way:
        nothing moves), the watch shown each frame on the way."""
        path = self.path
        if path is None or self._watching:  # the watch's own camera looks at the scene as the move has it
            return
        end = min(self.simulation.clock() - self.began if until is None else until, path.keys[-1][0])
        if 0.0 < path.release_s - end < CLOCK_RESOLUTION_S:  # the clock's difference is the release itself
            end = path.release_s
        times = []
        if self.watch is not None:
            k = math.floor((path.release_s - self.t) / self.frame_s - 1e-9)
            times = [path.release_s - j * self.frame_s for j in range(k, 0, -1) if path.release_s - j * self.frame_s < end]
        for t in [*times, end]:
            self._go(t)
            if t in times and self.watch is not None:
                self._watching = True
                try:
                    self.watch(t)
                finally:
                    self._watching = False
        if self.t >= path.keys[-1][0]:
            self.path = None

    def _go(self, t: float) -> None:
        path, sim = self.path, self.simulation
        assert path is not None
        if self.t < path.release_s <= t:  # it lets go on the way
            self._go_to(path.release_s)
            sim.set_down(path.cube, *path.target, path.yaw_deg, path.drop_mm, path.drift_mm_s)
        self._go_to(t)

    def _go_to(self, t: float) -> None:
        path, sim = self.path, self.simulation
        assert path is not None
        where, held = path.at(t)
        sim.move_hand(*where)
        if held is not None:
            sim.hold(held, where[0], where[1], where[2] - sim.layout.cube_mm / 2, path.yaw_deg)
        self.t = t


class ScriptedParticipant:
    """Plays ``actions`` (g, w, b) in ``simulation``, one per turn, with the human's ``durations``;
    ``rng`` draws how their hand moves each cube (:class:`Hand`). Their move takes the whole of
    t_{A_h}: the hand is back at rest when the turn ends."""

    def __init__(self, simulation: LabSimulation, actions: Sequence[str], durations: Durations, rng: np.random.Generator, *,
                 jitter_mm: float = 3.0, yaw_deg: float = 8.0) -> None:
        unknown = [a for a in actions if a not in HUMAN_ACTIONS]
        if unknown:
            raise RobotLoopError(f"a participant's script is a list of g, w, b; got {unknown[0]!r}")
        self.simulation, self.actions, self.durations = simulation, list(actions), durations
        self.hand = Hand(simulation, rng, jitter_mm, yaw_deg)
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
        seconds = self.durations.human[HUMAN_ACTIONS.index(action)]
        if cube is not None and slot is not None:
            self.hand.start(self.hand.plan(cube, slot, max(seconds - RETREAT_S, LOWER_S)))
        sim.clock.advance(seconds)
        self.hand.catch_up()
        return seconds <= limit_s

    def carry_on(self, seconds: float) -> None:
        """``seconds`` pass (the robot looks again)."""
        self.simulation.clock.advance(seconds)


class ModelParticipant:
    """A participant of probabilities ``theta`` (g, w, b) and ``durations`` (per action; the
    population's) in ``simulation``; ``rng`` draws their actions, moves and durations, ``hand``
    how their hand moves each cube (:class:`Hand`; ``watch`` and ``frame_s``: the frames shown
    along the way). Their turn ends when they let go of the cube; their hand goes back to rest
    while the robot looks. With ``hold_probability`` they hesitate longer: the turn ends with the
    cube still held :data:`HOVER_MM` over its slot, and they set it down while the robot looks."""

    def __init__(self, simulation: LabSimulation, theta: Mapping[str, float], durations: Mapping[str, LognormalDuration],
                 rng: np.random.Generator, hand: np.random.Generator, *, jitter_mm: float = 3.0, yaw_deg: float = 8.0,
                 hold_probability: float = 0.0, watch: Callable[[float], None] | None = None, frame_s: float = RECAPTURE_S) -> None:
        if not 0.0 <= hold_probability <= 1.0:
            raise RobotLoopError(f"hold_probability must be in [0, 1], got {hold_probability!r}")
        self.simulation, self.theta, self.durations, self.rng = simulation, theta, durations, rng
        self.hand = Hand(simulation, hand, jitter_mm, yaw_deg, watch, frame_s)
        self.hold_probability = hold_probability
        self.played: list[str] = []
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
            held = self.hand.rng.random() < self.hold_probability
            self.holds += held
            self.hand.start(self.hand.plan(move[0], move[1], seconds + LOWER_S if held else seconds))
        self.simulation.clock.advance(seconds)
        self.hand.catch_up()
        self.played.append(action)
        return True

    def carry_on(self, seconds: float) -> None:
        """``seconds`` pass (the robot looks again): the hand carries on (a cube still held is set
        down, the hand goes back to rest) as the camera looks."""
        self.simulation.clock.advance(seconds)
