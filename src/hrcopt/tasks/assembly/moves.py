"""The puzzle's move rules on the concrete board (Sec. 5.1.3, Eq. 10), written once: the human
places one free cube in an empty slot, the action ``g`` when the slot is the cube's solution and
the error ``b`` otherwise, or passes (``w``); removing or moving a cube, or placing two, is not a
move of the game.

A board here is plain data, ``slot -> cube``; a puzzle's ``solution`` maps each cube to its slot
(in the puzzle's order of cubes) and ``slots`` lists the slots in the puzzle's order. The study's
board (:meth:`hrcopt.study.puzzles.PuzzleBoard.classify`, a move the participant asks for) and the
robot's camera (:func:`hrcopt.robot.perception.identify_action`, two boards it saw) both classify
through :func:`placement` and :func:`identify_move`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from hrcopt.errors import HrcoptError

__all__ = ["HumanAction", "InvalidMoveError", "identify_move", "placement"]


class InvalidMoveError(HrcoptError):
    """A move that the board does not allow (an unknown or placed cube, a full or unknown slot)."""


@dataclass(frozen=True)
class HumanAction:
    """The human's action of an iteration as seen on the board: ``action`` is ``g``, ``w`` or
    ``b`` (Eq. 10), or ``illegal`` (``reason`` says why) or ``unsure`` (a board not seen
    exactly, :mod:`hrcopt.robot.perception`)."""

    action: str
    cube: str | None = None
    slot: str | None = None
    reason: str = ""

    @property
    def legal(self) -> bool:
        return self.action in ("g", "w", "b")


def placement(solution: Mapping[str, str], slots: Sequence[str], board: Mapping[str, str], cube: str, slot: str) -> str:
    """The human action of placing ``cube`` in ``slot`` on ``board`` (slot -> cube): ``g`` in
    the cube's solution slot (Sec. 5.1.3), ``b`` anywhere else. A cube already on the board or
    a taken slot raises :class:`InvalidMoveError` (the human only places a free cube in an
    empty slot)."""
    if cube in board.values():
        free = [c for c in solution if c not in board.values()]
        raise InvalidMoveError(f"cube {cube!r} is already on the board; free cubes: {', '.join(free) or 'none'}")
    if slot in board:
        empty = [s for s in slots if s not in board]
        raise InvalidMoveError(f"slot {slot!r} is taken; empty slots: {', '.join(empty) or 'none'}")
    return "g" if solution[cube] == slot else "b"


def identify_move(solution: Mapping[str, str], slots: Sequence[str], before: Mapping[str, str],
                  after: Mapping[str, str]) -> HumanAction:
    """The human's action between two boards (slot -> cube): nothing changed, ``w``; one free
    cube placed in an empty slot, its :func:`placement` (``g`` or ``b``); anything else is
    ``illegal``, with the reason (a cube taken off or moved, two cubes placed)."""
    removed = [(s, c) for s, c in before.items() if after.get(s) != c]
    added = [(s, c) for s, c in after.items() if before.get(s) != c]
    if not removed and not added:
        return HumanAction("w")
    if removed:
        moved = {c: s for s, c in added}
        what = "; ".join(f"cube {c} was moved from slot {s} to slot {moved[c]}" if c in moved else f"cube {c} was taken off slot {s}"
                         for s, c in removed)
        return HumanAction("illegal", reason=f"{what} (the human only places a free cube)")
    if len(added) > 1:
        return HumanAction("illegal", reason=f"{len(added)} cubes were placed ({', '.join(f'{c} in {s}' for s, c in added)}); a turn places one")
    slot, cube = added[0]
    return HumanAction(placement(solution, slots, before, cube, slot), cube, slot)
