"""The puzzles of the real experiment (Sec. 5.3, Figure 3): a board of N slots, N cubes and one
solution (which cube goes in which slot), read from editable TOML files.

A human move places a free cube in an empty slot (the action ``g`` of Eq. 10 when the slot is
the cube's solution, else the error ``b``) or passes (``w``). The robot knows the solution: its
answer to the abstract action chosen by d_{M,S} (``g``, ``w`` or ``c`` of Eq. 11) is made
concrete here (which cube, which slot) and phrased as what the robot says, as Nao did.

The concrete board always agrees with :class:`hrcopt.tasks.assembly.Board` (``abstract(task)``): the
number of correctly placed cubes and whether a wrong cube lies on the board.

A puzzle file lists its slots either as names (``slots = ["A", "B"]``) or, for the printed board
that a robot perceives (Supplementary Sec. 2, Fig. S1), as ``[[slots]]`` tables with ``name``,
``x_mm`` and ``y_mm``, the slot's centre in the board frame; an optional ``[board]`` table holds
the sheet's numbers (:mod:`hrcopt.robot.board` reads and checks them).
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from hrcopt.errors import ScenarioError
from hrcopt.study.colours import check_colour
from hrcopt.tasks.assembly import AssemblyTask, Board
from hrcopt.tasks.assembly.moves import InvalidMoveError, placement

PUZZLE_KINDS = ("training", "study")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,31}$")


@dataclass(frozen=True)
class Cube:
    name: str
    slot: str
    colour: str = "#888888"

    def __post_init__(self) -> None:
        # '#rrggbb', on which a black or white label has WCAG AA contrast (hrcopt.study.colours)
        object.__setattr__(self, "colour", check_colour(self.colour, f"cube {self.name!r}"))


@dataclass(frozen=True)
class Puzzle:
    """N slots, N cubes, one solution (``Cube.slot``); ``kind`` is training or study.

    ``slot_positions`` (x_mm, y_mm per slot, in the order of ``slots``) and ``board`` (the
    numbers of the file's ``[board]`` table) describe the printed board; a puzzle played only
    on screen has neither."""

    id: str
    name: str
    kind: str
    slots: tuple[str, ...]
    cubes: tuple[Cube, ...]
    slot_positions: tuple[tuple[float, float], ...] | None = None
    board: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        where = f"puzzle {self.id!r}"
        if not isinstance(self.id, str) or not _NAME.match(self.id):
            raise ScenarioError(f"puzzle id must be 1-32 letters, digits, '_', '-' or '.', got {self.id!r}")
        if self.kind not in PUZZLE_KINDS:
            raise ScenarioError(f"{where}: kind must be one of {', '.join(PUZZLE_KINDS)}, got {self.kind!r}")
        if not 1 <= len(self.slots) <= 12:
            raise ScenarioError(f"{where}: needs 1 to 12 slots, got {len(self.slots)}")
        if len(set(self.slots)) != len(self.slots):
            raise ScenarioError(f"{where}: slot labels must be unique, got {list(self.slots)}")
        names = [c.name for c in self.cubes]
        if len(set(names)) != len(names):
            raise ScenarioError(f"{where}: cube names must be unique, got {names}")
        if len(self.cubes) != len(self.slots):
            raise ScenarioError(f"{where}: needs as many cubes as slots, got {len(self.cubes)} cubes and {len(self.slots)} slots")
        for label in (*self.slots, *names):
            if not isinstance(label, str) or not _NAME.match(label):
                raise ScenarioError(f"{where}: slot and cube names must be 1-32 letters, digits, '_', '-' or '.', got {label!r}")
        solution = [c.slot for c in self.cubes]
        if sorted(solution) != sorted(self.slots):
            raise ScenarioError(f"{where}: the solution must put one cube in each slot, got {dict(zip(names, solution))}")
        if self.slot_positions is not None:
            if len(self.slot_positions) != len(self.slots):
                raise ScenarioError(f"{where}: needs one position per slot, got {len(self.slot_positions)} for {len(self.slots)} slots")
            for label, xy in zip(self.slots, self.slot_positions):
                if len(xy) != 2 or not all(isinstance(v, float) and math.isfinite(v) for v in xy):
                    raise ScenarioError(f"{where}: slot {label!r} needs x_mm and y_mm as finite numbers, got {xy!r}")
        for key, value in self.board:
            if not isinstance(value, float) or not math.isfinite(value):
                raise ScenarioError(f"{where}: [board] {key} must be a finite number, got {value!r}")

    @property
    def size(self) -> int:
        """N, the number of cubes (the ``cubes`` of :func:`hrcopt.tasks.assembly.replay`)."""
        return len(self.cubes)

    def cube(self, name: str) -> Cube:
        for c in self.cubes:
            if c.name == name:
                return c
        raise InvalidMoveError(f"unknown cube {name!r} in {self.id}; expected one of {', '.join(c.name for c in self.cubes)}")

    def empty_board(self) -> PuzzleBoard:
        return PuzzleBoard(self, ())

    def as_dict(self) -> dict:
        doc = {"id": self.id, "name": self.name, "kind": self.kind, "size": self.size, "slots": list(self.slots),
               "cubes": [{"name": c.name, "colour": c.colour, "slot": c.slot} for c in self.cubes]}
        if self.slot_positions is not None:
            doc["slot_positions"] = {s: list(xy) for s, xy in zip(self.slots, self.slot_positions)}
        if self.board:
            doc["board"] = dict(self.board)
        return doc

    @classmethod
    def from_dict(cls, doc: Mapping, source: str = "<dict>") -> Puzzle:
        try:
            cubes = tuple(Cube(str(c["name"]), str(c["slot"]), str(c.get("colour", "#888888"))) for c in doc["cube" if "cube" in doc else "cubes"])
            slots, positions = _slots(doc["slots"], doc.get("slot_positions"), source)
            board = doc.get("board", {})
            if not isinstance(board, Mapping):
                raise ScenarioError(f"{source}: [board] must be a table of numbers, got {board!r}")
            return cls(str(doc["id"]), str(doc.get("name", doc["id"])), str(doc.get("kind", "study")), slots, cubes,
                       positions, tuple((str(k), _number(v, f"{source}: [board] {k}")) for k, v in board.items()))
        except KeyError as exc:
            raise ScenarioError(f"{source}: missing key {exc.args[0]!r} (a puzzle needs id, slots and [[cube]] name/slot)") from None
        except TypeError as exc:
            raise ScenarioError(f"{source}: malformed puzzle ({exc})") from None


def _number(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{what} must be a number, got {value!r}")
    return float(value)


def _slots(entries: object, positions: object, source: str) -> tuple[tuple[str, ...], tuple[tuple[float, float], ...] | None]:
    """Slot names and, when given, their board positions: ``slots`` as names, or as
    ``[[slots]]`` tables with ``name``, ``x_mm``, ``y_mm`` (or names with ``slot_positions``,
    the stored form of :meth:`Puzzle.as_dict`)."""
    if not isinstance(entries, list | tuple):
        raise ScenarioError(f"{source}: slots must be a list of names or [[slots]] tables, got {entries!r}")
    if entries and all(isinstance(e, Mapping) for e in entries):
        for e in entries:
            missing = [k for k in ("name", "x_mm", "y_mm") if k not in e]
            if missing:
                raise ScenarioError(f"{source}: a [[slots]] table needs name, x_mm and y_mm; {dict(e)!r} lacks {', '.join(missing)}")
        return (tuple(str(e["name"]) for e in entries),
                tuple((_number(e["x_mm"], f"{source}: slot {e['name']!r} x_mm"), _number(e["y_mm"], f"{source}: slot {e['name']!r} y_mm"))
                      for e in entries))
    if any(isinstance(e, Mapping) for e in entries):
        raise ScenarioError(f"{source}: slots mixes names and tables; give every slot as a [[slots]] table")
    names = tuple(str(e) for e in entries)
    if positions is None:
        return names, None
    if not isinstance(positions, Mapping) or set(positions) != set(names):
        raise ScenarioError(f"{source}: slot_positions must give x_mm, y_mm for each of the slots {list(names)}, got {positions!r}")
    return names, tuple(tuple(_number(v, f"{source}: slot {n!r} position") for v in positions[n]) for n in names)  # type: ignore[misc]


@dataclass(frozen=True)
class RobotMove:
    """The concrete form of the robot's action: the cube and slot it names, and what it says."""

    action: str
    cube: str | None
    slot: str | None
    says: str


@dataclass(frozen=True)
class PuzzleBoard:
    """Which cube lies in which slot (``positions``: (slot, cube) pairs, in the order placed)."""

    puzzle: Puzzle
    positions: tuple[tuple[str, str], ...]

    @property
    def by_slot(self) -> dict[str, str]:
        return dict(self.positions)

    @property
    def free_cubes(self) -> list[str]:
        used = {cube for _, cube in self.positions}
        return [c.name for c in self.puzzle.cubes if c.name not in used]

    @property
    def empty_slots(self) -> list[str]:
        used = self.by_slot
        return [s for s in self.puzzle.slots if s not in used]

    def is_right(self, slot: str, cube: str) -> bool:
        return self.puzzle.cube(cube).slot == slot

    @property
    def wrong(self) -> list[tuple[str, str]]:
        return [(s, c) for s, c in self.positions if not self.is_right(s, c)]

    @property
    def placed(self) -> int:
        return sum(1 for s, c in self.positions if self.is_right(s, c))

    @property
    def complete(self) -> bool:
        return self.placed == self.puzzle.size

    def human_actions(self) -> tuple[str, ...]:
        """The human actions this board allows: g if a free cube's own slot is empty, b if a
        free cube and an empty slot that do not match exist, and always w (on the last empty
        slot no error can be made)."""
        free = [self.puzzle.cube(c) for c in self.free_cubes]
        empty = set(self.empty_slots)
        legal = []
        if any(c.slot in empty for c in free):
            legal.append("g")
        legal.append("w")
        if any(s != c.slot for c in free for s in empty):
            legal.append("b")
        return tuple(legal)

    def abstract(self, task: AssemblyTask) -> Board:
        """The assembly task's state of this board (cubes correctly placed, a wrong cube or not)
        in ``task``, a task of this puzzle's size."""
        if task.cubes != self.puzzle.size:
            raise ScenarioError(f"{self.puzzle.id} has {self.puzzle.size} cubes; the task has {task.cubes}")
        return Board(task, self.placed, bool(self.wrong))

    def classify(self, cube: str | None, slot: str | None) -> str:
        """The human action of Eq. 10 for a move: ``w`` without a cube, else the move rule of
        :func:`hrcopt.tasks.assembly.moves.placement` (``g`` for the cube's solution slot, ``b``
        otherwise). An impossible move raises :class:`InvalidMoveError`."""
        if cube is None and slot is None:
            return "w"
        if cube is None or slot is None:
            raise InvalidMoveError(f"a move needs both a cube and a slot (or neither, to pass), got cube={cube!r}, slot={slot!r}")
        self.puzzle.cube(cube)
        if slot not in self.puzzle.slots:
            raise InvalidMoveError(f"unknown slot {slot!r} in {self.puzzle.id}; expected one of {', '.join(self.puzzle.slots)}")
        return placement({c.name: c.slot for c in self.puzzle.cubes}, self.puzzle.slots, self.by_slot, cube, slot)

    def place(self, cube: str, slot: str) -> PuzzleBoard:
        self.classify(cube, slot)
        return PuzzleBoard(self.puzzle, (*self.positions, (slot, cube)))

    def remove(self, slot: str) -> PuzzleBoard:
        return PuzzleBoard(self.puzzle, tuple(p for p in self.positions if p[0] != slot))

    def robot_move(self, action: str) -> RobotMove:
        """The robot's answer made concrete (Sec. 5.3.1: Nao shows and tells which cube to move
        and where). ``g``: the first free cube whose solution slot is empty goes there; ``c``:
        the last wrong cube is taken off (with none, the last good one: the regression of
        Table 2); ``w``: the robot passes."""
        if action == "w":
            return RobotMove("w", None, None, "I pass my turn.")
        if action == "g":
            empty = set(self.empty_slots)
            for c in self.puzzle.cubes:
                if c.name in self.free_cubes and c.slot in empty:
                    return RobotMove("g", c.name, c.slot, f"Put the {c.name} cube in slot {c.slot}.")
            return RobotMove("g", None, None, "I have no cube to place.")
        if action == "c":
            target = self.wrong[-1] if self.wrong else (self.positions[-1] if self.positions else None)
            if target is None:
                return RobotMove("c", None, None, "There is nothing to take off.")
            slot, cube = target
            return RobotMove("c", cube, slot, f"Take the {cube} cube off slot {slot}.")
        raise InvalidMoveError(f"unknown robot action {action!r}; expected one of g, w, c")

    def after_robot(self, move: RobotMove) -> PuzzleBoard:
        if move.cube is None:
            return self
        if move.action == "g":
            return PuzzleBoard(self.puzzle, (*self.positions, (move.slot, move.cube)))
        return self.remove(move.slot)  # type: ignore[arg-type]

    def as_dict(self) -> dict:
        return {"positions": [{"slot": s, "cube": c, "right": self.is_right(s, c)} for s, c in self.positions],
                "free_cubes": self.free_cubes, "empty_slots": self.empty_slots, "placed": self.placed,
                "wrong": len(self.wrong), "complete": self.complete}

    @classmethod
    def from_positions(cls, puzzle: Puzzle, positions: Iterable[Iterable[str]]) -> PuzzleBoard:
        return cls(puzzle, tuple((str(s), str(c)) for s, c in positions))


def bundled_puzzle_dir() -> Path:
    return Path(str(resources.files("hrcopt") / "data" / "puzzles"))


def read_toml(path: Path, kind: str) -> dict:
    """The TOML document of the ``kind`` file (a puzzle file, a protocol file) at ``path``, or one
    clear error naming it."""
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise ScenarioError(f"cannot read {kind} {str(path)!r}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{kind} {str(path)!r} is not valid TOML: {exc}") from None


def load_puzzle(path: str | Path) -> Puzzle:
    path = Path(path)
    doc = read_toml(path, "puzzle file")
    try:
        return Puzzle.from_dict(doc, str(path))
    except ScenarioError as exc:
        msg = str(exc)
        raise ScenarioError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


def load_puzzles(*directories: str | Path | None) -> dict[str, Puzzle]:
    """The bundled puzzles, then those of each directory (a file with the same id replaces)."""
    found: dict[str, Puzzle] = {}
    for directory in (bundled_puzzle_dir(), *[d for d in directories if d is not None]):
        directory = Path(directory)
        if not directory.is_dir():
            raise ScenarioError(f"puzzle directory {str(directory)!r} does not exist")
        for path in sorted(directory.glob("*.toml")):
            p = load_puzzle(path)
            found[p.id] = p
    return found
